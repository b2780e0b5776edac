// The capture recorder against the disk it writes to, in the same run (docs/capture_recorder.md).
//
//   BM_write_path/perfuse    four in-process cameras of the thesis rig (2448 × 2050, 16-bit) that never
//                            drop a frame (they wait for the ring), so the recorder's write path runs as
//                            fast as it can: receive copy → ring → writer threads → raw TIFF files → flush.
//   BM_write_path/peer_dd    the same bytes written as one file in 8 MiB blocks and flushed (what
//                            `dd bs=8M conv=fdatasync` measures): the disk's sequential write speed.
//   BM_rig_15fps/perfuse     the rig itself: four cameras paced at 15 fps (526 MB/s), every frame
//                            accounted; counters give MB/s received and written, frames lost, the ring's
//                            peak, and the longest disk stall the ring absorbs at that rate.
//
//   BM_demosaic/perfuse      developing one frame of the rig (2448 × 2050 RGGB) with demosaic_bilinear,
//   BM_demosaic/previous_loop  and with the per-pixel 3 × 3 loop it replaced (the same bits; 2 threads).
//
// A ratio BM_write_path perfuse / peer_dd near 1 means the disk, not the recorder, is the bottleneck.
// Sizes: PERFUSE_RECORDER_BENCH_FRAMES (frames per camera, default 24), PERFUSE_RECORDER_BENCH_SECONDS
// (rig duration, default 4), PERFUSE_RECORDER_BENCH_BUFFER (default 2G), PERFUSE_RECORDER_BENCH_DIR
// (default: the system temp folder; it must be on the disk you mean to measure).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <random>

#include "perfuse/base/parallel.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/capture/recorder.h"

namespace {

using namespace perfuse::capture;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kWidth = 2448, kHeight = 2050, kCameras = 4;
constexpr std::size_t kFrameBytes = std::size_t(kWidth) * kHeight * 2;

long env_number(const char* name, long fallback) {
  const char* text = std::getenv(name);
  return text ? std::strtol(text, nullptr, 10) : fallback;
}

fs::path bench_folder() {
  const char* dir = std::getenv("PERFUSE_RECORDER_BENCH_DIR");
  return fs::path(dir ? dir : fs::temp_directory_path().string()) /
         ("perfuse_recorder_bench_" + std::to_string(::getpid()));
}

std::uint64_t buffer_bytes() {
  const char* text = std::getenv("PERFUSE_RECORDER_BENCH_BUFFER");
  return parse_byte_size(text ? text : "2G", "PERFUSE_RECORDER_BENCH_BUFFER");
}

// Flushes the file system that holds `folder`, so a measured write includes reaching the disk.
void flush_file_system(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::syncfs(fd);
    ::close(fd);
  }
}

// A camera in memory: a 14-bit ramp frame copied out at `fps`, or — fps 0 — as fast as the recorder's ring
// takes frames (it waits for a free slot instead of dropping, like a camera with endless on-board memory).
class SyntheticCamera final : public CameraSource {
 public:
  SyntheticCamera(std::string id, double fps) : id_(std::move(id)), fps_(fps), frame_(kFrameBytes) {
    for (std::size_t i = 0; i < kFrameBytes / 2; ++i)
      reinterpret_cast<std::uint16_t*>(frame_.data())[i] = i % 16384;
  }
  CameraInfo info() const override { return {id_, "Bench", "Synthetic", id_, "memory", "Synthetic"}; }
  CameraState configure(const CameraSettings&) override {
    CameraState state;
    state.format = {{0, 0, kWidth, kHeight}, "Mono14", 16, 14, kFrameBytes};
    state.frame_rate_hz = fps_;
    return state;
  }
  void start() override { start_ = Clock::now(); }
  void stop() override {}
  bool software_trigger() override { return true; }
  ReceivedFrame receive(std::chrono::milliseconds timeout, const FrameDestination& destination) override {
    ReceivedFrame frame;
    if (fps_ > 0) {
      const auto due = start_ + std::chrono::nanoseconds(std::int64_t(1e9 * double(next_) / fps_));
      if (due > Clock::now() + timeout) {
        std::this_thread::sleep_for(timeout);
        return frame;
      }
      std::this_thread::sleep_until(due);
    }
    std::uint8_t* target = destination(kFrameBytes);
    if (!target && fps_ == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));  // wait for the writers
      return frame;
    }
    frame.frame_id = ++next_;
    frame.frame_id_known = true;
    frame.system_timestamp_ns = std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                  std::chrono::system_clock::now().time_since_epoch())
                                                  .count());
    if (target) {
      std::memcpy(target, frame_.data(), kFrameBytes);
      frame.kind = ReceivedFrame::Kind::kFrame;
    } else {
      frame.kind = ReceivedFrame::Kind::kDropped;
      frame.loss = LossReason::kBufferFull;
    }
    return frame;
  }
  std::optional<double> temperature_c() override { return std::nullopt; }
  SourceCounters counters() const override { return {next_, 0, 0}; }

 private:
  std::string id_;
  double fps_;
  std::vector<std::uint8_t> frame_;
  Clock::time_point start_;
  std::uint64_t next_ = 0;
};

std::vector<RecorderCamera> synthetic_cameras(double fps) {
  std::vector<RecorderCamera> cameras;
  for (int c = 0; c < kCameras; ++c) {
    cameras.push_back({std::make_unique<SyntheticCamera>("cam" + std::to_string(c), fps), {}, ""});
  }
  return cameras;
}

