#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/blend/disc_statistics.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/blend/histogram_match.h"

using perfuse::blend::gaussian_match;
using perfuse::blend::histogram_match;
using perfuse::blend::MatchOptions;
using perfuse::image::Map;

namespace {

// Gaussian noise, one sample per pixel.
std::vector<float> noise(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<float> values(std::size_t(width) * height);
  for (auto& v : values)
    v = normal(rng);
  return values;
}

// mean(x, y) + sigma(x, y) · noise: locally Gaussian when mean and sigma vary slowly.
Map gaussian_field(int width, int height, const std::vector<float>& n, double mean0, double mean_slope,
                   double sigma0, double sigma_slope) {
  Map map(width, height, {"haemoglobin"});
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double u = double(x) / width, v = double(y) / height;
      const double mean = mean0 + mean_slope * (u - 0.5 * v);
      const double sigma = sigma0 * (1 + sigma_slope * std::sin(3 * u + 2 * v));
      map.at(x, y, 0) = float(mean + sigma * n[std::size_t(y) * width + x]);
    }
  return map;
}

TEST(HistogramMatch, MatchingAMapToItselfIsTheIdentity) {
  const auto n = noise(40, 30, 1);
  const Map map = gaussian_field(40, 30, n, 0.05, 0.02, 0.01, 0.3);
  MatchOptions options;
  options.radius = 4;
  const Map same = histogram_match(map, {&map}, {1.0}, options);
  for (std::size_t i = 0; i < map.pixel_count(); ++i)
    ASSERT_FLOAT_EQ(same.data()[i], map.data()[i]) << i;
}

TEST(HistogramMatch, AMonotoneAffineTargetIsReproducedExactly) {
  // Quantile matching commutes with an increasing affine map: target = a + b · source exactly.
  const auto n = noise(36, 28, 2);
  const Map source = gaussian_field(36, 28, n, 0.05, 0.0, 0.01, 0.0);
  Map target = source;
  for (std::size_t i = 0; i < target.pixel_count(); ++i)
    target.data()[i] = 0.02f + 1.7f * source.data()[i];
  MatchOptions options;
  options.radius = 5;
  const Map matched = histogram_match(source, {&target}, {1.0}, options);
  const Map gaussian = gaussian_match(source, {&target}, {1.0}, options);
  for (std::size_t i = 0; i < source.pixel_count(); ++i) {
    ASSERT_NEAR(matched.data()[i], target.data()[i], 1e-6) << i;
    ASSERT_NEAR(gaussian.data()[i], target.data()[i], 1e-6) << i;
  }
  // Eq 4.2 with two targets: the weighted sum of the two inverse CDFs.
  Map second = source;
  for (std::size_t i = 0; i < second.pixel_count(); ++i)
    second.data()[i] = -0.01f + 0.5f * source.data()[i];
  const Map both = histogram_match(source, {&target, &second}, {0.25, 0.75}, options);
  for (std::size_t i = 0; i < source.pixel_count(); ++i)
    ASSERT_NEAR(both.data()[i], 0.25 * target.data()[i] + 0.75 * second.data()[i], 1e-6) << i;
}

TEST(GaussianMatch, EqualsExactMatchingOnLocallyGaussianMaps) {
  // Neutral and expression share the noise but have different, slowly varying local mean and sigma:
  // both methods should map the neutral onto the expression. Exact matching sees an empirical CDF of
  // ~300 samples, so agreement is to a fraction of the local sigma, not to rounding.
  const int w = 96, h = 72;
  const auto n = noise(w, h, 5);
  const Map neutral = gaussian_field(w, h, n, 0.05, 0.01, 0.008, 0.2);
  const Map expression = gaussian_field(w, h, n, 0.07, 0.03, 0.012, 0.5);
  MatchOptions options;
  options.radius = 10;
  const Map exact = histogram_match(neutral, {&expression}, {1.0}, options);
  const Map approx = gaussian_match(neutral, {&expression}, {1.0}, options);
  double sum_sq = 0;
  for (std::size_t i = 0; i < neutral.pixel_count(); ++i)
    sum_sq += std::pow(double(exact.data()[i]) - approx.data()[i], 2);
  const double rms = std::sqrt(sum_sq / neutral.pixel_count());
  EXPECT_LT(rms, 0.1 * 0.012);  // under a tenth of the expression's local sigma
  // And both are close to the expression itself (which is what matching recovers here).
  double err = 0;
  for (std::size_t i = 0; i < neutral.pixel_count(); ++i)
    err += std::pow(double(approx.data()[i]) - expression.data()[i], 2);
  EXPECT_LT(std::sqrt(err / neutral.pixel_count()), 0.1 * 0.012);
}

TEST(GaussianMatch, FlatNeutralRegionsAreGuarded) {
  // A flat neutral (σn = 0): H = the target's local mean, never NaN or Inf.
  Map neutral(20, 20, {"haemoglobin"}, 0.04f);
  const auto n = noise(20, 20, 9);
  const Map target = gaussian_field(20, 20, n, 0.06, 0.0, 0.01, 0.0);
  MatchOptions options;
  options.radius = 3;
  const Map out = gaussian_match(neutral, {&target}, {1.0}, options);
  const auto target_stats = perfuse::blend::disc_statistics(target, {3, nullptr});
  for (std::size_t i = 0; i < out.pixel_count(); ++i)
    ASSERT_NEAR(out.data()[i], target_stats.mean.data()[i], 1e-7);
  options.sigma_floor = 1e-3;
  const Map floored = gaussian_match(neutral, {&target}, {1.0}, options);
  for (std::size_t i = 0; i < out.pixel_count(); ++i)
    ASSERT_TRUE(std::isfinite(floored.data()[i]));
}

TEST(Match, BadInputThrows) {
  const Map a(10, 10, {"haemoglobin"}, 0.1f), b(11, 10, {"haemoglobin"}, 0.1f);
  MatchOptions options;
  options.radius = 2;
  EXPECT_THROW(gaussian_match(a, {&b}, {1.0}, options), perfuse::Error);
  EXPECT_THROW(histogram_match(a, {&b}, {1.0}, options), perfuse::Error);
  EXPECT_THROW(gaussian_match(a, {&a}, {1.0, 2.0}, options), perfuse::Error);
  EXPECT_THROW(gaussian_match(a, {}, {}, options), perfuse::Error);
  EXPECT_THROW(gaussian_match(a, {&a}, {std::nan("")}, options), perfuse::Error);
  options.sigma_floor = -1;
  EXPECT_THROW(gaussian_match(a, {&a}, {1.0}, options), perfuse::Error);
}

}  // namespace
