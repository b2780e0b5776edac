// perfuse/capture/take_session.h — a recorder take handed to the session tools (docs/science.md §5, §7).
//
// `perfuse capture record` writes a take: session.json (schema "perfuse.capture.session",
// docs/capture_recorder.md), one folder of raw 16-bit TIFF frames per camera and their index.csv. The
// session tools read perfuse_session.json (schema "perfuse.session", session_manifest.h): a camera rig,
// a mesh per frame and one linear, demosaiced image per camera per frame. session_from_take() makes the
// second from the first: it maps the recorder's camera names to the rig's, develops every raw frame
// (raw_development.h: dark model, data-number scaling, bilinear demosaicing) into a float EXR, copies
// the rig, the meshes (and the calibration and LUT when given) into the output folder, so every path of
// the manifest stays inside it, and writes the manifest atomically last. Frame ids are the take's frame
// group indices. The take's own files (raw frames, index.csv, session.json) are never written.
//
// Threads: the raw frames are developed `frames_in_flight` at a time (each read, demosaiced and written on
// one thread; at most that many raw and developed frames in memory). A farm splits a take into frame
// ranges instead: each task runs the kChunk step on its range (developed images, meshes, the shared copies
// and one chunk record, chunks/from_take_FIRST-LAST.json, no manifest), then one kMerge step reads the
// records and writes the contact sheet and perfuse_session.json. Chunks + merge write the same bytes as
// one kWhole run of the same frames (tests/integration/test_take_session_cli.py).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "perfuse/capture/session_manifest.h"

namespace perfuse::capture {

inline constexpr const char* kTakeManifestName = "session.json";
inline constexpr const char* kTakeSchema = "perfuse.capture.session";

// One camera of a take, as session.json describes it.
struct TakeCamera {
  std::string name;    // folder name, key in the frame groups
  std::string serial;  // may be empty
  std::string pixel_format;
  int significant_bits = 16;
  int width = 0, height = 0;  // the region's size: every frame's size
  double exposure_us = 0, gain = 0;
};

// One camera's frame in a frame group.
struct TakeFrame {
  std::optional<std::filesystem::path> image;  // absolute; none when the frame was lost
  std::string lost;                            // the loss reason when it was
  std::optional<std::int64_t> frame_id;
  double exposure_us = 0, gain = 0;
  std::optional<double> temperature_c;
};

// One trigger: what each camera delivered (a camera absent or null in the manifest: nothing known).
struct TakeGroup {
  int index = 0;
  std::map<std::string, TakeFrame> cameras;
};

struct RecordedTake {
  std::filesystem::path folder;    // absolute
  std::filesystem::path manifest;  // absolute path of session.json
  std::string kind;                // "record" (a dark series is refused by read_recorded_take)
  std::vector<TakeCamera> cameras;
  std::vector<TakeGroup> frames;  // frames[i].index == i

