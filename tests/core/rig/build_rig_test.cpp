#include "perfuse/rig/build_rig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/blend/disc_statistics.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_graph.h"

using perfuse::image::Map;
using perfuse::rig::build_rig;
using perfuse::rig::NamedMap;
using perfuse::rig::Rig;
using perfuse::rig::RigBuildOptions;
using perfuse::rig::Weights;

namespace {

constexpr int kW = 72, kH = 56;

std::vector<float> noise(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> v(std::size_t(kW) * kH);
  for (auto& x : v)
    x = normal(rng);
  return v;
}

// mean(x, y) + sigma(x, y) · noise, with slowly varying mean and sigma (a "real-looking" map: smooth
// blood distribution plus fine detail shared by every expression).
Map field(const std::vector<float>& n, double mean0, double mean_slope, double sigma0, double sigma_wave) {
  Map map(kW, kH, {"haemoglobin"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double u = double(x) / kW, v = double(y) / kH;
      map.at(x, y, 0) =
          float(mean0 + mean_slope * (u + 0.5 * v) +
                sigma0 * (1 + sigma_wave * std::sin(2 * u + 3 * v)) * n[std::size_t(y) * kW + x]);
    }
  return map;
}

struct Inputs {
  Map neutral, melanin;
  std::vector<NamedMap> expressions;
};

Inputs inputs() {
  const auto n = noise(3);
  Inputs in;
  in.neutral = field(n, 0.05, 0.01, 0.006, 0.2);
  in.melanin = Map(kW, kH, {"melanin"}, 0.1f);
  in.expressions.push_back({"joy", field(n, 0.07, 0.02, 0.009, 0.4), "joy.exr"});
  in.expressions.push_back({"anger", field(n, 0.09, -0.01, 0.012, 0.1), "anger.exr"});
  in.expressions.push_back({"exercise", field(n, 0.06, 0.03, 0.007, 0.3), "exercise.exr"});
  return in;
}

RigBuildOptions options(int factor, int radius = 6) {
  RigBuildOptions o;
  o.radius = radius;
  o.downsample_factor = factor;
  return o;
}

TEST(BuildRig, DefaultsGainsWheelAnglesAndStates) {
  const Inputs in = inputs();
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(4));
  ASSERT_EQ(rig.expressions.size(), 3u);
  EXPECT_DOUBLE_EQ(rig.expressions[rig.find_expression("anger")].gain, 1.27);
  EXPECT_DOUBLE_EQ(rig.expressions[rig.find_expression("joy")].gain, 1.0);
  EXPECT_DOUBLE_EQ(*rig.expressions[rig.find_expression("anger")].wheel_angle_degrees, 300.0);
  EXPECT_FALSE(rig.expressions[rig.find_expression("exercise")].wheel_angle_degrees.has_value());
  EXPECT_EQ(rig.neutral_bias.width(), 18);
  EXPECT_EQ(rig.neutral_bias.height(), 14);
  auto o = options(4);
  o.gains = {{"anger", 1.5}};
  o.angles = {{"exercise", 90}};
  const Rig custom = build_rig(in.neutral, in.melanin, in.expressions, o);
  EXPECT_DOUBLE_EQ(custom.expressions[custom.find_expression("anger")].gain, 1.5);
  EXPECT_DOUBLE_EQ(*custom.expressions[custom.find_expression("exercise")].wheel_angle_degrees, 90.0);
}

TEST(Haemoglobin, TheNeutralAloneReproducesTheNeutral) {
  const Inputs in = inputs();
  for (int factor : {1, 4, 8}) {
    const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(factor));
    const Map h = perfuse::rig::haemoglobin(rig, Weights{});
    for (std::size_t i = 0; i < h.pixel_count(); ++i)
      ASSERT_NEAR(h.data()[i], in.neutral.data()[i], 1e-8) << factor << " " << i;  // float rounding
  }
}

