#include "perfuse/spectral/albedo.h"

#include <gtest/gtest.h>

#include <cmath>

#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::testing::error_message;

namespace {

// A table whose every cell reflects `value` at every wavelength.
SkinReflectanceTable flat_table(float value) {
  SkinReflectanceTable table;
  table.melanin = {0.001, 0.5, 3, AxisSpacing::kLog};
  table.haemoglobin = {0.001, 0.1, 2, AxisSpacing::kLog};
  table.values.assign(3 * 2 * table.grid.size(), value);
  return table;
}

TEST(Albedo, GreyReflectorIsGreyInD65WorkingSpaces) {
  // A spectrally flat reflector is neutral: R = G = B = its reflectance in Linear Rec.709 and ACEScg.
  const perfuse::color::Config config = perfuse::color::Config::builtin();
  for (const char* space : {"Linear Rec.709", "ACEScg"})
    for (float value : {1.0f, 0.18f}) {
      const perfuse::image::Map lut = albedo_lut(flat_table(value), space, config);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(lut.at(1, 1, c), value, 2e-5) << space << " " << c;
    }
  EXPECT_EQ(error_message([&] { albedo_lut(flat_table(1), "Raw", config); }, perfuse::ErrorCode::kColorSpace)
                .substr(0, 13),
            "--space \"Raw\"");
}

TEST(Albedo, MapsLookUpTheTableBilinearly) {
  SkinReflectanceTable table = flat_table(0);
  const perfuse::color::Config config = perfuse::color::Config::builtin();
  // Cell (m, h) reflects 0.1 (m + 1) (h + 1): bilinear in index space between nodes.
  for (int h = 0; h < 2; ++h)
    for (int m = 0; m < 3; ++m)
      for (int l = 0; l < table.grid.size(); ++l)
        table.values[(std::size_t(h) * 3 + m) * table.grid.size() + l] = 0.1f * (m + 1) * (h + 1);
  const perfuse::image::Map lut = albedo_lut(table, "Linear Rec.709", config);
  perfuse::image::Map melanin(2, 1, {"melanin"}), haemoglobin(2, 1, {"haemoglobin"});
  melanin.at(0, 0, 0) = static_cast<float>(table.melanin.value(1));
  haemoglobin.at(0, 0, 0) = static_cast<float>(table.haemoglobin.value(1));
  melanin.at(1, 0, 0) = static_cast<float>(std::sqrt(table.melanin.value(0) * table.melanin.value(1)));
  haemoglobin.at(1, 0, 0) = static_cast<float>(table.haemoglobin.value(0));
  const perfuse::image::Map out = albedo(melanin, haemoglobin, lut, table.melanin, table.haemoglobin);
  EXPECT_NEAR(out.at(0, 0, 1), 0.4, 1e-5);   // node (1, 1)
  EXPECT_NEAR(out.at(1, 0, 1), 0.15, 1e-5);  // half-way (log axis) between (0, 0) and (1, 0)
  melanin.at(1, 0, 0) = 1.5f;
  EXPECT_NE(error_message([&] {
              albedo(melanin, haemoglobin, lut, table.melanin, table.haemoglobin);
            }).find("melanin map: texel (1, 0)"),
            std::string::npos);
}

}  // namespace
