#include "perfuse/blend/disc_statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "perfuse/base/error.h"

using perfuse::blend::disc_statistics;
using perfuse::blend::DiscStatisticsOptions;
using perfuse::image::Map;
using perfuse::image::Roi;

namespace {

Map random_map(int width, int height, int channels, unsigned seed, float offset = 0.3f) {
  std::vector<std::string> names;
  for (int c = 0; c < channels; ++c)
    names.push_back("C" + std::to_string(c));
  Map map(width, height, names);
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (std::size_t i = 0; i < map.pixel_count() * channels; ++i)
    map.data()[i] = offset + 0.05f * normal(rng);
  return map;
}

// The second method: a direct sum over every offset of the disc, in double, with its own mirror rule
// (reflect the index about the edge until it lands inside).
struct Direct {
  double mean = 0, stddev = 0;
  int count = 0;
};
int reflect(int i, int n) {
  while (i < 0 || i >= n)
    i = i < 0 ? -i - 1 : 2 * n - 1 - i;
  return i;
}
Direct direct(const Map& map, const Map* mask, int c, int x, int y, int r) {
  double sum = 0, squares = 0;
  int count = 0;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      if (dx * dx + dy * dy > r * r) continue;
      const int sx = reflect(x + dx, map.width()), sy = reflect(y + dy, map.height());
      const double v = map.at(sx, sy, c);
      if (!std::isfinite(v) || (mask && !(mask->at(sx, sy, 0) > 0))) continue;
      sum += v;
      squares += v * v;
      ++count;
    }
  }
  Direct d;
  d.count = count;
  if (count == 0) return d;
  d.mean = sum / count;
  d.stddev = std::sqrt(std::max(0.0, squares / count - d.mean * d.mean));
  return d;
}

TEST(DiscArea, CountsTheOffsetsOfTheDiscreteDisc) {
  for (int r : {0, 1, 2, 3, 5, 8, 13, 32, 100}) {
    std::int64_t brute = 0;
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx)
        brute += dx * dx + dy * dy <= r * r;
    EXPECT_EQ(perfuse::blend::disc_area(r), brute) << r;
  }
  EXPECT_EQ(perfuse::blend::disc_area(1), 5);
  EXPECT_EQ(perfuse::blend::disc_area(2), 13);
  // Gauss circle problem: the count approaches π r².
  EXPECT_NEAR(double(perfuse::blend::disc_area(1000)) / (M_PI * 1e6), 1.0, 1e-3);
}

TEST(MirrorIndex, RepeatsTheEdgeAndIsPeriodic) {
  const int n = 4;
  const int expected[] = {2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0};  // i = -3 … 8
  for (int i = -3; i <= 8; ++i)
    EXPECT_EQ(perfuse::blend::mirror_index(i, n), expected[i + 3]) << i;
  for (int i = -50; i < 50; ++i)
    EXPECT_EQ(perfuse::blend::mirror_index(i, 7), reflect(i, 7)) << i;
}

TEST(DiscStatistics, ExactAgainstADirectSumOnACrop) {
  const Map map = random_map(157, 93, 2, 7);
  for (int r : {0, 1, 4, 11, 40, 120}) {  // 120 > the map: the mirror wraps more than once
    DiscStatisticsOptions options;
    options.radius = r;
    const auto stats = disc_statistics(map, options);
    EXPECT_EQ(stats.excluded_count, 0);
    for (int c = 0; c < 2; ++c) {
      for (int y = 0; y < map.height(); y += (y < 4 || y > 88) ? 1 : 9) {     // every border row,
        for (int x = 0; x < map.width(); x += (x < 4 || x > 152) ? 1 : 13) {  // a grid inside
          const Direct d = direct(map, nullptr, c, x, y, r);
          ASSERT_NEAR(stats.mean.at(x, y, c), d.mean, 2e-6) << r << " " << x << "," << y;
          ASSERT_NEAR(stats.stddev.at(x, y, c), d.stddev, 2e-6) << r << " " << x << "," << y;
        }
      }
    }
  }
}

TEST(DiscStatistics, RegionAndThreadsGiveTheSameValues) {
  const Map map = random_map(600, 140, 1, 3);  // wider than one tile
  DiscStatisticsOptions options;
  options.radius = 9;
  const auto whole = disc_statistics(map, options, 1);
  const auto threaded = disc_statistics(map, options, 2);
  Map mean(600, 140, {"C0"}, -5.0f), stddev(600, 140, {"C0"}, -5.0f);
  const Roi roi{500, 577, 60, 133};
  perfuse::blend::disc_statistics(mean, stddev, map, options, roi);
  for (int y = 0; y < 140; ++y) {
    for (int x = 0; x < 600; ++x) {
      ASSERT_EQ(threaded.mean.at(x, y, 0), whole.mean.at(x, y, 0));
      const bool inside = x >= roi.x_begin && x < roi.x_end && y >= roi.y_begin && y < roi.y_end;
      // A region tiles differently (its own centring offsets): equal to float rounding.
      ASSERT_NEAR(mean.at(x, y, 0), inside ? whole.mean.at(x, y, 0) : -5.0f, 1e-6) << x << "," << y;
      ASSERT_NEAR(stddev.at(x, y, 0), inside ? whole.stddev.at(x, y, 0) : -5.0f, 1e-6) << x << "," << y;
    }
  }
  // A spot check of the tile seam at x = 512 against the direct sum.
  for (int x = 505; x < 520; ++x) {
    const Direct d = direct(map, nullptr, 0, x, 70, 9);
    ASSERT_NEAR(whole.mean.at(x, 70, 0), d.mean, 2e-6);
    ASSERT_NEAR(whole.stddev.at(x, 70, 0), d.stddev, 2e-6);
  }
}