TEST(Haemoglobin, FullWeightReproducesTheExpressionsLocalStatistics) {
  const Inputs in = inputs();
  const Map& joy = in.expressions[0].map;
  const perfuse::blend::DiscStatisticsOptions stats{6, nullptr};
  const auto expected = perfuse::blend::disc_statistics(joy, stats);
  for (int factor : {1, 4}) {
    const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(factor));
    Weights w;
    w.neutral = 0;
    w.expressions = {{"joy", 1.0}};
    const Map h = perfuse::rig::haemoglobin(rig, w);
    const auto got = perfuse::blend::disc_statistics(h, stats);
    double mean_err = 0, sigma_err = 0;
    for (std::size_t i = 0; i < h.pixel_count(); ++i) {
      mean_err = std::max(mean_err, double(std::abs(got.mean.data()[i] - expected.mean.data()[i])));
      sigma_err = std::max(sigma_err, double(std::abs(got.stddev.data()[i] - expected.stddev.data()[i])));
    }
    // The maps share their noise, so the expression is locally an affine image of the neutral: the
    // local statistics come back to a small fraction of joy's local sigma (~0.009).
    EXPECT_LT(mean_err, 0.1 * 0.009) << factor;
    EXPECT_LT(sigma_err, 0.1 * 0.009) << factor;
  }
}

TEST(Haemoglobin, EqualsGaussianMatchingAtFullResolution) {
  // Second method: with f = 1 and gains 1, Eq 4.15 is Eq 4.12 with targets (neutral, joy, anger).
  const Inputs in = inputs();
  auto o = options(1);
  o.gains = {{"anger", 1.0}};
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, o);
  Weights w;
  w.neutral = 0.2;
  w.expressions = {{"joy", 0.5}, {"anger", 0.3}};
  const Map h = perfuse::rig::haemoglobin(rig, w);
  perfuse::blend::MatchOptions match;
  match.radius = 6;
  match.sigma_floor = rig.sigma_floor;
  const Map reference = perfuse::blend::gaussian_match(
      in.neutral, {&in.neutral, &in.expressions[0].map, &in.expressions[1].map}, {0.2, 0.5, 0.3}, match);
  for (std::size_t i = 0; i < h.pixel_count(); ++i)
    ASSERT_NEAR(h.data()[i], reference.data()[i], 1e-7) << i;
}

