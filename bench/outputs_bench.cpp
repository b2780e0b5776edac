// Writing and reading the inversion's maps: the compression table, and the I/O floor.
//
//   build/bin/outputs_bench --compression-table=DIR [--rounds=3] [--threads=2]
//       Reads DIR/{melanin,haemoglobin,shading,confidence}.exr (a `perfuse invert` output) and writes each
//       map with every OpenEXR compression as float and as half through perfuse::image::write_map, then
//       reads it back with read_map: the file size, the median write and read times, and the largest
//       error of the pixels read back (0 where every bit is kept). Prints a Markdown table (docs/
//       inversion.md, "Outputs").
//   build/bin/outputs_bench --floor [--threads=2] --read FILE... --write FILE...
//       The floor of a stage that reads the --read files and writes the --write files: each --read file
//       read by OpenImageIO in its own pixel type (timed), and each --write file read (not timed) and
//       written again beside itself uncompressed, in its own format and pixel types (timed): the same
//       bytes through the same libraries, with no processing and no compression. Prints JSON
//       {"read_seconds", "write_seconds", "bytes_read", "bytes_written"} (bench/capture_day.py).
//
// Google Benchmark rows (bench/run_peers.py): BM_write_map/perfuse (a noisy 4-MP float map with
// invert's defaults for a melanin map) beside BM_write_map/peer_uncompressed (the same pixels through
// OpenImageIO, no compression).
#include <benchmark/benchmark.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "perfuse/base/threads.h"
#include "perfuse/capture/inversion_outputs.h"
#include "perfuse/image/io.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::image::PixelType;

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Process CPU time (every thread), in seconds: steadier than wall time on a loaded machine.
double cpu_seconds() {
  return double(std::clock()) / CLOCKS_PER_SEC;
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : (values[n / 2 - 1] + values[n / 2]) / 2;
}

// The largest |read back - written| over the finite pixels, relative to |written| where `relative`.
double largest_error(const Map& written, const Map& read, bool relative) {
  double worst = 0;
  for (std::size_t i = 0, n = written.pixel_count() * written.channels(); i < n; ++i) {
    const double a = written.data()[i], b = read.data()[i];
    if (!std::isfinite(a)) {
      if (std::isfinite(b)) worst = INFINITY;
      continue;
    }
    double error = std::abs(b - a);
    if (relative) error = a == 0 ? (b == 0 ? 0 : INFINITY) : error / std::abs(a);
    worst = std::max(worst, error);
  }
  return worst;
}

int compression_table(const fs::path& folder, int rounds) {
  const fs::path scratch = fs::temp_directory_path() / "perfuse_outputs_bench";
  fs::create_directories(scratch);
  const char* compressions[] = {"none", "zips", "zip", "zip:1", "piz", "pxr24", "dwaa"};
  std::printf(
      "| map | pixels | compression | MB | write ms (wall) | write ms (CPU) | read ms (wall) | read ms (CPU) "
      "| "
      "largest error read back |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const char* name : {"melanin", "haemoglobin", "shading", "confidence"}) {
    const Map map = perfuse::image::read_map(folder / (std::string(name) + ".exr"));
    for (const PixelType type : {PixelType::kFloat, PixelType::kHalf}) {
      for (const char* compression : compressions) {
        perfuse::image::WriteOptions options;
        options.pixel_type = type;
        options.compression = compression;
        const fs::path path = scratch / (std::string(name) + ".exr");
        std::vector<double> writes, reads, write_cpu, read_cpu;
        Map back;
        for (int r = 0; r < rounds; ++r) {
          auto start = std::chrono::steady_clock::now();
          double cpu = cpu_seconds();
          perfuse::image::write_map(map, path, options);
          writes.push_back(seconds_since(start));
          write_cpu.push_back(cpu_seconds() - cpu);
          start = std::chrono::steady_clock::now();
          cpu = cpu_seconds();
          back = perfuse::image::read_map(path);
          reads.push_back(seconds_since(start));
          read_cpu.push_back(cpu_seconds() - cpu);
        }
        // Chromophores and shading relative to the value; confidence (0..1) and its integer flags absolute.
        const bool relative = std::strcmp(name, "confidence") != 0;
        const double error = largest_error(map, back, relative);
        char error_text[64] = "0 (every bit)";
        if (error != 0)
          std::snprintf(error_text, sizeof error_text, "%.2g %s", error, relative ? "relative" : "absolute");
        std::printf("| %s | %s | %s | %.1f | %.0f | %.0f | %.0f | %.0f | %s |\n", name,
                    type == PixelType::kFloat ? "float" : "half", compression, fs::file_size(path) / 1e6,
                    median(writes) * 1e3, median(write_cpu) * 1e3, median(reads) * 1e3,
                    median(read_cpu) * 1e3, error_text);
        std::fflush(stdout);
      }
    }
  }
  fs::remove_all(scratch);
  return 0;
}

