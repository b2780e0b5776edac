// The recording engine behind record() (recorder.h), shared by its two halves: recording_receive.cpp
// (cameras → ring, with the accounting of every frame id) and recorder.cpp (ring → disk, control, result).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "frame_ring.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/raw_tiff.h"
#include "perfuse/capture/recorder.h"

namespace perfuse::capture::internal {

using Clock = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kPoll{100};

double seconds_since(Clock::time_point start);
std::uint64_t host_now_ns();
// The grouping period: the median interval between a camera's consecutive frames, or 1 / fps.
std::uint64_t frame_period_ns(const std::vector<std::vector<std::uint64_t>>& times, double fps);

// One camera during a recording. `frames` is shared by its receive thread and the writers: under `mutex`.
struct CameraRun {
  std::string name;
  CameraSource* source = nullptr;
  CameraInfo info;
  CameraState state;
  std::mutex mutex;
  std::vector<FrameRecord> frames;
  std::atomic<std::uint64_t> accounted{0};
  std::atomic<bool> done{false};
  std::atomic<bool> failed{false};
  std::string error;
  std::uint64_t failed_at_ns = 0;  // host time of the failure
  SourceCounters counters;
  // Receive thread only.
  bool have_last_id = false;
  std::uint64_t last_id = 0;
  std::uint64_t underruns_seen = 0;
  std::vector<std::size_t> drops_without_id;       // broken frames without an id since the last id
  std::uint64_t duplicates = 0;                    // deliveries of an id already accounted for
  std::map<std::uint64_t, std::size_t> open_gaps;  // missing id → its lost record, until it turns up
};

struct PendingWrite {
  std::size_t camera;
  std::size_t record;
  int slot;
};

class Recording {
 public:
  Recording(std::vector<RecorderCamera>& cameras, const RecorderOptions& options) : options_(options) {
    for (RecorderCamera& camera : cameras) {
      auto run = std::make_unique<CameraRun>();
      run->source = camera.source.get();
      run->info = camera.source->info();
      run->name = camera.name.empty() ? camera_folder_name(run->info.id) : camera.name;
      runs_.push_back(std::move(run));
    }
    writer_ = options.frame_writer ? options.frame_writer : [](const FrameToWrite& frame) {
      return write_raw_tiff(frame.path, *frame.format, frame.pixels, frame.description);
    };
  }

  void configure(const std::vector<RecorderCamera>& cameras) {
    for (std::size_t c = 0; c < runs_.size(); ++c) {
      CameraSettings settings = cameras[c].settings;
      // A line trigger's rate is the pulse generator's: a frame-rate limit could only drop pulses.
      if (!settings.frame_rate_hz && settings.trigger != TriggerMode::kLine) {
        settings.frame_rate_hz = options_.fps;
      }
      runs_[c]->state = runs_[c]->source->configure(settings);
    }
  }

  std::uint64_t estimated_bytes() const {
    std::uint64_t total = 0;
    for (const auto& run : runs_) {
      const double frames = options_.frames ? double(*options_.frames) : options_.fps * *options_.seconds;
      total += std::uint64_t(std::ceil(frames) * double(raw_tiff_bytes(run->state.format, 400)));
    }
    return total;
  }

  void allocate_ring() {
    std::size_t slot_bytes = 0;
    for (const auto& run : runs_)
      slot_bytes = std::max(slot_bytes, run->state.format.frame_bytes);
    // Capped at 65536 slots: tiny test frames would otherwise make a free list of millions of entries.
    const std::uint64_t slots =
        std::min<std::uint64_t>(options_.buffer_bytes / std::max<std::size_t>(slot_bytes, 1), 65536);
    if (slots < 2) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--buffer {} bytes holds fewer than 2 frames of {} bytes; expected at least {}",
                              options_.buffer_bytes, slot_bytes, 2 * slot_bytes));
    }
    try {
      ring_ = std::make_unique<FrameRing>(slot_bytes, std::size_t(slots));
    } catch (const std::bad_alloc&) {
      throw Error(ErrorCode::kOutOfMemory,
                  fmt::format("--buffer {} bytes cannot be allocated; choose a smaller buffer",
                              options_.buffer_bytes));
    }
  }

  RecordingResult run();

 private:
  void start_cameras();
  void receive_loop(std::size_t camera);
  void handle_frame(std::size_t camera, const ReceivedFrame& frame, int slot,
                    const std::optional<double>& temperature);
  void add_lost(CameraRun& run, LossReason reason, const std::string& detail, std::size_t count);
  void add_lost_locked(CameraRun& run, LossReason reason, const std::string& detail, std::size_t count);
  void account_gap(CameraRun& run, std::uint64_t id, std::uint64_t& underruns);
  void fail_camera(CameraRun& run, const std::string& why);
  void writer_loop();
  void write_one(const PendingWrite& pending);
  void trigger_loop();
  void control_loop();
  RecorderStatus status(double elapsed, double dt);
  RecordingResult finish();
  bool camera_done(const CameraRun& run) const {
    return options_.frames && run.accounted.load() >= std::uint64_t(*options_.frames);
  }

  const RecorderOptions& options_;
  std::vector<std::unique_ptr<CameraRun>> runs_;
  FrameWriter writer_;
  std::unique_ptr<FrameRing> ring_;
  Clock::time_point start_;

  std::atomic<bool> stop_{false};
  std::string stop_reason_;
  std::mutex queue_mutex_;
  std::condition_variable queue_ready_;
  std::deque<PendingWrite> queue_;
  bool receivers_finished_ = false;  // under queue_mutex_
  std::atomic<bool> write_failed_{false};
  std::string write_error_;  // under queue_mutex_
  std::atomic<std::uint64_t> bytes_written_{0};
  std::vector<std::uint64_t> status_last_accounted_;  // control thread only
  std::uint64_t status_last_bytes_ = 0;
  double recorded_seconds_ = 0.0;
};

}  // namespace perfuse::capture::internal