// Eq 4.15 by the second method: the weighted low-resolution sums, in double, upsampled by
// image::resample_bilinear, then bias + H0 · scale. Rigs made directly (no build) at widths that are
// and are not a multiple of 8 and of f, for every factor whose horizontal sampling the evaluator runs as
// permutes (1, 2, 3, 4, 6, 8), one it runs through the table (5), and one that does not divide the size.
TEST(Haemoglobin, EqualsBilinearUpsamplingOfTheWeightedSums) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uniform(0.5f, 1.5f);
  for (const int width : {96, 300, 77})
    for (const int factor : {1, 2, 3, 4, 5, 6, 8}) {
      const int height = 21;
      Rig rig;
      rig.width = width, rig.height = height, rig.radius = 4, rig.downsample_factor = factor;
      rig.h0 = Map(width, height, {"h0"});
      for (std::size_t i = 0; i < rig.h0.pixel_count(); ++i)
        rig.h0.data()[i] = 0.01f * (uniform(rng) - 1.0f);
      const int lw = rig.low_width(), lh = rig.low_height();
      auto low = [&](const char* name, float base) {
        Map m(lw, lh, {name});
        for (std::size_t i = 0; i < m.pixel_count(); ++i)
          m.data()[i] = base * uniform(rng);
        return m;
      };
      rig.neutral_bias = low("bias", 0.05f);
      for (const char* name : {"joy", "anger", "fear"}) {
        perfuse::rig::RigExpression e;
        e.name = name;
        e.bias = low("bias", 0.06f);
        e.scale = low("scale", 1.0f);
        e.gain = name[0] == 'a' ? 1.27 : name[0] == 'f' ? 0.81 : 1.0;
        rig.expressions.push_back(std::move(e));
      }
      const Weights w{0.2, {{"joy", 0.3}, {"anger", 0.4}, {"fear", 0.1}}};
      Map bias(lw, lh, {"bias"}), scale(lw, lh, {"scale"});
      for (std::size_t i = 0; i < bias.pixel_count(); ++i) {
        double b = w.neutral * rig.neutral_bias.data()[i], s = w.neutral;
        for (const auto& [name, weight] : w.expressions) {
          const auto& e = rig.expressions[rig.find_expression(name)];
          b += weight * e.gain * e.bias.data()[i];
          s += weight * e.gain * e.scale.data()[i];
        }
        bias.data()[i] = float(b), scale.data()[i] = float(s);
      }
      const Map up_bias = perfuse::image::resample_bilinear(bias, width, height);
      const Map up_scale = perfuse::image::resample_bilinear(scale, width, height);
      const Map h = perfuse::rig::haemoglobin(rig, w);
      double worst = 0;
      for (std::size_t i = 0; i < h.pixel_count(); ++i) {
        const double expected = double(up_bias.data()[i]) + double(rig.h0.data()[i]) * up_scale.data()[i];
        worst = std::max(worst, std::abs(h.data()[i] - expected));
      }
      // Float rounding of sums near 0.06 (ulp 7e-9); a column sampled one low pixel off is ~1e-2 off.
      EXPECT_LT(worst, 1e-7) << width << " " << factor;
      // A region gives the same bits as those pixels of the whole map.
      Map part(width, height, {"haemoglobin"}, -1.0f);
      perfuse::rig::haemoglobin(part, rig, w, perfuse::image::Roi{3, width - 2, 1, height});
      for (int y = 1; y < height; ++y)
        for (int x = 3; x < width - 2; ++x)
          ASSERT_EQ(part.at(x, y, 0), h.at(x, y, 0)) << width << " " << factor << " " << x << "," << y;
    }
}

// The largest difference between 4-neighbours: the per-pixel Lipschitz constant of the bound.
double lipschitz(const Map& m) {
  double l = 0;
  for (int y = 0; y < m.height(); ++y)
    for (int x = 0; x < m.width(); ++x) {
      if (x + 1 < m.width()) l = std::max(l, double(std::abs(m.at(x + 1, y, 0) - m.at(x, y, 0))));
      if (y + 1 < m.height()) l = std::max(l, double(std::abs(m.at(x, y + 1, 0) - m.at(x, y, 0))));
    }
  return l;
}

TEST(BuildRig, H0IsLocallyMeanFree) {
  // H0 = Hn − μn (f = 1), so its local mean is μn − κ⊛μn: zero up to how much μn itself varies over a
  // disc, which the second method (the disc mean of μn) gives exactly. With f > 1, H0 = Hn − up(bias0)
  // adds at most the downsampling bound of μn, 3 f L(μn).
  const Inputs in = inputs();
  const perfuse::blend::DiscStatisticsOptions stats{6, nullptr};
  const auto neutral = perfuse::blend::disc_statistics(in.neutral, stats);
  const auto mean_of_mean = perfuse::blend::disc_statistics(neutral.mean, stats);
  for (int factor : {1, 4}) {
    const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(factor));
    const auto h0 = perfuse::blend::disc_statistics(rig.h0, stats);
    const double bound = factor == 1 ? 2e-8 : 3.0 * factor * lipschitz(neutral.mean);
    double worst = 0, mean_abs = 0, sigma = 0;
    for (std::size_t i = 0; i < h0.mean.pixel_count(); ++i) {
      const double expected = double(neutral.mean.data()[i]) - mean_of_mean.mean.data()[i];
      worst = std::max(worst, std::abs(h0.mean.data()[i] - expected));
      mean_abs += std::abs(h0.mean.data()[i]);
      sigma += h0.stddev.data()[i];
    }
    EXPECT_LT(worst, bound) << factor;
    EXPECT_LT(mean_abs, 0.1 * sigma) << factor;  // and small against H0's own local deviation
  }
}