  const TakeCamera* find_camera(const std::string& name) const;
};

// Reads `path` (the take folder or its session.json) strictly: the keys this reads must be there with
// their types (keys it does not read are ignored, as the schema asks), frame image paths must stay inside
// the folder. Throws perfuse::Error naming the file and the key; a dark series (kind "dark") is refused,
// pointing to `perfuse dark fit`; a perfuse_session.json is refused as already being a session.
RecordedTake read_recorded_take(const std::filesystem::path& path);

// `pattern` with the frame id put in, by the frame tokens of perfuse/base/sequence.h (####, %04d, $F4;
// every token; "%%" is a '%'). Throws Error(kInvalidArgument) naming `option` when the pattern holds
// none.
std::string expand_frame_pattern(const std::string& pattern, int id, const std::string& option = "--meshes");

// The recorder's camera name → the rig's camera name. `explicit_names` (recorder → rig) are taken first;
// then equal names; then the rig camera whose name contains the camera's serial (one only). Throws
// Error(kInvalidArgument) listing both sets of names when a take camera or a rig camera is left
// unmatched, when a name is unknown, or when two take cameras would share a rig camera.
std::map<std::string, std::string> match_take_cameras(
    const std::vector<TakeCamera>& take, const std::vector<Camera>& rig,
    const std::map<std::string, std::string>& explicit_names);

// Which part of the work a call does (see the top of this header).
enum class TakeSessionStep {
  kWhole,  // develop, copy, write the contact sheet and the manifest
  kChunk,  // develop and copy options.frames; write chunks/from_take_FIRST-LAST.json, not the manifest
  kMerge,  // develop nothing: the chunk records of the frames, then the contact sheet and the manifest
};

inline constexpr const char* kTakeChunkFolder = "chunks";
inline constexpr const char* kTakeChunkSchema = "perfuse.take_chunk";

struct TakeSessionOptions {
  std::filesystem::path rig;  // COLMAP text folder (cameras.txt, images.txt) or OpenCV calibration YAML file
  std::string meshes;         // mesh path pattern, see expand_frame_pattern
  std::filesystem::path out_dir;                      // empty: the take folder itself
  std::map<std::string, std::string> camera_names;    // recorder camera → rig camera
  std::map<std::string, std::filesystem::path> dark;  // recorder camera → `perfuse dark fit` model
  std::optional<std::set<int>> frames;                // frame ids to develop; none: every group
  std::optional<std::filesystem::path> calibration, lookup_table;
  std::string subject;  // empty: the take folder's name
  int uv_width = 2048, uv_height = 2048;
  bool overwrite = false;
  int nthreads = 0;  // threads in all: 0 the process default (perfuse/base/threads.h)
  // Raw frames developed at once, each on one thread; 0: nthreads' count; 1: one after another, each
  // frame's demosaicing split over nthreads (the order of the progress calls is the same either way).
  int frames_in_flight = 0;
  TakeSessionStep step = TakeSessionStep::kWhole;
};

// What happened to one frame group.
struct TakeFrameReport {
  int id = 0;
  bool skipped = false;                      // no camera's frame written or developed: not in the session
  std::vector<std::string> missing_cameras;  // recorder names of cameras whose frame was lost
  // Raw frames the recorder wrote that could not be read or developed (missing, truncated, the wrong size,
  // a dark model needing a temperature the frame lacks): recorder camera and the error. Left out of the
  // frame like a lost one.
  std::vector<std::pair<std::string, std::string>> failed_cameras;
  double seconds = 0;
};

struct TakeSessionReport {
  Session session;                                  // as read back from the written manifest
  std::map<std::string, std::string> camera_names;  // recorder → rig
  std::vector<TakeFrameReport> frames;              // in id order, skipped groups included
  std::size_t images_written = 0;
  // previews/contact_sheet.png under the output folder: one developed frame per camera (the first it
  // delivered), side by side in the rig's camera order, under one exposure, sRGB — to see at a glance
  // that every camera framed the subject and how their exposures compare.
  std::filesystem::path contact_sheet;               // empty for a kChunk step
  std::filesystem::path chunk_record;                // kChunk: the record written; kMerge: empty
  std::vector<std::filesystem::path> chunks_merged;  // kMerge: the records read, in name order

  std::size_t failures() const;       // raw frames that could not be developed, over all frames
  std::string first_failure() const;  // the first one's error ("" when none)
};

// Makes the session (see the top of this header), or its options.step part. `progress` is called after
// each frame group with its report, the groups done and the total: in id order, one call at a time, from
// the worker that finished the group (kMerge: once per group, as read from its chunk record). Writes, under
// the output folder: rig/ (the rig's files), meshes/NNNN.EXT, images/RIG_CAMERA/NNNN.exr (float R, G, B or Y;
// metadata perfuse:RawFrame, perfuse:Take, perfuse:Camera, perfuse:ExposureUs, perfuse:Gain,
// perfuse:TemperatureC, perfuse:DarkModel; DateTime: the raw file's time, so a rerun or a chunk writes the
// same bytes), calibration/ and lookup_table/ (copies), previews/contact_sheet.png, and perfuse_session.json
// last. Every file is written atomically; none that exists is replaced unless options.overwrite (checked for
// all of them before anything is written). Throws perfuse::Error naming the file, camera or option for
// anything wrong: unmatched cameras, a camera whose frame size differs from its rig camera's, a missing mesh,
// a frame id not in the take, a dark model of another size, no raw frame of the range that could be
// developed. A single raw frame that cannot be read or developed is reported in its frame's failed_cameras
// and left out of the session, like a lost one (the CLI then exits 1).
//
// kChunk: every file above but the contact sheet and the manifest, and the chunk record (refused when it
// exists, unless options.overwrite); the rig, calibration and LUT copies that another chunk already wrote
// with the same bytes are kept. report.session is the chunk's part, not read back. kMerge: the same
// options as the chunks (options.frames: the whole range); reads every chunks/*.json of the output
// folder and throws Error naming the frames no record covers, a frame two records cover, a record of
// another take or camera matching, or a developed image a record lists that is not there.
TakeSessionReport session_from_take(
    const RecordedTake& take, const TakeSessionOptions& options,
    const std::function<void(const TakeFrameReport&, std::size_t done, std::size_t total)>& progress = {});

}  // namespace perfuse::capture
