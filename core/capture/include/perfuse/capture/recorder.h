// perfuse/capture/recorder.h — synchronised multi-camera recording that never drops a frame silently.
//
// record() runs one receive thread per camera, a RAM ring buffer of fixed-size slots (as many frames as
// fit in RecorderOptions::buffer_bytes), and writer threads that drain it to disk as raw 16-bit TIFF
// (raw_tiff.h). The disk never stalls acquisition: when it falls behind, the ring absorbs the burst, and
// only when the ring is full is a frame lost — and then it is reported, with the reason. Every frame a
// camera produced ends up in exactly one place: written, or in the lost list (LossReason).
//
// On stop (frames reached, duration reached, stop flag set by SIGINT/SIGTERM, a camera or the disk
// failing) everything already in RAM is written, then per-camera index files and the session manifest
// (session.json, docs/capture_recorder.md) are written atomically. Frames are grouped across cameras by
// host arrival time (one group per trigger), with the measured skew per group.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/capture/camera_source.h"

namespace perfuse::capture {

// One camera to record: the opened source, what to set on it, and the folder name of its frames
// (empty: derived from the camera id).
struct RecorderCamera {
  std::unique_ptr<CameraSource> source;
  CameraSettings settings;
  std::string name;
};

// Everything the recorder knows about one frame a camera produced.
struct FrameRecord {
  std::uint64_t frame_id = 0;
  bool frame_id_known = false;
  std::uint64_t device_timestamp_ns = 0;  // 0 when unknown
  std::uint64_t system_timestamp_ns = 0;  // 0 when unknown
  double exposure_us = 0.0;
  double gain = 0.0;
  std::optional<double> temperature_c;
  bool written = false;
  std::optional<LossReason> loss;  // set exactly when !written
  std::string detail;              // why it was lost, in the words of the transport or the writer
  std::string image;               // path relative to the output folder, when written
  std::uint64_t bytes = 0;         // file bytes, when written
  std::int64_t group = -1;         // index into RecordingResult::groups, -1 when in none
};

// What one frame writer call gets.
struct FrameToWrite {
  std::filesystem::path path;
  const FrameFormat* format = nullptr;
  const std::uint8_t* pixels = nullptr;
  std::string description;  // one line of JSON metadata
};
// Stores one frame; returns the bytes written. Throws perfuse::Error on failure (the recording then
// stops cleanly). The default is write_raw_tiff.
using FrameWriter = std::function<std::uint64_t(const FrameToWrite& frame)>;

// A snapshot for the live status line.
struct RecorderStatus {
  double elapsed_s = 0.0;
  std::vector<std::string> cameras;
  std::vector<double> fps;              // per camera, over the last status period
  std::vector<std::uint64_t> received;  // per camera, frames accounted so far
  std::size_t buffer_used_slots = 0, buffer_slots = 0;
  double write_mb_s = 0.0;  // over the last status period
  std::uint64_t bytes_written = 0;
  std::uint64_t lost = 0;
};
std::string format_status_line(const RecorderStatus& status);

struct RecorderOptions {
  std::filesystem::path out_dir;
  std::string kind = "record";         // "record" or "dark": written into the manifest
  double fps = 15.0;                   // software trigger rate, and the grouping period
  std::optional<std::int64_t> frames;  // frames per camera; or
  std::optional<double> seconds;       // duration (one of the two must be set)
  std::uint64_t buffer_bytes = std::uint64_t(2) << 30;
  int writer_threads = 2;
  FrameWriter frame_writer;  // empty: write_raw_tiff
  // A camera that delivers nothing for this long has failed (free run and software trigger only; a line
  // trigger may pause). Zero: the larger of 2 s and 5 frame periods.
  std::chrono::milliseconds camera_timeout{0};
  double temperature_period_s = 1.0;  // how often each camera's temperature is read
  // Set from another thread or a signal handler to stop; the recording then ends cleanly.
  const std::atomic<bool>* stop_requested = nullptr;
  std::function<void(const RecorderStatus&)> on_status;  // called every status_period_s
  double status_period_s = 0.5;
  std::string tool_version;  // written into the manifest
};

// One group of frames taken by the same trigger: per camera, an index into its frames, or -1.
struct FrameGroup {
  std::uint64_t time_ns = 0;  // earliest host arrival in the group
  std::uint64_t skew_ns = 0;  // latest minus earliest host arrival in the group
  std::vector<std::int64_t> frames;
};

struct CameraReport {
  std::string name;
  CameraInfo info;
  CameraState state;
  std::vector<FrameRecord> frames;  // in arrival order: written and lost
  SourceCounters counters;
  std::uint64_t written = 0, lost = 0;
  std::uint64_t duplicates_ignored = 0;  // a frame id delivered again after it was accounted for
  std::string error;                     // why the camera stopped early; empty when it did not
};

struct RecordingResult {
  std::vector<CameraReport> cameras;
  std::vector<FrameGroup> groups;
  std::string stop_reason;  // "frames", "duration", "stopped", "camera_failed", "write_failed"
  std::string write_error;  // the first writer failure, when there was one
  std::filesystem::path manifest;
  std::uint64_t bytes_written = 0;
  double seconds = 0.0;        // from start to stop (acquisition)
  double drain_seconds = 0.0;  // from stop until the last frame in RAM was written
  std::uint64_t max_buffer_slots_used = 0;
  std::size_t buffer_slots = 0;
  // True when every frame was written and no camera failed.
  bool complete() const;
  // A few lines: per camera written / lost by reason, groups, skew, the stop reason.
  std::string summary() const;
};

// Validates the request (distinct camera ids and names, output folder writable, one of frames/seconds),
// warns through `warn` when the disk looks too small for the estimated size, configures the cameras and
// records. Throws perfuse::Error before recording starts for bad input; once recording, problems end it
// cleanly and are in the result.
RecordingResult record(std::vector<RecorderCamera> cameras, const RecorderOptions& options,
                       const std::function<void(const std::string&)>& warn = {});

// What grouping needs of a frame.
struct FrameStamp {
  std::uint64_t time_ns = 0;  // host arrival; 0: unknown (never grouped)
  std::uint64_t frame_id = 0;
  bool frame_id_known = false;
};

// Groups frames of several cameras, one group per trigger. When every camera's frames have ids, by id
// (a frame that lost its id in transport is left out):
// a camera's ids count its triggers (a frame lost in transport still used its id), so frames of one
// trigger share the id offset from each camera's first frame, and a frame delivered late stays with its
// trigger; the cameras' id offsets are aligned by the arrival times of their first frames (median over
// up to 15 frames). Otherwise by time: a group starts at the earliest ungrouped frame and takes, from
// each camera, at most one frame within half a period of it. `frames[c]` is camera c's frames in
// arrival order; a group's time is its earliest arrival and its skew the latest minus the earliest.
std::vector<FrameGroup> group_frames(const std::vector<std::vector<FrameStamp>>& frames,
                                     std::uint64_t period_ns);

// The session manifest (JSON text) for a result; write_session_manifest writes it atomically to
// out_dir/session.json.
std::string session_manifest_json(const RecordingResult& result, const RecorderOptions& options);
std::filesystem::path write_session_manifest(const RecordingResult& result, const RecorderOptions& options);

// A folder name for a camera id: letters, digits, '.', '-' and '_' kept, anything else '_'.
std::string camera_folder_name(const std::string& id);

// Parses "8G", "512M", "100k", "123456" (bytes, powers of 1024). Throws Error(kInvalidArgument) naming
// `what`.
std::uint64_t parse_byte_size(const std::string& text, const std::string& what);

}  // namespace perfuse::capture
