// Raw development: bilinear demosaicing against analytic ramps for the four Bayer patterns, data-number
// scaling against DN / (2^bits − 1), dark subtraction at a temperature against a hand computation.
#include "perfuse/capture/raw_development.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

// Channels R, G, B as integer ramps a + b x + c y: sums of two or four of them divide exactly, so the
// bilinear mean of a linear field is exact in float too.
double ramp(int channel, int x, int y) {
  static const double a[3] = {10, 200, 4000}, b[3] = {3, -2, 7}, c[3] = {5, 11, -1};
  return a[channel] + b[channel] * x + c[channel] * y;
}

// The pattern's name read as its top-left 2 × 2 block, row by row (GenICam's naming): independent of
// bayer_site_channel.
int site_from_name(const std::string& name, int x, int y) {
  return static_cast<int>(std::string("RGB").find(name[(y % 2) * 2 + (x % 2)]));
}

TEST(RawDevelopment, PixelFormatsNameTheirPattern) {
  EXPECT_EQ(bayer_pattern("BayerRG12"), BayerPattern::kRGGB);
  EXPECT_EQ(bayer_pattern("BayerGR8"), BayerPattern::kGRBG);
  EXPECT_EQ(bayer_pattern("BayerGB16"), BayerPattern::kGBRG);
  EXPECT_EQ(bayer_pattern("BayerBG10"), BayerPattern::kBGGR);
  EXPECT_EQ(bayer_pattern("Mono14"), BayerPattern::kMono);
  try {
    bayer_pattern("RGB8");
    FAIL() << "RGB8 is not a raw format";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("RGB8"), std::string::npos) << error.what();
  }
}

TEST(RawDevelopment, BilinearDemosaicReproducesALinearRampInTheInterior) {
  const int W = 9, H = 8;
  for (const auto& [pattern, name] :
       {std::pair{BayerPattern::kRGGB, "RGGB"}, std::pair{BayerPattern::kGRBG, "GRBG"},
        std::pair{BayerPattern::kGBRG, "GBRG"}, std::pair{BayerPattern::kBGGR, "BGGR"}}) {
    SCOPED_TRACE(name);
    EXPECT_STREQ(bayer_pattern_name(pattern), name);
    image::Map mosaic(W, H, {"Y"});
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        ASSERT_EQ(bayer_site_channel(pattern, x, y), site_from_name(name, x, y)) << x << ", " << y;
        mosaic.at(x, y, 0) = static_cast<float>(ramp(site_from_name(name, x, y), x, y));
      }
    const image::Map rgb = demosaic_bilinear(mosaic, pattern);
    ASSERT_EQ(rgb.channel_names(), (std::vector<std::string>{"R", "G", "B"}));
    for (int y = 1; y < H - 1; ++y)
      for (int x = 1; x < W - 1; ++x)
        for (int c = 0; c < 3; ++c)
          EXPECT_EQ(rgb.at(x, y, c), ramp(c, x, y)) << "pixel " << x << ", " << y << " channel " << c;
    // On the border a pixel's own sample is kept; a missing channel is the mean of the neighbours inside.
    EXPECT_EQ(rgb.at(0, 0, site_from_name(name, 0, 0)), ramp(site_from_name(name, 0, 0), 0, 0));
  }
}

// The loop chart_simulation.cpp and inversion_evaluation.cpp had before they called demosaic_bilinear:
// their figures stay only if it gives the same bits, borders included.
TEST(RawDevelopment, BilinearDemosaicEqualsTheStraightforwardLoopBitForBit) {
  for (const auto [W, H] : {std::pair{7, 6}, std::pair{37, 23}, std::pair{2, 5}}) {
    std::mt19937 random(7);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    image::Map mosaic(W, H, {"raw"});
    for (std::size_t i = 0; i < mosaic.pixel_count(); ++i)
      mosaic.data()[i] = uniform(random);
    for (const auto& [pattern, name] :
         {std::pair{BayerPattern::kRGGB, "RGGB"}, std::pair{BayerPattern::kBGGR, "BGGR"},
          std::pair{BayerPattern::kGRBG, "GRBG"}, std::pair{BayerPattern::kGBRG, "GBRG"}}) {
      const image::Map rgb = demosaic_bilinear(mosaic, pattern, 2);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c) {
            float expected = mosaic.at(x, y, 0);
            if (site_from_name(name, x, y) != c) {
              double sum = 0;
              int count = 0;
              for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                  const int nx = x + dx, ny = y + dy;
                  if (nx < 0 || ny < 0 || nx >= W || ny >= H || site_from_name(name, nx, ny) != c) continue;
                  sum += mosaic.at(nx, ny, 0), ++count;
                }
              expected = static_cast<float>(sum / count);
            }
            ASSERT_EQ(rgb.at(x, y, c), expected)
                << name << " " << W << " x " << H << " pixel " << x << ", " << y << " channel " << c;
          }
    }
  }
}