void BM_write_path_perfuse(benchmark::State& state) {
  const long frames = env_number("PERFUSE_RECORDER_BENCH_FRAMES", 24);
  std::uint64_t bytes = 0;
  for (auto _ : state) {
    const fs::path folder = bench_folder();
    RecorderOptions options;
    options.out_dir = folder;
    options.frames = frames;
    options.fps = 15.0;
    options.buffer_bytes = buffer_bytes();
    const auto start = Clock::now();
    const RecordingResult result = record(synthetic_cameras(0.0), options);
    flush_file_system(folder);
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - start).count());
    bytes += result.bytes_written;
    std::uint64_t lost = 0;
    for (const CameraReport& camera : result.cameras)
      lost += camera.lost;
    state.counters["lost"] = double(lost);
    fs::remove_all(folder);
  }
  state.SetBytesProcessed(std::int64_t(bytes));
}

void BM_write_path_peer_dd(benchmark::State& state) {
  const long frames = env_number("PERFUSE_RECORDER_BENCH_FRAMES", 24);
  const std::uint64_t total = std::uint64_t(frames) * kCameras * kFrameBytes;
  std::vector<std::uint8_t> block(8 << 20, 0x5a);
  for (auto _ : state) {
    const fs::path folder = bench_folder();
    fs::create_directories(folder);
    const fs::path path = folder / "dd.bin";
    const auto start = Clock::now();
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    for (std::uint64_t done = 0; fd >= 0 && done < total;) {
      const std::size_t chunk = std::size_t(std::min<std::uint64_t>(block.size(), total - done));
      const ssize_t written = ::write(fd, block.data(), chunk);
      if (written <= 0) break;
      done += std::uint64_t(written);
    }
    if (fd >= 0) {
      ::fdatasync(fd);
      ::close(fd);
    }
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - start).count());
    fs::remove_all(folder);
  }
  state.SetBytesProcessed(std::int64_t(total * state.iterations()));
}

void BM_rig_15fps_perfuse(benchmark::State& state) {
  const double seconds = double(env_number("PERFUSE_RECORDER_BENCH_SECONDS", 4));
  for (auto _ : state) {
    const fs::path folder = bench_folder();
    RecorderOptions options;
    options.out_dir = folder;
    options.seconds = seconds;
    options.fps = 15.0;
    options.buffer_bytes = buffer_bytes();
    const auto start = Clock::now();
    const RecordingResult result = record(synthetic_cameras(15.0), options);
    const double recorded_s = result.seconds;
    flush_file_system(folder);
    const double with_flush_s = std::chrono::duration<double>(Clock::now() - start).count();
    state.SetIterationTime(with_flush_s);
    std::uint64_t frames = 0, lost = 0;
    for (const CameraReport& camera : result.cameras) {
      frames += camera.frames.size();
      lost += camera.lost;
    }
    const double received_mb_s = double(frames) * kFrameBytes / recorded_s / 1e6;
    const double written_mb_s = double(result.bytes_written) / with_flush_s / 1e6;
    state.counters["received_MBps"] = received_mb_s;
    state.counters["written_MBps_incl_flush"] = written_mb_s;
    state.counters["lost"] = double(lost);
    state.counters["ring_peak_frames"] = double(result.max_buffer_slots_used);
    state.counters["ring_frames"] = double(result.buffer_slots);
    // The longest total disk stall the ring rides out at the rig's rate.
    state.counters["absorbs_stall_s"] =
        double(result.buffer_slots) * kFrameBytes / (kCameras * 15.0 * kFrameBytes);
    fs::remove_all(folder);
  }
}

perfuse::image::Map bench_mosaic() {
  perfuse::image::Map mosaic(kWidth, kHeight, {"raw"});
  std::mt19937 random(3);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (std::size_t i = 0; i < mosaic.pixel_count(); ++i)
    mosaic.data()[i] = uniform(random);
  return mosaic;
}

void BM_demosaic_perfuse(benchmark::State& state) {
  const perfuse::image::Map mosaic = bench_mosaic();
  for (auto _ : state)
    benchmark::DoNotOptimize(demosaic_bilinear(mosaic, BayerPattern::kRGGB, 2));
}

// The loop demosaic_bilinear replaced, verbatim (rgb written through at(), 3 × 3 tests per channel).
void BM_demosaic_previous_loop(benchmark::State& state) {
  const perfuse::image::Map mosaic = bench_mosaic();
  const int W = kWidth, H = kHeight;
  const int sites[2][2] = {{0, 1}, {1, 2}};  // RGGB
  const float* samples = mosaic.data();
  for (auto _ : state) {
    perfuse::image::Map rgb(W, H, {"R", "G", "B"});
    perfuse::parallel_chunks(H, 16, 2, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y)
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c) {
            if (sites[y & 1][x & 1] == c) {
              rgb.at(x, y, c) = samples[std::size_t(y) * W + x];
              continue;
            }
            double sum = 0;
            int count = 0;
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int nx = x + dx, ny = y + dy;
                if (nx < 0 || ny < 0 || nx >= W || ny >= H || sites[ny & 1][nx & 1] != c) continue;
                sum += samples[std::size_t(ny) * W + nx], ++count;
              }
            rgb.at(x, y, c) = static_cast<float>(count ? sum / count : 0);
          }
    });
    benchmark::DoNotOptimize(rgb.data());
  }
}

}  // namespace

BENCHMARK(BM_demosaic_perfuse)->Name("BM_demosaic/perfuse")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_demosaic_previous_loop)
    ->Name("BM_demosaic/previous_loop")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_write_path_perfuse)
    ->Name("BM_write_path/perfuse")
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_write_path_peer_dd)
    ->Name("BM_write_path/peer_dd")
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_rig_15fps_perfuse)
    ->Name("BM_rig_15fps/perfuse")
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
