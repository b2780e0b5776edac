#include "perfuse/capture/chart_sampling.h"

#include <gtest/gtest.h>

#include <string>

#include "perfuse/base/error.h"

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

}  // namespace
}  // namespace perfuse::capture
