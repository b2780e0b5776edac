#include "perfuse/capture/chart_sampling.h"

#include <gtest/gtest.h>

#include <string>

#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/spectral/light_spectrum.h"

namespace perfuse::capture {
namespace {

// Samples as `perfuse chart sample` writes them, with one patch's field replaced by `patch_field`.
std::string samples_text(const std::string& patch_field = "\"pixels\": 100") {
  return R"({"format": "perfuse chart samples 1", "photo": "chart.exr", "chart": "colorchecker24",
    "width": 640, "height": 480, "points": [[10, 10], [600, 12], [598, 470], [8, 468]],
    "mask_fraction": 0.5, "saturation_level": 0.98, "patches": [
    {"patch": 1, "name": "P1", "centre": [10, 20], "rgb": [0.1, 0.2, 0.3], "spread": [0.01, 0.01, 0.01],
     "saturated_pixels": 0, )" +
         patch_field + "}]}";
}

TEST(ChartSamples, ParsesWhatSampleWrites) {
  const ChartSamples samples = parse_samples_json(samples_text(), "samples.json");
  ASSERT_EQ(samples.patches.size(), 1u);
  EXPECT_EQ(samples.patches[0].pixels, 100);
  EXPECT_EQ(samples.width, 640);
  EXPECT_DOUBLE_EQ(samples.patches[0].rgb[2], 0.3);
}

// Regressions from tests/fuzz/chart_samples_fuzz (issue 26): 1e300 pixels reached a cast to int inside
// nlohmann::json, and patch -2147483648 overflowed on the way to 0-based (both undefined; UBSan).
TEST(ChartSamples, CountsMustBeWholeNumbersInRange) {
  for (const std::string& field : {std::string("\"pixels\": 1e300"), std::string("\"pixels\": 1099511627776"),
                                   std::string("\"pixels\": -1"), std::string("\"pixels\": 2.5")}) {
    try {
      parse_samples_json(samples_text(field), "samples.json");
      ADD_FAILURE() << field << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("samples.json: \"pixels\" must be a whole number 0 … 2147483646"),
                std::string::npos)
          << e.what();
    }
  }
  std::string text = samples_text();
  text.replace(text.find("\"patch\": 1"), 10, "\"patch\": -2147483648");
  try {
    parse_samples_json(text, "samples.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"patch\" must be a whole number"), std::string::npos) << e.what();
  }
}

// A clean 8-bit patch: every pixel the same value (spread 0), yet rounded by up to half a step, so its
// uncertainty is the uniform distribution's step / √12 (1/255 here), not 0. Written and read back; samples
// without the field are read with spread / √pixels.
TEST(ChartSampling, UncertaintyOfACleanEightBitPatchIsItsRounding) {
  const spectral::WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  spectral::CameraResponse filters;
  for (int c = 0; c < 3; ++c) {
    filters.curves[c] = spectral::Spectrum(grid);
    for (int k = 0; k < grid.size(); ++k)
      filters.curves[c][k] = std::exp(-0.5 * std::pow((grid.nm(k) - (600.0 - 70 * c)) / 40, 2));
  }
  ChartPhotoOptions options;
  options.illumination_falloff = 0;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, options);
  image::Map eight_bit = degrade_chart_photo(photo.image, {8});
  eight_bit.at(0, 0, 0) = 0, eight_bit.at(1, 0, 0) = 1.0f / 255;  // two neighbouring levels, off the masks
  const ChartSamples samples = sample_chart(eight_bit, chart, photo.corner_centres);
  const double expected = 1.0 / 255 / std::sqrt(12.0);
  for (const PatchSample& patch : samples.patches)
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(patch.spread[c], 1e-6) << patch.name << " " << c;  // 0 but for the sum of squares
      EXPECT_NEAR(patch.uncertainty[c], expected, 1e-7 * expected) << patch.name << " " << c;
    }
  const ChartSamples read = parse_samples_json(samples_json(samples), "samples.json");
  EXPECT_DOUBLE_EQ(read.patches[5].uncertainty[1], samples.patches[5].uncertainty[1]);
  const ChartSamples old = parse_samples_json(samples_text(), "samples.json");
  EXPECT_NEAR(old.patches[0].uncertainty[0], 0.01 / std::sqrt(100.0), 1e-12);
}

}  // namespace
}  // namespace perfuse::capture