TEST(RawDevelopment, TwelveBitDataNumbersDevelopToTheirFraction) {
  image::Map raw(4, 1, {"Y"});
  const int numbers[4] = {0, 1, 2048, 4095};
  for (int x = 0; x < 4; ++x)
    raw.at(x, 0, 0) = static_cast<float>(numbers[x] / 65535.0);  // as read_map gives a 16-bit TIFF
  RawDevelopment development;
  development.pixel_format = "Mono12";
  development.significant_bits = 12;
  const image::Map developed = develop_raw_frame(raw, development, "frame");
  ASSERT_EQ(developed.channel_names(), (std::vector<std::string>{"Y"}));
  for (int x = 0; x < 4; ++x)
    EXPECT_EQ(developed.at(x, 0, 0), static_cast<float>(numbers[x] / 4095.0)) << numbers[x];
  // 8-bit frames are widened unchanged: 255 is white.
  raw.at(3, 0, 0) = static_cast<float>(255 / 65535.0);
  development.significant_bits = 8;
  EXPECT_EQ(develop_raw_frame(raw, development, "frame").at(3, 0, 0), 1.0f);
  development.significant_bits = 17;
  EXPECT_THROW(develop_raw_frame(raw, development, "frame"), Error);
}

TEST(RawDevelopment, DarkModelIsSubtractedAtTheFrameTemperature) {
  // A 12-bit RGGB frame of 1000 DN everywhere; the dark model N = S T + B in read_map units (DN / 65535),
  // S = 2e-5 per °C and B = 1e-3 on the left column, twice that on the right.
  image::Map raw(2, 2, {"Y"}, static_cast<float>(1000 / 65535.0));
  image::Map dark(2, 2, {"Y.scale", "Y.bias"});
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      dark.at(x, y, 0) = static_cast<float>(2e-5 * (x + 1));
      dark.at(x, y, 1) = static_cast<float>(1e-3 * (x + 1));
    }
  RawDevelopment development;
  development.pixel_format = "BayerRG12";
  development.significant_bits = 12;
  development.dark = &dark;
  development.temperature_c = 40.0;
  const image::Map developed = develop_raw_frame(raw, development, "frame");
  // By hand: (1000 / 65535 − (S · 40 + B)) · 65535 / 4095 at each site; R at (0, 0), B at (1, 1).
  const double left = (1000 / 65535.0 - (2e-5 * 40 + 1e-3)) * 65535 / 4095;
  const double right = (1000 / 65535.0 - (4e-5 * 40 + 2e-3)) * 65535 / 4095;
  EXPECT_NEAR(developed.at(0, 0, 0), left, 1e-6);
  EXPECT_NEAR(developed.at(1, 1, 2), right, 1e-6);
  EXPECT_NEAR(developed.at(1, 0, 1), right, 1e-6);  // G at (1, 0) is its own sample
  EXPECT_NEAR(developed.at(1, 0, 0), left, 1e-6);   // R at (1, 0): its only R neighbour, (0, 0)
  // No temperature: an error naming the frame, unless the model does not depend on temperature.
  development.temperature_c.reset();
  try {
    develop_raw_frame(raw, development, "frame 3 camera L");
    FAIL() << "a temperature-dependent model needs the frame's temperature";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("frame 3 camera L: the frame has no sensor temperature"),
              std::string::npos)
        << error.what();
  }
  std::fill(dark.plane(0), dark.plane(0) + 4, 0.0f);
  EXPECT_NEAR(develop_raw_frame(raw, development, "frame").at(0, 0, 0),
              (1000 / 65535.0 - 1e-3) * 65535 / 4095, 1e-6);
  // A model of another size is refused, naming both sizes.
  image::Map small(1, 2, {"Y.scale", "Y.bias"});
  development.dark = &small;
  EXPECT_THROW(develop_raw_frame(raw, development, "frame"), Error);
}

}  // namespace
}  // namespace perfuse::capture
