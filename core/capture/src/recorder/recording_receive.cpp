// Receive side of a recording (recording.h): one thread per camera copies frames into the ring and
// accounts for every frame id — gaps, late and repeated deliveries, underruns, broken frames — and the
// software trigger.
#include <algorithm>
#include <cmath>
#include <thread>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "recording.h"

namespace perfuse::capture::internal {

namespace {

// GigE Vision 1.x block ids are 16-bit and skip 0 when they wrap; larger ids are 64-bit (GigE Vision 2).
bool short_ids(std::uint64_t a, std::uint64_t b) {
  return a != 0 && b != 0 && a <= 0xffff && b <= 0xffff;
}

std::uint64_t next_frame_id(std::uint64_t id) {
  return id == 0xffff ? 1 : id + 1;
}

// True when `id` is a frame from before `last` (a late arrival), not a new one.
bool id_is_behind(std::uint64_t last, std::uint64_t id) {
  if (short_ids(last, id)) {
    const std::uint64_t back = (last + 0xffff - id) % 0xffff;
    return back > 0 && back < 1024;
  }
  return id <= last;
}

}  // namespace

void Recording::start_cameras() {
  for (std::size_t c = 0; c < runs_.size(); ++c) {
    try {
      runs_[c]->source->start();
    } catch (...) {
      for (std::size_t started = 0; started < c; ++started)
        runs_[started]->source->stop();
      throw;
    }
  }
}

void Recording::add_lost(CameraRun& run, LossReason reason, const std::string& detail, std::size_t count) {
  std::lock_guard<std::mutex> lock(run.mutex);
  add_lost_locked(run, reason, detail, count);
}

void Recording::add_lost_locked(CameraRun& run, LossReason reason, const std::string& detail,
                                std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    FrameRecord record;
    record.exposure_us = run.state.exposure_us;
    record.gain = run.state.gain;
    record.loss = reason;
    record.detail = detail;
    run.frames.push_back(record);
  }
  run.accounted += count;
}

void Recording::fail_camera(CameraRun& run, const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(run.mutex);
    run.error = why;
    // After its last frame: the groups from then on are the ones it owes.
    run.failed_at_ns = host_now_ns();
    for (auto it = run.frames.rbegin(); it != run.frames.rend(); ++it) {
      if (it->system_timestamp_ns != 0) {
        run.failed_at_ns = it->system_timestamp_ns + 1;
        break;
      }
    }
  }
  run.failed = true;
}

void Recording::handle_frame(std::size_t camera, const ReceivedFrame& frame, int slot,
                             const std::optional<double>& temperature) {
  CameraRun& run = *runs_[camera];
  const SourceCounters counters = run.source->counters();
  std::uint64_t underruns = counters.underruns - std::min(counters.underruns, run.underruns_seen);
  run.underruns_seen = counters.underruns;

  FrameRecord record;
  record.frame_id = frame.frame_id;
  record.frame_id_known = frame.frame_id_known;
  record.device_timestamp_ns = frame.device_timestamp_ns;
  record.system_timestamp_ns = frame.system_timestamp_ns ? frame.system_timestamp_ns : host_now_ns();
  record.exposure_us = run.state.exposure_us;
  record.gain = run.state.gain;
  record.temperature_c = temperature;
  if (frame.kind == ReceivedFrame::Kind::kDropped) {
    record.loss = frame.loss;
    record.detail = frame.detail;
    if (slot >= 0) ring_->release(slot);
    slot = -1;
  }

  std::size_t index;
  {
    std::lock_guard<std::mutex> lock(run.mutex);
    const bool late = frame.frame_id_known && run.have_last_id && id_is_behind(run.last_id, frame.frame_id);
    auto open = late ? run.open_gaps.find(frame.frame_id) : run.open_gaps.end();
    if (late && open == run.open_gaps.end()) {
      // An id already accounted for (written or lost): the transport delivered it twice. Not a frame.
      if (slot >= 0) ring_->release(slot);
      run.duplicates += 1;
      return;
    }
    if (open != run.open_gaps.end()) {
      // A frame the transport completed after later ones: it takes the place its missing id held.
      index = open->second;
      run.frames[index] = record;
      run.open_gaps.erase(open);
    } else {
      if (frame.frame_id_known && run.have_last_id && !late) account_gap(run, frame.frame_id, underruns);
      if (underruns > 0) {
        // Underruns that used no id (Aravis' simulator numbers only the frames it delivers).
        add_lost_locked(run, LossReason::kStreamUnderrun, "no free stream buffer (transport underrun)",
                        underruns);
      }
      if (frame.frame_id_known && !late) {
        run.have_last_id = true;
        run.last_id = frame.frame_id;
        run.drops_without_id.clear();
      } else if (!frame.frame_id_known && frame.kind == ReceivedFrame::Kind::kDropped) {
        run.drops_without_id.push_back(run.frames.size());
      }
      index = run.frames.size();
      run.frames.push_back(record);
      run.accounted += 1;
    }
  }
  if (slot >= 0) {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    queue_.push_back({camera, index, slot});
    queue_ready_.notify_one();
  }
}

