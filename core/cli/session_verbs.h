// What the `perfuse session` verbs share (one file per verb, verb_session_<verb>.cpp; the family's
// overview and registration: verb_session.cpp): their options, frame ids, sizes and the per-frame line.
#pragma once

#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/sequence.h"
#include "perfuse/capture/session_manifest.h"
#include "verbs.h"

namespace perfuse::cli {

struct SessionOptions {
  std::string session;
  std::string frames;
  std::string out_dir;
  bool json = false;
  OutputFlags output;
  bool allow_missing_frames = false;
  bool allow_missing_views = false;
  int views = 3;
  double power = 4.0;
  std::string uv_size;
  // simulate
  int simulate_frames = 3, cameras = 4;
  std::string image_size = "320x256";
  int simulate_uv = 256;
  double k1 = -0.2, k2 = 0.08;
  std::string rig = "colmap";
  std::string channel;
  std::string uv = "mesh", facing_camera;
  double capture_period = 0, expression_period = 0;
  // project: the chromophore inversion of the projected colour (the manifest's lookup_table, or --lut)
  std::string lut;
  bool no_inversion = false;
  bool no_fold_continuity = false;
  // from-take
  std::string rig_path, meshes, calibration;
  std::vector<std::string> camera_names, darks;
  // --camera and --dark split in the parse callback (a malformed one is a usage error, exit 2).
  std::vector<std::pair<std::string, std::string>> parsed_cameras, parsed_darks;
  int frames_in_flight = 0;
  bool chunk = false, merge = false;
};

// "1-150", "7", "1-10,20,30-40x2" (perfuse/base/frame_list.h) → the sorted set of ids.
inline std::set<int> parse_frame_ids(const std::string& text) {
  const std::vector<int> frames = parse_frame_list(text);
  return std::set<int>(frames.begin(), frames.end());
}

// As parse_frame_ids; empty: every frame of the session.
inline std::set<int> parse_frames(const std::string& text, const capture::Session& session) {
  if (!text.empty()) return parse_frame_ids(text);
  std::set<int> ids;
  for (const capture::SessionFrame& frame : session.frames)
    ids.insert(frame.id);
  return ids;
}

inline std::pair<int, int> parse_size(const std::string& text, const char* option) {
  int width = 0, height = 0;
  char x = 0, extra = 0;
  const int fields = std::sscanf(text.c_str(), "%d%c%d%c", &width, &x, &height, &extra);
  if (fields == 1) height = width;
  if (!((fields == 1) || (fields == 3 && (x == 'x' || x == 'X'))) || width < 1 || height < 1 ||
      width > 65536 || height > 65536) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} \"{}\": expected W or WxH, each 1 … 65536", option, text));
  }
  return {width, height};
}

// The per-frame line of project, align and refine: "progress: DONE/TOTAL frame ID written|skipped|failed
// SECONDS s" on `stream`, and a failed frame's error on stderr.
inline FrameCallback frame_printer(std::FILE* stream) {
  return [stream](const FrameResult& result, std::size_t done, std::size_t total) {
    if (result.status == FrameStatus::kFailed)
      std::fprintf(stderr, "perfuse: error: frame %d: %s\n", result.frame, result.message.c_str());
    std::fprintf(stream, "progress: %zu/%zu frame %d %s %.3f s\n", done, total, result.frame,
                 frame_status_name(result.status), result.seconds);
    std::fflush(stream);
  };
}

// Each verb of the family adds its subcommand to `session` and returns what runs it when chosen.
using AddSessionVerb = Run (*)(CLI::App* session);
Run add_session_validate(CLI::App* session);
Run add_session_project(CLI::App* session);
Run add_session_align(CLI::App* session);
Run add_session_track(CLI::App* session);
Run add_session_refine(CLI::App* session);
Run add_session_multiplex(CLI::App* session);
Run add_session_simulate(CLI::App* session);
Run add_session_from_take(CLI::App* session);

}  // namespace perfuse::cli