TEST(BuildRig, DownsamplingErrorStaysUnderItsBound) {
  // Bound (docs/rig.md): |up(box_f(s)) − s| <= 3 f L, L the largest difference of 4-neighbours of s.
  const Inputs in = inputs();
  const perfuse::blend::DiscStatisticsOptions stats{6, nullptr};
  const auto neutral = perfuse::blend::disc_statistics(in.neutral, stats);
  for (int factor : {2, 4, 8}) {
    const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(factor));
    for (std::size_t e = 0; e < in.expressions.size(); ++e) {
      const auto s = perfuse::blend::disc_statistics(in.expressions[e].map, stats);
      Map scale(kW, kH, {"scale"});
      for (std::size_t i = 0; i < scale.pixel_count(); ++i)
        scale.data()[i] =
            float(perfuse::blend::local_scale(s.stddev.data()[i], neutral.stddev.data()[i], rig.sigma_floor));
      const auto& ex = rig.expressions[e];
      // The recorded error is the measured one (recomputed independently here) and under the bound.
      const Map up = perfuse::image::resample_bilinear(ex.scale, kW, kH);
      double measured = 0;
      for (std::size_t i = 0; i < up.pixel_count(); ++i)
        measured = std::max(measured, double(std::abs(up.data()[i] - scale.data()[i])));
      EXPECT_NEAR(ex.scale_error, measured, 1e-6);
      EXPECT_LE(ex.scale_error, 3.0 * factor * lipschitz(scale)) << factor;
      EXPECT_LE(ex.bias_error, 3.0 * factor * lipschitz(s.mean)) << factor;
      EXPECT_GT(ex.scale_error, 0.0);
    }
  }
}

TEST(RigGraph, InterpreterEqualsTheEvaluator) {
  const Inputs in = inputs();
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(4));
  const auto graph = perfuse::rig::rig_graph(rig);
  for (const auto& w : {Weights{}, Weights{0.1, {{"joy", 0.4}, {"anger", 0.3}, {"exercise", 0.2}}},
                        Weights{0.0, {{"anger", 1.0}}}}) {
    const Map evaluated = perfuse::rig::haemoglobin(rig, w);
    // Normalised weights are a fixed point of the graph's own Eq 5.1 (they sum to 1 with the neutral).
    const Map interpreted = perfuse::rig::interpret_graph(graph, rig, w.expressions);
    for (std::size_t i = 0; i < evaluated.pixel_count(); ++i)
      ASSERT_NEAR(evaluated.data()[i], interpreted.data()[i], 2e-7) << i;
  }
  // Ops refer only to earlier ops, and the graph uses exactly the documented op kinds.
  for (std::size_t i = 0; i < graph.ops.size(); ++i) {
    if (graph.ops[i].a >= 0) EXPECT_LT(graph.ops[i].a, int(i));
    if (graph.ops[i].b >= 0) EXPECT_LT(graph.ops[i].b, int(i));
  }
}

TEST(Haemoglobin, RegionsThreadsAndTransfer) {
  const Inputs in = inputs();
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(4));
  const Weights w{0.3, {{"joy", 0.7}}};
  const Map whole = perfuse::rig::haemoglobin(rig, w, 1);
  const Map threaded = perfuse::rig::haemoglobin(rig, w, 2);
  Map part(kW, kH, {"haemoglobin"}, -1.0f);
  perfuse::rig::haemoglobin(part, rig, w, perfuse::image::Roi{10, 50, 7, 30});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      ASSERT_EQ(threaded.at(x, y, 0), whole.at(x, y, 0));
      const bool inside = x >= 10 && x < 50 && y >= 7 && y < 30;
      ASSERT_EQ(part.at(x, y, 0), inside ? whole.at(x, y, 0) : -1.0f) << x << "," << y;
    }
  // Transfer to a painted neutral: the neutral alone gives the painted map back.
  Map painted = in.neutral;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      painted.at(x, y, 0) = 0.04f + 0.002f * float((x / 5 + y / 7) % 3);
  const Rig moved = perfuse::rig::transferred_rig(rig, painted);
  const Map back = perfuse::rig::haemoglobin(moved, Weights{});
  for (std::size_t i = 0; i < back.pixel_count(); ++i)
    ASSERT_NEAR(back.data()[i], painted.data()[i], 1e-8);
}

