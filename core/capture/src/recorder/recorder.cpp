// The recorder (recorder.h): receive threads → RAM ring buffer → writer threads, with every frame
// accounted for. This file: the write side, the control loop and the result; recording_receive.cpp: the
// receive side; record(): the checks before a recording starts and the files after it.
#include "perfuse/capture/recorder.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "camera_index.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/raw_tiff.h"
#include "recording.h"

namespace fs = std::filesystem;

namespace perfuse::capture {

namespace internal {

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::uint64_t host_now_ns() {
  return std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count());
}

// The grouping period: the median interval between a camera's consecutive frames (a line trigger's rate
// is the pulse generator's, not --fps), or 1 / fps when there are too few frames to tell.
std::uint64_t frame_period_ns(const std::vector<std::vector<std::uint64_t>>& times, double fps) {
  std::vector<std::uint64_t> intervals;
  for (const auto& camera : times) {
    for (std::size_t i = 1; i < camera.size(); ++i) {
      if (camera[i] != 0 && camera[i - 1] != 0 && camera[i] > camera[i - 1])
        intervals.push_back(camera[i] - camera[i - 1]);
    }
  }
  if (intervals.size() < 3) return std::uint64_t(1e9 / fps);
  std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2, intervals.end());
  return intervals[intervals.size() / 2];
}

void Recording::write_one(const PendingWrite& pending) {
  CameraRun& run = *runs_[pending.camera];
  FrameRecord record;
  {
    std::lock_guard<std::mutex> lock(run.mutex);
    record = run.frames[pending.record];
  }
  const std::string image = fmt::format("{}/frame_{:06d}.tif", run.name, pending.record);
  std::string failure;
  std::uint64_t bytes = 0;
  if (write_failed_) {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    failure = "not written after an earlier write failure: " + write_error_;
  } else {
    nlohmann::ordered_json description = {
        {"camera", run.info.id},
        {"serial", run.info.serial},
        {"frame_id", record.frame_id},
        {"device_timestamp_ns", record.device_timestamp_ns},
        {"system_timestamp_ns", record.system_timestamp_ns},
        {"exposure_us", record.exposure_us},
        {"gain", record.gain},
        {"pixel_format", run.state.format.pixel_format},
        {"significant_bits", run.state.format.significant_bits},
        {"temperature_c",
         record.temperature_c ? nlohmann::ordered_json(*record.temperature_c) : nlohmann::ordered_json()}};
    FrameToWrite frame{options_.out_dir / image, &run.state.format, ring_->data(pending.slot),
                       description.dump()};
    try {
      bytes = writer_(frame);
    } catch (const std::exception& error) {
      failure = error.what();
      std::lock_guard<std::mutex> lock(queue_mutex_);
      if (!write_failed_.exchange(true)) write_error_ = failure;
    }
  }
  ring_->release(pending.slot);
  std::lock_guard<std::mutex> lock(run.mutex);
  FrameRecord& stored = run.frames[pending.record];
  if (failure.empty()) {
    stored.written = true;
    stored.image = image;
    stored.bytes = bytes;
    bytes_written_ += bytes;
  } else {
    stored.loss = LossReason::kWriteFailed;
    stored.detail = failure;
  }
}

void Recording::writer_loop() {
  for (;;) {
    PendingWrite pending;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_ready_.wait(lock, [&] { return !queue_.empty() || receivers_finished_; });
      if (queue_.empty()) return;
      pending = queue_.front();
      queue_.pop_front();
    }
    write_one(pending);
  }
}

RecorderStatus Recording::status(double elapsed, double dt) {
  std::vector<std::uint64_t>& last_accounted = status_last_accounted_;
  std::uint64_t& last_bytes = status_last_bytes_;
  RecorderStatus status;
  status.elapsed_s = elapsed;
  last_accounted.resize(runs_.size(), 0);
  for (std::size_t c = 0; c < runs_.size(); ++c) {
    const std::uint64_t accounted = runs_[c]->accounted;
    status.cameras.push_back(runs_[c]->name);
    status.received.push_back(accounted);
    status.fps.push_back(dt > 0 ? double(accounted - last_accounted[c]) / dt : 0.0);
    last_accounted[c] = accounted;
    std::lock_guard<std::mutex> lock(runs_[c]->mutex);
    for (const FrameRecord& record : runs_[c]->frames)
      status.lost += record.loss ? 1 : 0;
  }
  status.buffer_used_slots = ring_->used();
  status.buffer_slots = ring_->slots();
  status.bytes_written = bytes_written_;
  status.write_mb_s = dt > 0 ? double(status.bytes_written - last_bytes) / dt / 1e6 : 0.0;
  last_bytes = status.bytes_written;
  return status;
}