TEST(DiscStatistics, LargeRadiiTileSeamsAgainstADirectSum) {
  // From r = 64 on the tiles are 1024 × 128: a map of several of them in both directions, checked
  // against the direct double-precision sum across every seam (x = 1024, 2048; y = 128, 256), the borders
  // and inside, at r = 32 (512 × 64 tiles), 64 and 128.
  const Map map = random_map(2100, 300, 1, 11);
  for (int r : {32, 64, 128}) {
    DiscStatisticsOptions options;
    options.radius = r;
    const auto stats = disc_statistics(map, options, 2);
    for (int y : {0, 1, 63, 64, 127, 128, 129, 200, 255, 256, 299})
      for (int x : {0, 511, 512, 700, 1023, 1024, 1025, 1536, 2047, 2048, 2099}) {
        const Direct d = direct(map, nullptr, 0, x, y, r);
        ASSERT_NEAR(stats.mean.at(x, y, 0), d.mean, 2e-6) << r << " " << x << "," << y;
        ASSERT_NEAR(stats.stddev.at(x, y, 0), d.stddev, 2e-6) << r << " " << x << "," << y;
      }
  }
}

TEST(DiscStatistics, MaskAndNonFiniteValuesAreExcluded) {
  Map map = random_map(64, 48, 1, 11);
  Map mask(64, 48, {"mask"}, 1.0f);
  for (int y = 10; y < 30; ++y)
    for (int x = 5; x < 20; ++x)
      mask.at(x, y, 0) = 0.0f;  // a masked block
  map.at(40, 20, 0) = std::numeric_limits<float>::quiet_NaN();
  map.at(41, 22, 0) = std::numeric_limits<float>::infinity();
  mask.at(50, 40, 0) = std::numeric_limits<float>::quiet_NaN();  // a non-finite mask value excludes too
  DiscStatisticsOptions options;
  options.radius = 6;
  options.mask = &mask;
  const auto stats = disc_statistics(map, options);
  EXPECT_EQ(stats.excluded_count, 15 * 20 + 3);
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) {
      const Direct d = direct(map, &mask, 0, x, y, 6);
      if (d.count == 0) {
        ASSERT_TRUE(std::isnan(stats.mean.at(x, y, 0)));
        continue;
      }
      ASSERT_NEAR(stats.mean.at(x, y, 0), d.mean, 2e-6) << x << "," << y;
      ASSERT_NEAR(stats.stddev.at(x, y, 0), d.stddev, 2e-6) << x << "," << y;
    }
  }
  // The centre of the masked block sees no valid pixel with r = 2.
  options.radius = 2;
  EXPECT_TRUE(std::isnan(disc_statistics(map, options).mean.at(12, 20, 0)));
}

TEST(DiscStatistics, LinearRampHasTheAnalyticMeanAndDeviation) {
  // f = a + b·x: inside, the disc is symmetric so the mean is f at the centre, and the variance is
  // b² · Σ dx² / n, with Σ dx² over the disc computed from its chords: Σ_dy h(2h+1)(h+1)/3.
  const int r = 7;
  Map map(80, 40, {"Y"});
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 80; ++x)
      map.at(x, y, 0) = float(0.25 + 0.01 * x);
  double sum_dx2 = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const double h = perfuse::blend::disc_half_width(r, dy);
    sum_dx2 += h * (2 * h + 1) * (h + 1) / 3;
  }
  const double expected_sigma = 0.01 * std::sqrt(sum_dx2 / double(perfuse::blend::disc_area(r)));
  DiscStatisticsOptions options;
  options.radius = r;
  const auto stats = disc_statistics(map, options);
  for (int x = r; x < 80 - r; ++x) {
    ASSERT_NEAR(stats.mean.at(x, 20, 0), 0.25 + 0.01 * x, 1e-6);
    ASSERT_NEAR(stats.stddev.at(x, 20, 0), expected_sigma, 1e-6);
  }
}

TEST(DiscStatistics, BadArgumentsThrow) {
  const Map map = random_map(10, 10, 1, 1);
  DiscStatisticsOptions options;
  options.radius = -1;
  EXPECT_THROW(disc_statistics(map, options), perfuse::Error);
  options.radius = 2;
  const Map wrong_mask(9, 10, {"mask"}, 1.0f);
  options.mask = &wrong_mask;
  EXPECT_THROW(disc_statistics(map, options), perfuse::Error);
  EXPECT_THROW(disc_statistics(Map(), DiscStatisticsOptions{}), perfuse::Error);
}

}  // namespace