// The floor of reading `reads` and writing `writes` (see the header comment).
int floor(const std::vector<std::string>& reads, const std::vector<std::string>& writes) {
  double read_seconds = 0, write_seconds = 0;
  std::uintmax_t bytes_read = 0, bytes_written = 0;
  // One file's pixels in its own pixel types (per channel where they differ), as OpenImageIO reads them.
  const auto load = [](const std::string& path, OIIO::ImageSpec& spec, std::vector<unsigned char>& pixels) {
    auto input = OIIO::ImageInput::open(path);
    if (!input) {
      std::fprintf(stderr, "outputs_bench: cannot read %s: %s\n", path.c_str(), OIIO::geterror().c_str());
      std::exit(1);
    }
    spec = input->spec();
    pixels.resize(spec.image_bytes(true));
    input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeUnknown, pixels.data());
    input->close();
  };
  OIIO::ImageSpec spec;
  std::vector<unsigned char> pixels;
  for (const std::string& path : reads) {
    const auto start = std::chrono::steady_clock::now();
    load(path, spec, pixels);
    read_seconds += seconds_since(start);
    bytes_read += pixels.size();
  }
  for (const std::string& path : writes) {
    load(path, spec, pixels);
    const fs::path target = fs::path(path).parent_path() / (".floor" + fs::path(path).extension().string());
    spec.attribute("compression", "none");
    spec.attribute("png:compressionLevel", 0);
    const auto start = std::chrono::steady_clock::now();
    auto output = OIIO::ImageOutput::create(target.string());
    if (!output || !output->open(target.string(), spec) ||
        !output->write_image(OIIO::TypeUnknown, pixels.data()) || !output->close()) {
      std::fprintf(stderr, "outputs_bench: cannot write %s\n", target.c_str());
      return 1;
    }
    output.reset();
    fs::rename(target, fs::path(path).parent_path() / (".floor2" + fs::path(path).extension().string()));
    write_seconds += seconds_since(start);
    bytes_written += pixels.size();
    fs::remove(fs::path(path).parent_path() / (".floor2" + fs::path(path).extension().string()));
  }
  std::printf(
      "{\"read_seconds\": %.6f, \"write_seconds\": %.6f, \"bytes_read\": %ju, \"bytes_written\": %ju}\n",
      read_seconds, write_seconds, bytes_read, bytes_written);
  return 0;
}

// A noisy 2048 x 2048 melanin-like map (values 0.02..0.2 with 1 % noise): the low bits are noise, as in
// a real inversion.
const Map& noisy_map() {
  static const Map map = [] {
    Map m(2048, 2048, {"melanin"});
    std::mt19937 rng(1);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    for (int y = 0; y < m.height(); ++y)
      for (int x = 0; x < m.width(); ++x)
        m.at(x, y, 0) = (0.02f + 0.18f * x / m.width()) * (1 + noise(rng));
    return m;
  }();
  return map;
}

void write_map_perfuse(benchmark::State& state) {
  const fs::path path = fs::temp_directory_path() / "perfuse_outputs_bench_perfuse.exr";
  const auto options = perfuse::capture::inversion_write_options("melanin");
  for (auto _ : state)
    perfuse::image::write_map(noisy_map(), path, options);
  fs::remove(path);
}
void write_map_peer_uncompressed(benchmark::State& state) {
  const fs::path path = fs::temp_directory_path() / "perfuse_outputs_bench_peer.exr";
  const Map& map = noisy_map();
  OIIO::ImageSpec spec(map.width(), map.height(), 1, OIIO::TypeDesc::FLOAT);
  spec.attribute("compression", "none");
  for (auto _ : state) {
    auto output = OIIO::ImageOutput::create(path.string());
    output->open(path.string(), spec);
    output->write_image(OIIO::TypeDesc::FLOAT, map.plane(0));
    output->close();
  }
  fs::remove(path);
}

BENCHMARK(write_map_perfuse)->Name("BM_write_map/perfuse")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(write_map_peer_uncompressed)
    ->Name("BM_write_map/peer_uncompressed")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  std::string table;
  int rounds = 3, threads = 2;
  bool floor_mode = false;
  std::vector<std::string> reads, writes;
  std::vector<std::string>* list = nullptr;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--compression-table=", 0) == 0) {
      table = arg.substr(20), list = nullptr;
    } else if (arg.rfind("--rounds=", 0) == 0) {
      rounds = std::stoi(arg.substr(9)), list = nullptr;
    } else if (arg.rfind("--threads=", 0) == 0) {
      threads = std::stoi(arg.substr(10)), list = nullptr;
    } else if (arg == "--floor") {
      floor_mode = true, list = nullptr;
    } else if (arg == "--read") {
      list = &reads;
    } else if (arg == "--write") {
      list = &writes;
    } else if (list) {
      list->push_back(arg);
    }
  }
  perfuse::set_default_threads(threads);
  OIIO::attribute("threads", threads);
  OIIO::attribute("exr_threads", threads);
  if (!table.empty()) return compression_table(table, rounds);
  if (floor_mode) return floor(reads, writes);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