void Recording::control_loop() {
  double last_status = 0.0;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const double elapsed = seconds_since(start_);
    if (options_.stop_requested && options_.stop_requested->load()) {
      stop_reason_ = "stopped";
      break;
    }
    if (write_failed_) {
      stop_reason_ = "write_failed";
      break;
    }
    if (options_.seconds && elapsed >= *options_.seconds) {
      stop_reason_ = "duration";
      break;
    }
    bool all_done = true, all_failed = true;
    for (const auto& run : runs_) {
      all_done = all_done && run->done;
      all_failed = all_failed && run->failed;
    }
    if (all_done) {
      stop_reason_ = all_failed ? "camera_failed" : "frames";
      break;
    }
    if (options_.on_status && elapsed - last_status >= options_.status_period_s) {
      options_.on_status(status(elapsed, elapsed - last_status));
      last_status = elapsed;
    }
  }
}

RecordingResult Recording::run() {
  start_cameras();
  start_ = Clock::now();
  std::vector<std::thread> writers, receivers;
  for (int i = 0; i < std::max(1, options_.writer_threads); ++i)
    writers.emplace_back([this] { writer_loop(); });
  for (std::size_t c = 0; c < runs_.size(); ++c)
    receivers.emplace_back([this, c] { receive_loop(c); });
  std::thread trigger;
  bool software = false;
  for (const auto& run : runs_)
    software = software || run->state.trigger == TriggerMode::kSoftware;
  if (software) trigger = std::thread([this] { trigger_loop(); });

  control_loop();
  stop_ = true;
  recorded_seconds_ = seconds_since(start_);
  for (std::thread& receiver : receivers)
    receiver.join();
  if (trigger.joinable()) trigger.join();
  {
    // Everything already in RAM is still written: stopping keeps what was recorded.
    std::lock_guard<std::mutex> lock(queue_mutex_);
    receivers_finished_ = true;
    queue_ready_.notify_all();
  }
  for (std::thread& writer : writers)
    writer.join();
  if (options_.on_status) {
    const double elapsed = seconds_since(start_);
    options_.on_status(status(elapsed, 0.0));
  }
  return finish();
}

RecordingResult Recording::finish() {
  RecordingResult result;
  result.seconds = recorded_seconds_;
  result.drain_seconds = seconds_since(start_) - recorded_seconds_;
  result.stop_reason = stop_reason_;
  result.write_error = write_error_;
  result.bytes_written = bytes_written_;
  result.buffer_slots = ring_->slots();
  result.max_buffer_slots_used = ring_->max_used();

  std::vector<std::vector<FrameStamp>> stamps;
  std::vector<std::vector<std::uint64_t>> times;
  for (const auto& run : runs_) {
    std::vector<FrameStamp> camera_stamps;
    std::vector<std::uint64_t> camera_times;
    for (const FrameRecord& record : run->frames) {
      camera_stamps.push_back({record.system_timestamp_ns, record.frame_id, record.frame_id_known});
      camera_times.push_back(record.system_timestamp_ns);
    }
    stamps.push_back(std::move(camera_stamps));
    times.push_back(std::move(camera_times));
  }
  result.groups = group_frames(stamps, frame_period_ns(times, options_.fps));

  for (std::size_t c = 0; c < runs_.size(); ++c) {
    CameraRun& run = *runs_[c];
    for (std::size_t g = 0; g < result.groups.size(); ++g) {
      if (result.groups[g].frames[c] >= 0)
        run.frames[std::size_t(result.groups[g].frames[c])].group = std::int64_t(g);
    }
    if (run.failed) {
      // The frames a failed camera still owed: to --frames, or one per later group it is missing from.
      std::vector<std::size_t> missing_groups;
      for (std::size_t g = 0; g < result.groups.size(); ++g) {
        if (result.groups[g].frames[c] < 0 && result.groups[g].time_ns >= run.failed_at_ns)
          missing_groups.push_back(g);
      }
      const std::size_t owed =
          options_.frames
              ? std::size_t(std::max<std::int64_t>(0, *options_.frames - std::int64_t(run.accounted)))
              : missing_groups.size();
      const std::size_t first = run.frames.size();
      add_lost(run, LossReason::kCameraError, run.error, owed);
      for (std::size_t i = 0; i < owed && i < missing_groups.size(); ++i) {
        run.frames[first + i].group = std::int64_t(missing_groups[i]);
        result.groups[missing_groups[i]].frames[c] = std::int64_t(first + i);
      }
    }
    CameraReport report;
    report.name = run.name;
    report.info = run.info;
    report.state = run.state;
    report.frames = run.frames;
    report.counters = run.counters;
    report.duplicates_ignored = run.duplicates;
    report.error = run.error;
    for (const FrameRecord& record : run.frames)
      (record.written ? report.written : report.lost) += 1;
    result.cameras.push_back(std::move(report));
  }
  return result;
}

}  // namespace internal

