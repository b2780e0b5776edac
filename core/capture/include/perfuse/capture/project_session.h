// perfuse/capture/project_session.h — a session's frames into UV space, end to end: what `perfuse session
// project` runs, and what the farm or a host calls to do the same without the CLI.
//
// One EXR per frame, out_dir/frame_NNNN.exr (project_session_frame: colour, irradiance, geometry, views,
// and with a skin LUT the per-texel chromophore inversion of docs/science.md §3: haemoglobin, melanin,
// confidence, the inversion's shading as the irradiance), each written atomically under the output
// policy (--skip-existing keeps the frames already there, so a retried farm task redoes only what is
// missing). A frame that fails is listed and the others are still written.
//
// Errors before any frame: frame ids the session lacks (unless allow_missing_frames: a warning), a lookup
// table that is missing or not a skin table: perfuse::Error naming the file and where it came from.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "perfuse/base/sequence.h"
#include "perfuse/capture/session_manifest.h"
#include "perfuse/capture/session_projection.h"

namespace perfuse::capture {

struct ProjectSessionOptions {
  ProjectSessionOptions() { projection.projection.width = projection.projection.height = 0; }
  std::set<int> frames;               // frame ids; empty: every frame of the session
  bool allow_missing_frames = false;  // skip ids the session lacks (with a warning) instead of failing
  std::filesystem::path out_dir;      // made when missing
  // The projection; projection.width, projection.height 0 (the default here): the session's UV size.
  SessionProjectionOptions projection;
  // The skin LUT of the per-texel inversion; empty: the manifest's lookup_table (none: colour only).
  std::filesystem::path lookup_table;
  bool invert = true;         // false: colour only, even with a lookup table
  bool resolve_folds = true;  // false: the dominant sheet's answer at a fold
  OutputPolicy output;
  // Warnings (frames skipped, a camera that sees nothing), one line each, without a prefix.
  std::function<void(const std::string& warning)> warn;
};

// One frame of the run.
struct ProjectedSessionFrame {
  int frame = 0;
  FrameStatus status = FrameStatus::kWritten;
  std::filesystem::path file;  // out_dir/frame_NNNN.exr
  double seconds = 0;
  std::string message;    // why it failed
  ProjectionStats stats;  // (written frames)
};

struct ProjectSessionResult {
  std::vector<ProjectedSessionFrame> frames;  // every frame, in order
  SequenceReport report;
};

// Called after each frame with its result, how many frames are done and of how many.
using ProjectedSessionFrameCallback =
    std::function<void(const ProjectedSessionFrame& frame, std::size_t done, std::size_t total)>;

// Projects `session`'s frames (see the top of this file). The caller ends with report.throw_if_failed().
ProjectSessionResult project_session(const Session& session, const ProjectSessionOptions& options,
                                     const ProjectedSessionFrameCallback& on_frame = {});

}  // namespace perfuse::capture
