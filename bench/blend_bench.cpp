// The wheel blend's hot paths (SPEC §4): rig evaluation against a memcpy of the same bytes, disc
// statistics at several radii, and the references (exact histogram matching, rig build), reported.
// The OpenCV / numpy peers run from bench/blend_peers.py, side by side with this binary; the disc's
// OpenCV peer (cv::filter2D twice, as blend_peers.py calls it) is also here, in the same binary.
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>
#include <random>

#include "perfuse/blend/disc_statistics.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/blend/histogram_match.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"

namespace {

using perfuse::image::Map;

constexpr int kSize = 4096;
constexpr int kFactor = 4;

// A real-looking haemoglobin map: a smooth field plus fine detail (seeded noise), kSize².
Map haemoglobin_map(unsigned seed, float mean, float sigma, int size = kSize) {
  Map map(size, size, {"haemoglobin"});
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float u = float(x) / size, v = float(y) / size;
      map.at(x, y, 0) = mean * (1 + 0.3f * std::sin(6 * u) * std::cos(4 * v)) + sigma * normal(rng);
    }
  return map;
}

const Map& neutral_map() {
  static const Map map = haemoglobin_map(1, 0.05f, 0.005f);
  return map;
}

// A 6-expression rig at 4096² with scale and bias downsampled 4× (made directly: the build is timed
// on its own below).
const perfuse::rig::Rig& bench_rig() {
  static const perfuse::rig::Rig rig = [] {
    perfuse::rig::Rig r;
    r.width = r.height = kSize;
    r.radius = 32;
    r.downsample_factor = kFactor;
    r.h0 = neutral_map();
    r.h0.set_channel_name(0, "h0");
    const int low = kSize / kFactor;
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> uniform(0.5f, 1.5f);
    auto low_map = [&](const char* name, float base) {
      Map m(low, low, {name});
      for (std::size_t i = 0; i < m.pixel_count(); ++i)
        m.data()[i] = base * uniform(rng);
      return m;
    };
    r.neutral_bias = low_map("bias", 0.05f);
    for (const char* name : {"joy", "fear", "surprise", "sadness", "disgust", "anger"}) {
      perfuse::rig::RigExpression e;
      e.name = name;
      e.bias = low_map("bias", 0.06f);
      e.scale = low_map("scale", 1.0f);
      r.expressions.push_back(std::move(e));
    }
    return r;
  }();
  return rig;
}

const perfuse::rig::Weights& six_weights() {
  static const perfuse::rig::Weights w{
      0.1,
      {{"joy", 0.2}, {"fear", 0.1}, {"surprise", 0.15}, {"sadness", 0.15}, {"disgust", 0.1}, {"anger", 0.2}}};
  return w;
}

void set_pixels(benchmark::State& state, int size = kSize) {
  state.SetItemsProcessed(state.iterations() * std::int64_t(size) * size);
}

