#include "perfuse/image/map_algo.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <limits>
#include <random>

#include "perfuse/base/error.h"

using perfuse::image::Map;

namespace {

Map random_map(int width, int height, int channels, unsigned seed) {
  std::vector<std::string> names;
  for (int c = 0; c < channels; ++c)
    names.push_back("C" + std::to_string(c));
  Map map(width, height, names);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (std::size_t i = 0; i < map.pixel_count() * channels; ++i)
    map.data()[i] = uniform(rng);
  return map;
}

TEST(ResampleBilinear, ReproducesALinearFunctionExactly) {
  // Analytic case: bilinear interpolation of f(x, y) = a + b·x + c·y is exact wherever no clamping occurs.
  const int w = 40, h = 30;
  Map src(w, h, {"Y"});
  auto f = [](double x, double y) { return 0.5 + 0.03 * x - 0.02 * y; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      src.at(x, y, 0) = float(f(x, y));
  const int dw = 97, dh = 71;
  const Map dst = perfuse::image::resample_bilinear(src, dw, dh);
  for (int y = 0; y < dh; ++y) {
    for (int x = 0; x < dw; ++x) {
      const double sx = (x + 0.5) * w / dw - 0.5, sy = (y + 0.5) * h / dh - 0.5;
      if (sx < 0 || sy < 0 || sx > w - 1 || sy > h - 1) continue;
      ASSERT_NEAR(dst.at(x, y, 0), f(sx, sy), 2e-6) << x << "," << y;
    }
  }
}

TEST(ResampleBilinear, SameSizeIsIdentityAndRegionsMatchTheWhole) {
  const Map src = random_map(23, 19, 2, 1);
  const Map same = perfuse::image::resample_bilinear(src, 23, 19);
  for (std::size_t i = 0; i < src.pixel_count() * 2; ++i)
    ASSERT_FLOAT_EQ(same.data()[i], src.data()[i]);
  const Map whole = perfuse::image::resample_bilinear(src, 50, 40, 1);
  Map part(50, 40, src.channel_names(), -7.0f);
  perfuse::image::resample_bilinear(part, src, 50, 40, perfuse::image::Roi{10, 30, 5, 25});
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 50; ++x) {
      const bool inside = x >= 10 && x < 30 && y >= 5 && y < 25;
      ASSERT_EQ(part.at(x, y, 1), inside ? whole.at(x, y, 1) : -7.0f);
    }
}

TEST(DownsampleBox, MatchesBlockMeansAndOpenImageIO) {
  const Map src = random_map(64, 48, 3, 2);
  const Map dst = perfuse::image::downsample_box(src, 4);
  ASSERT_EQ(dst.width(), 16);
  ASSERT_EQ(dst.height(), 12);
  // Second method: OpenImageIO's box-filtered resize to an exact divisor is the block mean.
  OIIO::ImageBuf buffer(OIIO::ImageSpec(64, 48, 3, OIIO::TypeDesc::FLOAT));
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      float pixel[3] = {src.at(x, y, 0), src.at(x, y, 1), src.at(x, y, 2)};
      buffer.setpixel(x, y, pixel);
    }
  const OIIO::ImageBuf resized =
      OIIO::ImageBufAlgo::resize(buffer, "box", 1.0f, OIIO::ROI(0, 16, 0, 12, 0, 1, 0, 3));
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 16; ++x)
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(dst.at(x, y, c), resized.getchannel(x, y, 0, c), 1e-5);
}

TEST(DownsampleBox, PartialBorderBlocksAverageWhatTheyHave) {
  Map src(5, 3, {"Y"});
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x)
      src.at(x, y, 0) = float(x + 10 * y);
  const Map dst = perfuse::image::downsample_box(src, 2);
  ASSERT_EQ(dst.width(), 3);
  ASSERT_EQ(dst.height(), 2);
  EXPECT_FLOAT_EQ(dst.at(0, 0, 0), (0 + 1 + 10 + 11) / 4.0f);
  EXPECT_FLOAT_EQ(dst.at(2, 0, 0), (4 + 14) / 2.0f);
  EXPECT_FLOAT_EQ(dst.at(1, 1, 0), (22 + 23) / 2.0f);
  EXPECT_FLOAT_EQ(dst.at(2, 1, 0), 24.0f);
  EXPECT_THROW(perfuse::image::downsample_box(src, 0), perfuse::Error);
}

TEST(ChannelStats, RampHasAnalyticMomentsAndCountsNonFinite) {
  // A ramp 0..n-1 has mean (n-1)/2 and population variance (n²-1)/12.
  const int n = 1000;
  Map map(n, 1, {"Y"});
  for (int x = 0; x < n; ++x)
    map.at(x, 0, 0) = float(x);
  auto stats = perfuse::image::channel_stats(map)[0];
  EXPECT_DOUBLE_EQ(stats.mean, (n - 1) / 2.0);
  EXPECT_NEAR(stats.stddev, std::sqrt((double(n) * n - 1) / 12.0), 1e-9);
  EXPECT_EQ(stats.min, 0);
  EXPECT_EQ(stats.max, n - 1);
  map.at(3, 0, 0) = std::numeric_limits<float>::quiet_NaN();
  map.at(7, 0, 0) = std::numeric_limits<float>::infinity();
  map.at(8, 0, 0) = -std::numeric_limits<float>::infinity();
  stats = perfuse::image::channel_stats(map, {}, 1)[0];
  EXPECT_EQ(stats.nan_count, 1);
  EXPECT_EQ(stats.inf_count, 2);
  EXPECT_EQ(stats.finite_count, n - 3);
  EXPECT_NEAR(stats.mean, (n * (n - 1) / 2.0 - 3 - 7 - 8) / (n - 3), 1e-9);
}

TEST(ChannelStats, AgreesWithOpenImageIOAndAcrossThreadCounts) {
  const Map map = random_map(301, 157, 2, 9);
  OIIO::ImageBuf buffer(OIIO::ImageSpec(301, 157, 2, OIIO::TypeDesc::FLOAT));
  for (int y = 0; y < 157; ++y)
    for (int x = 0; x < 301; ++x) {
      float pixel[2] = {map.at(x, y, 0), map.at(x, y, 1)};
      buffer.setpixel(x, y, pixel);
    }
  const auto oiio = OIIO::ImageBufAlgo::computePixelStats(buffer);
  const auto one = perfuse::image::channel_stats(map, {}, 1);
  const auto many = perfuse::image::channel_stats(map, {}, 2);
  for (int c = 0; c < 2; ++c) {
    EXPECT_NEAR(one[c].mean, oiio.avg[c], 1e-6);
    EXPECT_NEAR(one[c].stddev, oiio.stddev[c], 1e-6);
    EXPECT_EQ(one[c].min, oiio.min[c]);
    EXPECT_EQ(one[c].max, oiio.max[c]);
    EXPECT_NEAR(many[c].mean, one[c].mean, 1e-12);
  }
}

}  // namespace