namespace {

using internal::Recording;

void validate(const std::vector<RecorderCamera>& cameras, const RecorderOptions& options) {
  if (cameras.empty())
    throw Error(ErrorCode::kInvalidArgument, "no camera to record: expected at least one --camera");
  if (options.frames.has_value() == options.seconds.has_value()) {
    throw Error(ErrorCode::kInvalidArgument, "expected exactly one of --frames N and --seconds S");
  }
  if (options.frames && *options.frames <= 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--frames {}: expected a positive count", *options.frames));
  }
  if (options.seconds && !(*options.seconds > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--seconds {}: expected a positive duration", *options.seconds));
  }
  if (!(options.fps > 0 && options.fps <= 1000)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--fps {}: expected 0 < fps <= 1000", options.fps));
  }
  std::set<std::string> ids, names, serials;
  for (const RecorderCamera& camera : cameras) {
    if (!camera.source) throw Error(ErrorCode::kInternal, "recorder: a camera without a source");
    const CameraInfo info = camera.source->info();
    const std::string name = camera.name.empty() ? camera_folder_name(info.id) : camera.name;
    const std::string serial = info.vendor + "/" + info.model + "/" + info.serial;
    if (!ids.insert(info.id).second || !names.insert(name).second ||
        (!info.serial.empty() && !serials.insert(serial).second)) {
      throw Error(ErrorCode::kInvalidArgument, "camera " + info.id + " (serial " + info.serial +
                                                   ") is given twice; expected distinct cameras");
    }
  }
}

void prepare_out_dir(const fs::path& out_dir, const std::vector<std::string>& names) {
  std::error_code error;
  // A second take into the same folder would mix its frames with the first's.
  if (fs::exists(out_dir / "session.json", error)) {
    throw Error(ErrorCode::kFileWrite, "output folder " + out_dir.string() +
                                           " already holds a session (session.json); choose a new --out-dir");
  }
  fs::create_directories(out_dir, error);
  check_writable_target(out_dir / "session.json");
  for (const std::string& name : names) {
    fs::create_directories(out_dir / name, error);
    if (error) {
      throw Error(ErrorCode::kFileWrite,
                  "cannot create camera folder " + (out_dir / name).string() + ": " + error.message());
    }
  }
}

}  // namespace

RecordingResult record(std::vector<RecorderCamera> cameras, const RecorderOptions& options,
                       const std::function<void(const std::string&)>& warn) {
  validate(cameras, options);
  Recording recording(cameras, options);
  std::vector<std::string> names;
  for (const RecorderCamera& camera : cameras) {
    names.push_back(camera.name.empty() ? camera_folder_name(camera.source->info().id) : camera.name);
  }
  recording.configure(cameras);
  recording.allocate_ring();
  prepare_out_dir(options.out_dir, names);

  const std::uint64_t estimate = recording.estimated_bytes();
  std::error_code error;
  const fs::space_info space = fs::space(options.out_dir, error);
  if (!error && warn && space.available < estimate) {
    warn(fmt::format(
        "the recording needs about {:.1f} GB but {} has only {:.1f} GB free; it will stop when the "
        "disk is full",
        estimate / 1e9, options.out_dir.string(), space.available / 1e9));
  }

  RecordingResult result = recording.run();
  try {
    for (const CameraReport& camera : result.cameras)
      write_camera_index(camera, options.out_dir);
    result.manifest = write_session_manifest(result, options);
  } catch (const Error& failure) {
    // The frames on disk stay; say what they are, since the manifest that lists them is missing.
    throw Error(failure.code(),
                std::string(failure.what()) + "; the frames written are kept: " + result.summary());
  }
  return result;
}

}  // namespace perfuse::capture
