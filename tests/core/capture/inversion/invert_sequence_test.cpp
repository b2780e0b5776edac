// capture::invert_sequence: the inversion of a photo or a frame sequence into files. Photos are made of a
// Kubelka–Munk LUT's own colours (each pixel one of its nodes, times a shading), so the independent
// expectation is the LUT's axes; a sequence is checked against invert_photo on each frame (a second path
// to the same maps) and against the per-frame failure and skip conventions of perfuse/base/sequence.h.
#include "perfuse/capture/invert_sequence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "../../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"

namespace perfuse::capture {
namespace {

namespace fs = std::filesystem;

image::Map km_lut(int count) {
  const spectral::WavelengthGrid grid;
  spectral::CameraResponse camera;
  const double peaks[3] = {600, 540, 460}, widths[3] = {30, 30, 25};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    for (double nm : grid.wavelengths_nm())
      v.push_back(std::exp(-0.5 * std::pow((nm - peaks[c]) / widths[c], 2)));
    camera.curves[c] = spectral::Spectrum(grid, v);
  }
  spectral::SkinLutOptions options;
  options.melanin = {0.002, 0.05, count, spectral::AxisSpacing::kLog};
  options.haemoglobin = {0.002, 0.06, count, spectral::AxisSpacing::kLog};
  const auto table = spectral::skin_reflectance_table(spectral::SkinParameters::thesis(), options);
  return spectral::skin_lut(table,
                            spectral::combined_with_light(camera, spectral::blackbody_spectrum(3200, grid)),
                            "gaussian", "blackbody:3200");
}

// The LUT's colours × shading as a float photo.
void write_photo(const image::Map& lut, double shading, const fs::path& path) {
  image::Map photo = lut.select_channels({"R", "G", "B"});
  for (std::size_t i = 0; i < photo.pixel_count() * 3; ++i)
    photo.data()[i] *= static_cast<float>(shading);
  photo.set_color_space("Raw");
  image::write_map(photo, path);
}

class InvertSequence : public ::testing::Test {
 protected:
  void SetUp() override {
    lut_ = km_lut(12);
    image::write_map(lut_, scratch_ / "lut.exr");
    options_.lut = (scratch_ / "lut.exr").string();
    options_.grid = 0;  // every pixel solved exactly
  }
  image::Map lut_;
  testing::ScratchFolder scratch_;
  InvertSequenceOptions options_;
};

TEST_F(InvertSequence, OnePhotoComesBackAsTheTablesAxes) {
  write_photo(lut_, 0.6, scratch_ / "photo.exr");
  options_.photo = (scratch_ / "photo.exr").string();
  options_.out_dir = scratch_ / "out";
  const InvertSequenceResult result = invert_sequence(options_);
  ASSERT_FALSE(result.sequence);
  ASSERT_EQ(result.frames.size(), 1u);
  const InvertedFrame& frame = result.frames[0];
  EXPECT_EQ(frame.status, FrameStatus::kWritten);
  EXPECT_EQ(frame.melanin, scratch_ / "out" / "melanin.exr");
  EXPECT_EQ(frame.width, 12);
  EXPECT_EQ(frame.counts.pixels, 144);
  // Previews by default for one photo.
  for (const char* name : {"melanin", "haemoglobin", "shading", "confidence"}) {
    EXPECT_TRUE(fs::exists(scratch_ / "out" / (std::string(name) + ".exr"))) << name;
    EXPECT_TRUE(fs::exists(scratch_ / "out" / (std::string(name) + ".png"))) << name;
  }
  const auto axes = spectral::skin_lut_axes(lut_, "lut");
  const image::Map melanin = image::read_map(scratch_ / "out" / "melanin.exr");
  const image::Map haemoglobin = image::read_map(scratch_ / "out" / "haemoglobin.exr");
  const image::Map shading = image::read_map(scratch_ / "out" / "shading.exr");
  const image::Map confidence = image::read_map(scratch_ / "out" / "confidence.exr");
  // Interior nodes only: on the table's last melanin column and haemoglobin row a node lies on the table
  // mesh's outer edge, which invert_photo does not always attribute to it (the CLI test takes medians over
  // every node; this is a per-node check). Observed: 11 of the 23 edge nodes of this 12² table.
  int clean = 0;
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 11; ++x) {
      if (confidence.at(x, y, 0) < 1) continue;  // a fold: two nodes alike
      ++clean;
      EXPECT_NEAR(melanin.at(x, y, 0) / axes.melanin.value(x), 1.0, 1e-3) << x << "," << y;
      EXPECT_NEAR(haemoglobin.at(x, y, 0) / axes.haemoglobin.value(y), 1.0, 1e-3) << x << "," << y;
      EXPECT_NEAR(shading.at(x, y, 0), 0.6, 1e-3) << x << "," << y;
    }
  EXPECT_GT(clean, 60);      // of 121
  result.throw_if_failed();  // nothing failed
}