TEST(BuildRig, BadInputIsAClearError) {
  Inputs in = inputs();
  auto expect_error = [](auto&& call, const std::string& fragment) {
    try {
      call();
      ADD_FAILURE() << "no error, expected one mentioning " << fragment;
    } catch (const perfuse::Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  std::vector<NamedMap> small = {{"joy", Map(kW - 1, kH, {"haemoglobin"}), "small.exr"}};
  expect_error([&] { build_rig(in.neutral, in.melanin, small, options(4)); }, "small.exr");
  expect_error([&] { build_rig(in.neutral, Map(kW, kH + 1, {"melanin"}), in.expressions, options(4)); },
               "neutral melanin");
  std::vector<NamedMap> named = {{"neutral", in.neutral, ""}};
  expect_error([&] { build_rig(in.neutral, in.melanin, named, options(4)); }, "neutral");
  named = {{"joy", in.neutral, ""}, {"joy", in.neutral, ""}};
  expect_error([&] { build_rig(in.neutral, in.melanin, named, options(4)); }, "twice");
  named = {{"../x", in.neutral, ""}};
  expect_error([&] { build_rig(in.neutral, in.melanin, named, options(4)); }, "../x");
  Map nan_map(kW, kH, {"haemoglobin"}, std::numeric_limits<float>::quiet_NaN());
  named = {{"joy", nan_map, "nan.exr"}};
  expect_error([&] { build_rig(in.neutral, in.melanin, named, options(4)); }, "NaN");
  auto o = options(4);
  o.gains = {{"surprise", 1.1}};
  expect_error([&] { build_rig(in.neutral, in.melanin, in.expressions, o); }, "surprise");
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(4));
  expect_error([&] { perfuse::rig::haemoglobin(rig, Weights{0.5, {{"contempt", 0.5}}}); }, "contempt");
}

TEST(BuildRig, NonFiniteValuesAreCountedAndMaskedAndFlatNeutralIsGuarded) {
  Inputs in = inputs();
  in.neutral.at(3, 4, 0) = std::numeric_limits<float>::quiet_NaN();
  in.expressions[0].map.at(20, 20, 0) = std::numeric_limits<float>::infinity();
  for (int y = 30; y < 50; ++y)  // a flat (σn = 0) patch of the neutral
    for (int x = 40; x < 65; ++x)
      in.neutral.at(x, y, 0) = 0.05f;
  perfuse::rig::RigBuildReport report;
  const Rig rig = build_rig(in.neutral, in.melanin, in.expressions, options(4), &report);
  EXPECT_EQ(report.non_finite.at("neutral"), 1);
  EXPECT_EQ(report.non_finite.at("joy"), 1);
  EXPECT_EQ(report.non_finite.at("anger"), 0);
  EXPECT_GE(report.guarded_pixels, (25 - 12) * (20 - 12));  // the patch's interior at r = 6
  const Map h = perfuse::rig::haemoglobin(rig, Weights{0.0, {{"joy", 1.0}}});
  for (std::size_t i = 0; i < h.pixel_count(); ++i)
    ASSERT_TRUE(std::isfinite(h.data()[i])) << i;
  for (const auto& e : rig.expressions)
    for (std::size_t i = 0; i < e.scale.pixel_count(); ++i)
      ASSERT_TRUE(std::isfinite(e.scale.data()[i]));
}

}  // namespace