void eval_perfuse(benchmark::State& state) {
  const auto& rig = bench_rig();
  Map out;
  perfuse::rig::haemoglobin(out, rig, six_weights());
  for (auto _ : state) {
    perfuse::rig::haemoglobin(out, rig, six_weights());
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

// The same rig with two states (rig.h "States": exercise and alcohol gain maps, stored downsampled like
// the rest) at intensities 0.8 and 0.5: what the state factor's extra pass over the output costs, beside
// BM_rig_eval_4096_6expr/perfuse.
void eval_states_perfuse(benchmark::State& state) {
  static const perfuse::rig::Rig rig = [] {
    perfuse::rig::Rig r = bench_rig();
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> uniform(1.0f, 1.8f);
    for (const char* name : {"exercise", "alcohol"}) {
      perfuse::rig::RigState s;
      s.name = name;
      s.gain = Map(r.low_width(), r.low_height(), {"gain"});
      for (std::size_t i = 0; i < s.gain.pixel_count(); ++i)
        s.gain.data()[i] = uniform(rng);
      r.states.push_back(std::move(s));
    }
    return r;
  }();
  perfuse::rig::Weights weights = six_weights();
  weights.states = {{"exercise", 0.8}, {"alcohol", 0.5}};
  Map out;
  perfuse::rig::haemoglobin(out, rig, weights);
  for (auto _ : state) {
    perfuse::rig::haemoglobin(out, rig, weights);
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

// The neutral alone (one low-resolution plane instead of 13): what the Eq 4.15 pass costs without the
// expressions' planes, for telling memory from arithmetic.
void eval_neutral_perfuse(benchmark::State& state) {
  const auto& rig = bench_rig();
  Map out;
  const perfuse::rig::Weights neutral{1.0, {}};
  perfuse::rig::haemoglobin(out, rig, neutral);
  for (auto _ : state) {
    perfuse::rig::haemoglobin(out, rig, neutral);
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

// The same bytes streamed: H0 in, H out, on the same threads (oneTBB, default arena).
void eval_peer_memcpy(benchmark::State& state) {
  const auto& rig = bench_rig();
  Map out(kSize, kSize, {"haemoglobin"});
  const float* in = rig.h0.data();
  float* dst = out.data();
  for (auto _ : state) {
    tbb::parallel_for(tbb::blocked_range<int>(0, kSize, 16), [&](const tbb::blocked_range<int>& rows) {
      std::memcpy(dst + std::size_t(rows.begin()) * kSize, in + std::size_t(rows.begin()) * kSize,
                  std::size_t(rows.size()) * kSize * sizeof(float));
    });
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

void disc_perfuse(benchmark::State& state) {
  const auto& map = neutral_map();
  perfuse::blend::DiscStatisticsOptions options;
  options.radius = static_cast<int>(state.range(0));
  Map mean, stddev;
  for (auto _ : state) {
    perfuse::blend::disc_statistics(mean, stddev, map, options);
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

// The peer: the same statistics with cv::filter2D (H and H², the normalised disc of disc_half_width,
// BORDER_REFLECT: OpenCV's DFT path at these kernel sizes), then sqrt(max(0, E[H²] − E[H]²)).
void disc_peer_opencv(benchmark::State& state) {
  const auto& map = neutral_map();
  const int radius = static_cast<int>(state.range(0));
  cv::Mat kernel = cv::Mat::zeros(2 * radius + 1, 2 * radius + 1, CV_32F);
  for (int dy = -radius; dy <= radius; ++dy) {
    const int h = perfuse::blend::disc_half_width(radius, dy);
    for (int dx = -h; dx <= h; ++dx)
      kernel.at<float>(dy + radius, dx + radius) = 1.0f / float(perfuse::blend::disc_area(radius));
  }
  const cv::Mat h(kSize, kSize, CV_32F, const_cast<float*>(map.plane(0)));
  cv::Mat squares, mean, mean_squares, stddev;
  for (auto _ : state) {
    cv::multiply(h, h, squares);
    cv::filter2D(h, mean, CV_32F, kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::filter2D(squares, mean_squares, CV_32F, kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::multiply(mean, mean, stddev);
    cv::subtract(mean_squares, stddev, stddev);
    cv::max(stddev, 0.0, stddev);
    cv::sqrt(stddev, stddev);
    benchmark::ClobberMemory();
  }
  set_pixels(state);
}

void histogram_perfuse(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const Map source = haemoglobin_map(1, 0.05f, 0.005f, size);
  const Map target = haemoglobin_map(1, 0.07f, 0.008f, size);
  perfuse::blend::MatchOptions options;
  options.radius = 16;
  for (auto _ : state)
    benchmark::DoNotOptimize(perfuse::blend::histogram_match(source, {&target}, {1.0}, options));
  set_pixels(state, size);
}

// Exact (Eq 4.1) against Gaussian (Eq 4.12) matching on real-looking maps: a smooth blood distribution,
// Gaussian fine detail, and skewed vessels (thin bright lines); the expression adds a blush with a
// sharp-ish edge and changes the detail non-linearly (its local histograms change shape, not only mean
// and spread). Reported as counters: the difference overall, in the vessels, and at the blush edge, in
// units of the map and of the expression's local sigma. docs/blend.md quotes them.
void difference_report(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0)), radius = 16;
  Map neutral(size, size, {"haemoglobin"}), expression(size, size, {"haemoglobin"});
  Map vessel_mask(size, size, {"mask"}), edge_mask(size, size, {"mask"});
  std::mt19937 rng(5);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double u = double(x) / size, v = double(y) / size;
      const double base = 0.05 * (1 + 0.3 * std::sin(5 * u) * std::cos(3 * v));
      const double line = std::abs(std::sin(40 * u + 13 * std::sin(7 * v)));  // a vessel network
      const double vessel = line < 0.06 ? 0.02 * (1 - line / 0.06) : 0.0;
      const double detail = 0.003 * normal(rng) + vessel;
      const double blush_r = std::hypot(u - 0.6, v - 0.4);
      const double blush = 0.03 / (1 + std::exp((blush_r - 0.2) * 80));  // edge width ~ 1/80 of the map
      neutral.at(x, y, 0) = float(base + detail);
      expression.at(x, y, 0) = float(1.2 * base + blush + 1.4 * detail + 40 * detail * detail);
      vessel_mask.at(x, y, 0) = vessel > 0 ? 1.0f : 0.0f;
      edge_mask.at(x, y, 0) = std::abs(blush_r - 0.2) * size < radius ? 1.0f : 0.0f;
    }
  perfuse::blend::MatchOptions options;
  options.radius = radius;
  Map exact, gaussian;
  for (auto _ : state) {
    exact = perfuse::blend::histogram_match(neutral, {&expression}, {1.0}, options);
    gaussian = perfuse::blend::gaussian_match(neutral, {&expression}, {1.0}, options);
  }
  const auto sigma = perfuse::blend::disc_statistics(expression, {radius, nullptr}).stddev;
  struct Sum {
    double sq = 0, sq_rel = 0, max = 0;
    std::int64_t n = 0;
  } all, vessels, edge;
  for (std::size_t i = 0; i < exact.pixel_count(); ++i) {
    const double d = std::abs(double(exact.data()[i]) - gaussian.data()[i]);
    const double rel = d / sigma.data()[i];
    for (Sum* s :
         {&all, vessel_mask.data()[i] > 0 ? &vessels : nullptr, edge_mask.data()[i] > 0 ? &edge : nullptr}) {
      if (!s) continue;
      s->sq += d * d;
      s->sq_rel += rel * rel;
      s->max = std::max(s->max, d);
      ++s->n;
    }
  }
  auto rms = [](double sq, std::int64_t n) { return n ? std::sqrt(sq / n) : 0.0; };
  state.counters["rms"] = rms(all.sq, all.n);
  state.counters["rms_over_sigma"] = rms(all.sq_rel, all.n);
  state.counters["max"] = all.max;
  state.counters["vessel_rms_over_sigma"] = rms(vessels.sq_rel, vessels.n);
  state.counters["edge_rms_over_sigma"] = rms(edge.sq_rel, edge.n);
  state.counters["expression_mean"] = perfuse::image::channel_stats(expression)[0].mean;
}

// The downsampling factor's error on real-looking maps (the neutral and an expression of
// difference_report's kind at 1024², r = 32): H at full weight on the expression and at a 50/50 blend,
// for factor f against f = 1, as counters (largest and rms difference, and the largest over the
// expression's local sigma). docs/blend.md quotes them; they chose the default f = 4.
void downsample_report(benchmark::State& state) {
  const int size = 1024, radius = 32, factor = static_cast<int>(state.range(0));
  Map neutral(size, size, {"haemoglobin"}), expression(size, size, {"haemoglobin"});
  std::mt19937 rng(6);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double u = double(x) / size, v = double(y) / size;
      const double base = 0.05 * (1 + 0.3 * std::sin(5 * u) * std::cos(3 * v));
      const double line = std::abs(std::sin(40 * u + 13 * std::sin(7 * v)));
      const double detail = 0.003 * normal(rng) + (line < 0.06 ? 0.02 * (1 - line / 0.06) : 0.0);
      const double blush = 0.03 / (1 + std::exp((std::hypot(u - 0.6, v - 0.4) - 0.2) * 80));
      neutral.at(x, y, 0) = float(base + detail);
      expression.at(x, y, 0) = float(1.2 * base + blush + 1.4 * detail + 40 * detail * detail);
    }
  const Map melanin(size, size, {"melanin"}, 0.1f);
  perfuse::rig::RigBuildOptions options;
  options.radius = radius;
  options.downsample_factor = 1;
  options.gains = {{"joy", 1.0}};
  const auto full = perfuse::rig::build_rig(neutral, melanin, {{"joy", expression, ""}}, options);
  options.downsample_factor = factor;
  perfuse::rig::Rig rig;
  for (auto _ : state)
    rig = perfuse::rig::build_rig(neutral, melanin, {{"joy", expression, ""}}, options);
  const auto sigma = perfuse::blend::disc_statistics(expression, {radius, nullptr}).stddev;
  double max = 0, sq = 0, max_rel = 0;
  for (const perfuse::rig::Weights& w :
       {perfuse::rig::Weights{0.0, {{"joy", 1.0}}}, perfuse::rig::Weights{0.5, {{"joy", 0.5}}}}) {
    const Map a = perfuse::rig::haemoglobin(full, w), b = perfuse::rig::haemoglobin(rig, w);
    for (std::size_t i = 0; i < a.pixel_count(); ++i) {
      const double d = std::abs(double(a.data()[i]) - b.data()[i]);
      max = std::max(max, d);
      max_rel = std::max(max_rel, d / sigma.data()[i]);
      sq += d * d;
    }
  }
  state.counters["max"] = max;
  state.counters["rms"] = std::sqrt(sq / (2.0 * size * size));
  state.counters["max_over_sigma"] = max_rel;
  state.counters["scale_error"] = rig.expressions[0].scale_error;
  state.counters["bias_error"] = rig.expressions[0].bias_error;
}

void build_perfuse(benchmark::State& state) {
  const Map& neutral = neutral_map();
  const Map melanin(kSize, kSize, {"melanin"}, 0.1f);
  std::vector<perfuse::rig::NamedMap> expressions;
  const char* names[] = {"joy", "fear", "surprise", "sadness", "disgust", "anger", "exercise"};
  for (int i = 0; i < 7; ++i)
    expressions.push_back({names[i], haemoglobin_map(1, 0.05f + 0.005f * i, 0.004f + 0.001f * i), ""});
  perfuse::rig::RigBuildOptions options;
  options.radius = 32;
  options.downsample_factor = kFactor;
  for (auto _ : state)
    benchmark::DoNotOptimize(perfuse::rig::build_rig(neutral, melanin, expressions, options));
  set_pixels(state);
}

}  // namespace

// Threads: the process default (all cores) on both sides of each pair.
BENCHMARK(eval_perfuse)->Name("BM_rig_eval_4096_6expr/perfuse")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(eval_states_perfuse)
    ->Name("BM_rig_eval_4096_6expr/perfuse_with_2_states")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(eval_neutral_perfuse)
    ->Name("BM_rig_eval_4096_neutral_only/perfuse")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(eval_peer_memcpy)
    ->Name("BM_rig_eval_4096_6expr/peer_memcpy")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(disc_perfuse)
    ->Name("BM_disc_statistics_4096/perfuse")
    ->ArgName("r")
    ->Arg(8)
    ->Arg(16)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();  // CPU: every thread of the process (steadier than wall on a shared host)
BENCHMARK(disc_peer_opencv)
    ->Name("BM_disc_statistics_4096/peer_opencv")
    ->ArgName("r")
    ->Arg(8)
    ->Arg(32)
    ->Arg(64)
    ->Arg(128)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();  // CPU: every thread of the process (steadier than wall on a shared host)
// The references, reported (not the hot path): one iteration each.
BENCHMARK(histogram_perfuse)
    ->Name("BM_histogram_match_r16/perfuse")
    ->ArgName("size")
    ->Arg(512)
    ->Arg(1024)  // 4096² takes minutes (O(r²) per pixel): docs/blend.md extrapolates from here
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(difference_report)
    ->Name("BM_exact_vs_gaussian_r16/report")
    ->ArgName("size")
    ->Arg(512)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(downsample_report)
    ->Name("BM_downsample_error_1024/report")
    ->ArgName("f")
    ->Arg(2)
    ->Arg(4)
    ->Arg(8)
    ->Arg(16)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(build_perfuse)
    ->Name("BM_rig_build_4096_7expr/perfuse")
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
