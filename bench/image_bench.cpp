// Image operations against OpenImageIO's ImageBufAlgo, the peer every pipeline already has.
#include <benchmark/benchmark.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <random>

#include "perfuse/image/map_algo.h"

namespace {

constexpr int kSize = 2048;
constexpr int kChannels = 3;

const perfuse::image::Map& source_map() {
  static const perfuse::image::Map map = [] {
    perfuse::image::Map m(kSize, kSize, {"R", "G", "B"});
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    for (std::size_t i = 0; i < m.pixel_count() * kChannels; ++i)
      m.data()[i] = uniform(rng);
    return m;
  }();
  return map;
}

const OIIO::ImageBuf& source_buffer() {
  static const OIIO::ImageBuf buffer = [] {
    const auto& map = source_map();
    OIIO::ImageBuf b(OIIO::ImageSpec(kSize, kSize, kChannels, OIIO::TypeDesc::FLOAT));
    auto* pixels = static_cast<float*>(b.localpixels());
    for (std::size_t p = 0; p < map.pixel_count(); ++p)
      for (int c = 0; c < kChannels; ++c)
        pixels[p * kChannels + c] = map.plane(c)[p];
    return b;
  }();
  return buffer;
}

void set_pixels(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations() * std::int64_t(kSize) * kSize);
}

void downsample_perfuse(benchmark::State& state) {
  const auto& map = source_map();
  for (auto _ : state)
    benchmark::DoNotOptimize(perfuse::image::downsample_box(map, 8, 1));
  set_pixels(state);
}
void downsample_peer_oiio(benchmark::State& state) {
  const auto& buffer = source_buffer();
  const OIIO::ROI roi(0, kSize / 8, 0, kSize / 8, 0, 1, 0, kChannels);
  for (auto _ : state)
    benchmark::DoNotOptimize(OIIO::ImageBufAlgo::resize(buffer, "box", 1.0f, roi, 1));
  set_pixels(state);
}

void resample_perfuse(benchmark::State& state) {
  const auto& map = source_map();
  for (auto _ : state)
    benchmark::DoNotOptimize(perfuse::image::resample_bilinear(map, 3000, 3000, 1));
  set_pixels(state);
}
void resample_peer_oiio(benchmark::State& state) {
  const auto& buffer = source_buffer();
  const OIIO::ROI roi(0, 3000, 0, 3000, 0, 1, 0, kChannels);
  for (auto _ : state)
    benchmark::DoNotOptimize(OIIO::ImageBufAlgo::resample(buffer, true, roi, 1));
  set_pixels(state);
}

void stats_perfuse(benchmark::State& state) {
  const auto& map = source_map();
  for (auto _ : state)
    benchmark::DoNotOptimize(perfuse::image::channel_stats(map, {}, 1));
  set_pixels(state);
}
void stats_peer_oiio(benchmark::State& state) {
  const auto& buffer = source_buffer();
  for (auto _ : state)
    benchmark::DoNotOptimize(OIIO::ImageBufAlgo::computePixelStats(buffer, {}, 1));
  set_pixels(state);
}

}  // namespace

// Single-threaded on both sides, so the ratio compares algorithms, not thread pools.
BENCHMARK(downsample_perfuse)->Name("BM_downsample_box_8x/perfuse")->Unit(benchmark::kMillisecond);
BENCHMARK(downsample_peer_oiio)->Name("BM_downsample_box_8x/peer_oiio")->Unit(benchmark::kMillisecond);
BENCHMARK(resample_perfuse)->Name("BM_resample_bilinear_3000/perfuse")->Unit(benchmark::kMillisecond);
BENCHMARK(resample_peer_oiio)->Name("BM_resample_bilinear_3000/peer_oiio")->Unit(benchmark::kMillisecond);
BENCHMARK(stats_perfuse)->Name("BM_channel_stats/perfuse")->Unit(benchmark::kMillisecond);
BENCHMARK(stats_peer_oiio)->Name("BM_channel_stats/peer_oiio")->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