void Recording::account_gap(CameraRun& run, std::uint64_t id, std::uint64_t& underruns) {
  // The ids between the last frame and this one, in order. Frames that arrived broken without their
  // id took the first of them; underruns (which use ids on GigE Vision) the next; the rest never came.
  std::vector<std::uint64_t> missing;
  for (std::uint64_t next = next_frame_id(run.last_id); next != id && missing.size() < 100000;
       next = next_frame_id(next)) {
    missing.push_back(next);
  }
  std::size_t used = 0;
  for (std::size_t drop : run.drops_without_id) {
    if (used == missing.size()) break;
    run.frames[drop].frame_id = missing[used++];
    run.frames[drop].frame_id_known = true;
  }
  for (; used < missing.size(); ++used) {
    FrameRecord record;
    record.frame_id = missing[used];
    record.frame_id_known = true;
    record.exposure_us = run.state.exposure_us;
    record.gain = run.state.gain;
    if (underruns > 0) {
      --underruns;
      record.loss = LossReason::kStreamUnderrun;
      record.detail = "no free stream buffer (transport underrun)";
    } else {
      record.loss = LossReason::kNetwork;
      record.detail = "frame id never arrived";
    }
    run.open_gaps[record.frame_id] = run.frames.size();
    run.frames.push_back(record);
    run.accounted += 1;
  }
}

void Recording::receive_loop(std::size_t camera) {
  CameraRun& run = *runs_[camera];
  const bool may_time_out = run.state.trigger != TriggerMode::kLine;
  const std::chrono::milliseconds timeout =
      options_.camera_timeout.count() > 0
          ? options_.camera_timeout
          : std::max(std::chrono::milliseconds(2000),
                     std::chrono::milliseconds(std::int64_t(5000 / options_.fps)));
  Clock::time_point last_frame = Clock::now(), last_temperature = Clock::now() - std::chrono::hours(1);
  std::optional<double> temperature;
  int slot = -1;
  const FrameDestination destination = [&](std::size_t bytes) -> std::uint8_t* {
    if (bytes > ring_->slot_bytes()) return nullptr;
    slot = ring_->acquire();
    return slot < 0 ? nullptr : ring_->data(slot);
  };
  try {
    while (!stop_ && !camera_done(run)) {
      if (seconds_since(last_temperature) >= options_.temperature_period_s) {
        temperature = run.source->temperature_c();
        last_temperature = Clock::now();
      }
      slot = -1;
      const ReceivedFrame frame = run.source->receive(kPoll, destination);
      if (frame.kind == ReceivedFrame::Kind::kDisconnected) {
        fail_camera(run, "camera disconnected: " + frame.detail);
        break;
      }
      if (frame.kind == ReceivedFrame::Kind::kTimeout) {
        if (may_time_out && Clock::now() - last_frame > timeout) {
          fail_camera(run,
                      fmt::format("no frame for {:.1f} s", std::chrono::duration<double>(timeout).count()));
          break;
        }
        continue;
      }
      last_frame = Clock::now();
      handle_frame(camera, frame, slot, temperature);
    }
  } catch (const std::exception& error) {
    if (slot >= 0) ring_->release(slot);
    fail_camera(run, std::string("receive failed: ") + error.what());
  }
  run.counters = run.source->counters();
  run.source->stop();
  run.done = true;
}

void Recording::trigger_loop() {
  const auto period = std::chrono::nanoseconds(std::int64_t(1e9 / options_.fps));
  auto next = Clock::now();
  while (!stop_) {
    bool any = false;
    for (const auto& run : runs_) {
      if (run->done || run->failed) continue;
      any = true;
      run->source->software_trigger();
    }
    if (!any) return;
    next += period;
    while (!stop_ && Clock::now() < next) {
      std::this_thread::sleep_for(
          std::min<Clock::duration>(next - Clock::now(), std::chrono::milliseconds(10)));
    }
  }
}

}  // namespace perfuse::capture::internal
