// rig::build_rig_folder: a rig folder from map files. Independent expectations: build_rig on the same maps
// in memory (the folder must hold that rig), the β repair the header states (NaN stored as 0, counted in
// a note), and errors naming the file and option.
#include "perfuse/rig/build_rig_folder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/rig_folder.h"

namespace perfuse::rig {
namespace {

constexpr int kW = 40, kH = 32;

image::Map field(const char* channel, double mean, double slope, double wave) {
  image::Map map(kW, kH, {channel});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      map.at(x, y, 0) = float(mean + slope * x / kW + wave * std::sin(0.7 * x + 1.3 * y));
  return map;
}

void expect_equal_maps(const image::Map& a, const image::Map& b, const char* what) {
  ASSERT_EQ(a.pixel_count(), b.pixel_count()) << what;
  for (std::size_t i = 0; i < a.pixel_count() * a.channels(); ++i)
    ASSERT_FLOAT_EQ(a.data()[i], b.data()[i]) << what << " " << i;
}

class BuildRigFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    image::write_map(field("haemoglobin", 0.05, 0.01, 0.004), scratch_ / "neutral.exr");
    image::write_map(field("melanin", 0.1, 0.0, 0.0), scratch_ / "melanin.exr");
    image::write_map(field("haemoglobin", 0.07, 0.02, 0.006), scratch_ / "joy.exr");
    options_.neutral = (scratch_ / "neutral.exr").string();
    options_.melanin = (scratch_ / "melanin.exr").string();
    options_.expressions = {{"joy", (scratch_ / "joy.exr").string()}};
    options_.build.radius = 4, options_.build.downsample_factor = 2;
    options_.out = (scratch_ / "face.perfuse").string();
  }
  testing::ScratchFolder scratch_;
  RigFolderOptions options_;
};

TEST_F(BuildRigFolder, TheFolderHoldsTheRigBuiltFromTheMapsInMemory) {
  image::Map beta = field("beta", 2.0, 0.0, 0.0);
  beta.at(3, 4, 0) = NAN, beta.at(5, 6, 0) = NAN;
  image::write_map(beta, scratch_ / "beta.exr");
  options_.beta = (scratch_ / "beta.exr").string();
  std::vector<std::string> notes;
  options_.note = [&](const std::string& note) { notes.push_back(note); };
  const RigFolder folder = build_rig_folder(options_);

  const Rig expected = build_rig(
      image::read_map(scratch_ / "neutral.exr"), image::read_map(scratch_ / "melanin.exr"),
      {{"joy", image::read_map(scratch_ / "joy.exr"), options_.expressions[0].second}}, options_.build);
  const Rig read = read_rig(options_.out);
  ASSERT_EQ(read.expressions.size(), 1u);
  EXPECT_EQ(read.expressions[0].name, "joy");
  EXPECT_EQ(read.radius, 4);
  expect_equal_maps(read.h0, expected.h0, "h0");
  expect_equal_maps(read.expressions[0].bias, expected.expressions[0].bias, "bias");
  expect_equal_maps(read.expressions[0].scale, expected.expressions[0].scale, "scale");
  EXPECT_EQ(read.provenance.at("neutral_haemoglobin"), options_.neutral);
  EXPECT_EQ(read.provenance.at("beta"), options_.beta);
  ASSERT_TRUE(read.beta);
  EXPECT_EQ(read.beta->at(3, 4, 0), 0.0f);
  EXPECT_EQ(read.beta->at(0, 0, 0), 2.0f);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_EQ(notes[0], options_.beta + ": 2 texels without a fitted β stored as 0");
  EXPECT_EQ(folder.rig.width, kW);
}

TEST_F(BuildRigFolder, ErrorsNameTheFileAndWhatWasExpected) {
  image::write_map(image::Map(kW / 2, kH, {"beta"}, 1.0f), scratch_ / "small_beta.exr");
  options_.beta = (scratch_ / "small_beta.exr").string();
  try {
    build_rig_folder(options_);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "--beta " + options_.beta + " is 20 x 32 x 1, expected the neutral's 40 x 32 x 1");
  }
  EXPECT_FALSE(std::filesystem::exists(options_.out));  // nothing written half
  options_.beta.clear();
  options_.neutral = (scratch_ / "melanin.exr").string();  // a melanin map given as the neutral
  EXPECT_THROW(build_rig_folder(options_), Error);
}

}  // namespace
}  // namespace perfuse::rig