TEST_F(InvertSequence, SequenceListsAMissingFrameWritesTheOthersAsInvertPhotoDoes) {
  write_photo(lut_, 0.5, scratch_ / "take.0001.exr");
  write_photo(lut_, 0.7, scratch_ / "take.0003.exr");
  options_.photo = (scratch_ / "take.####.exr").string();
  options_.frames = "1-3";
  options_.out_dir = scratch_ / "out";
  std::vector<int> called;
  const InvertSequenceResult result =
      invert_sequence(options_, [&](const InvertedFrame& frame, std::size_t, std::size_t total) {
        called.push_back(frame.frame);
        EXPECT_EQ(total, 3u);
      });
  EXPECT_TRUE(result.sequence);
  EXPECT_EQ(called, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(result.frames.size(), 3u);
  EXPECT_EQ(result.frames[0].status, FrameStatus::kWritten);
  EXPECT_EQ(result.frames[1].status, FrameStatus::kFailed);
  EXPECT_NE(result.frames[1].message.find("take.0002.exr: no such photo"), std::string::npos)
      << result.frames[1].message;
  EXPECT_EQ(result.frames[2].status, FrameStatus::kWritten);
  EXPECT_EQ(result.report.count(FrameStatus::kFailed), 1u);
  EXPECT_FALSE(fs::exists(scratch_ / "out" / "melanin.0002.exr"));
  EXPECT_FALSE(fs::exists(scratch_ / "out" / "melanin.0001.png"));  // no previews in a sequence
  EXPECT_THROW(result.throw_if_failed(), Error);

  // Frame 3 (inverted while frame 2 failed, in the other buffer) equals invert_photo on its photo.
  const SkinInverse inverse(NormalisedSkinTable(lut_, Normalisation::kSpherical, "lut"),
                            InverseOptions{InversionMethod::kMesh, 0});
  const InversionMaps direct =
      invert_photo(image::read_map(scratch_ / "take.0003.exr"), inverse, nullptr, InversionOptions{});
  const image::Map melanin = image::read_map(scratch_ / "out" / "melanin.0003.exr");
  ASSERT_EQ(melanin.pixel_count(), direct.melanin.pixel_count());
  for (std::size_t i = 0; i < melanin.pixel_count(); ++i) {
    const float a = melanin.data()[i], b = direct.melanin.data()[i];
    ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << i;
  }

  // Again with --skip-existing: frames 1 and 3 are kept, frame 2 fails again; all kept: nothing to do.
  options_.output = OutputPolicy::from_flags(false, true, true);
  const InvertSequenceResult again = invert_sequence(options_);
  EXPECT_EQ(again.report.count(FrameStatus::kSkipped), 2u);
  EXPECT_EQ(again.report.count(FrameStatus::kFailed), 1u);
  options_.frames = "1,3";
  EXPECT_TRUE(invert_sequence(options_).nothing_to_do);
}

TEST_F(InvertSequence, BadOptionsFailBeforeAnythingIsWritten) {
  write_photo(lut_, 0.6, scratch_ / "photo.exr");
  options_.photo = (scratch_ / "photo.exr").string();
  options_.out_dir = scratch_ / "out";
  options_.frames = "1-3";  // without a frame pattern
  EXPECT_THROW(invert_sequence(options_), Error);
  options_.frames.clear();
  options_.light = "D65";  // the table says blackbody:3200
  try {
    invert_sequence(options_);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("built for light blackbody:3200"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(scratch_ / "out" / "melanin.exr"));
}

}  // namespace
}  // namespace perfuse::capture
