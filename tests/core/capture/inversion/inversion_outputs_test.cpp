// perfuse/capture/inversion_outputs.h: the inversion's maps written with the measured defaults read back
// as the old writer's (float, zip) pixels, bit for bit for the float maps; the half confidence map within
// its stated bound, its integer channels exact; lossy or unknown overrides refused.
#include "perfuse/capture/inversion_outputs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "scratch_folder.h"

namespace perfuse::capture {
namespace {

// A noisy map like an inversion's (smooth values times 1 % noise, a NaN where a pixel is invalid).
image::Map noisy_map(const std::string& channel, float low, float high) {
  image::Map map(67, 45, {channel});
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x)
      map.at(x, y, 0) = (low + (high - low) * x / map.width()) * (1 + noise(rng));
  map.at(3, 4, 0) = NAN;
  return map;
}

TEST(InversionOutputs, FloatMapsReadBackBitForBitAsTheOldWritersPixels) {
  testing::ScratchFolder folder;
  image::WriteOptions old_writer;  // verb_invert before the measured defaults: float, zip
  old_writer.pixel_type = image::PixelType::kFloat;
  old_writer.compression = "zip";
  for (const char* channel : {"melanin", "haemoglobin", "shading"}) {
    const image::Map map = noisy_map(channel, 0.01f, 0.4f);
    image::write_map(map, folder.path() / "old.exr", old_writer);
    image::write_map(map, folder.path() / "new.exr", inversion_write_options(channel));
    const image::Map old_back = image::read_map(folder.path() / "old.exr");
    const image::Map new_back = image::read_map(folder.path() / "new.exr");
    ASSERT_EQ(new_back.file_pixel_types().front(), image::PixelType::kFloat) << channel;
    EXPECT_EQ(std::memcmp(old_back.plane(0), new_back.plane(0), map.pixel_count() * sizeof(float)), 0)
        << channel;
    // And both are the pixels written (NaN kept as NaN).
    EXPECT_EQ(std::memcmp(map.plane(0), new_back.plane(0), map.pixel_count() * sizeof(float)), 0) << channel;
  }
}

TEST(InversionOutputs, HalfConfidenceKeepsFlagsExactAndConfidenceWithinTheBound) {
  testing::ScratchFolder folder;
  image::Map map(64, 48, {"confidence", "flags", "solutions"});
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> flags(0, 255), solutions(0, 6);
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x) {
      map.at(x, y, 0) = unit(rng);
      map.at(x, y, 1) = static_cast<float>(flags(rng));
      map.at(x, y, 2) = static_cast<float>(solutions(rng));
    }
  map.at(0, 0, 0) = 1.0f;
  image::write_map(map, folder.path() / "confidence.exr", inversion_write_options("confidence"));
  const image::Map back = image::read_map(folder.path() / "confidence.exr");
  ASSERT_EQ(back.file_pixel_types().front(), image::PixelType::kHalf);
  double worst = 0;
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x) {
      worst = std::max(worst, double(std::abs(back.at(x, y, 0) - map.at(x, y, 0))));
      ASSERT_EQ(back.at(x, y, 1), map.at(x, y, 1)) << x << "," << y;
      ASSERT_EQ(back.at(x, y, 2), map.at(x, y, 2)) << x << "," << y;
    }
  // Half's step is 2^-11 on [0.5, 1): rounding to nearest is off by at most half of it, 2^-12.
  EXPECT_LE(worst, kConfidenceHalfError);
  EXPECT_GT(worst, kConfidenceHalfError / 8);  // it is half, not float
  EXPECT_EQ(back.at(0, 0, 0), 1.0f);
}

TEST(InversionOutputs, OverridesAreLosslessOpenExrCompressions) {
  EXPECT_EQ(inversion_write_options("melanin", "zip:3").compression, "zip:3");
  EXPECT_EQ(inversion_write_options("confidence", "piz").compression, "piz");
  for (const char* refused : {"dwaa", "pxr24", "b44", "jpeg", "zip:x"}) {
    try {
      inversion_write_options("melanin", refused, "--compression");
      ADD_FAILURE() << refused << " was accepted";
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find("--compression"), std::string::npos) << error.what();
      EXPECT_NE(std::string(error.what()).find(refused), std::string::npos) << error.what();
    }
  }
  EXPECT_THROW(inversion_write_options("texture"), Error);
  EXPECT_TRUE(image::is_lossless_exr_compression("zips:9"));
  EXPECT_FALSE(image::is_lossless_exr_compression("dwab:45"));
}

}  // namespace
}  // namespace perfuse::capture
