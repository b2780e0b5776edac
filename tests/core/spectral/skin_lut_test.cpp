#include "perfuse/spectral/skin_lut.h"

#include <gtest/gtest.h>

#include <cmath>

#include "perfuse/image/io.h"
#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/light_spectrum.h"
#include "scratch_folder.h"
#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::testing::error_message;

namespace {

// A smooth synthetic camera (Gaussian channels at 600, 540, 460 nm) under illuminant A.
CameraResponse gaussian_camera(const WavelengthGrid& grid) {
  CameraResponse camera;
  const double centres[3] = {600, 540, 460};
  for (int c = 0; c < 3; ++c) {
    camera.curves[c] = Spectrum(grid);
    for (int l = 0; l < grid.size(); ++l)
      camera.curves[c][l] = std::exp(-0.5 * std::pow((grid.nm(l) - centres[c]) / 35.0, 2));
  }
  return combined_with_light(camera, light_spectrum("A", grid));
}

TEST(LutAxis, SpacingAndPositionsInvertEachOther) {
  const LutAxis log_axis{0.001, 0.1, 5, AxisSpacing::kLog};
  EXPECT_NEAR(log_axis.value(2), 0.01, 1e-15);
  EXPECT_NEAR(log_axis.position(0.01), 2.0, 1e-12);
  const LutAxis linear{0.0, 0.5, 6, AxisSpacing::kLinear};
  EXPECT_NEAR(linear.value(3), 0.3, 1e-15);
  EXPECT_NEAR(linear.position(0.25), 2.5, 1e-12);
  error_message([] { LutAxis::parse_range("0:0.5", "--melanin-range", 256, AxisSpacing::kLog); });
  error_message([] { LutAxis::parse_range("0.5:0.1", "--melanin-range", 256, AxisSpacing::kLinear); });
  EXPECT_NE(error_message([] {
              LutAxis::parse_range("0.1:1.5", "--melanin-range", 256, AxisSpacing::kLinear);
            }).find("--melanin-range"),
            std::string::npos);
}

TEST(SkinLut, KubelkaMunkCellsAreEq36OfTheModel) {
  SkinLutOptions options;
  options.melanin = {0.001, 0.5, 9, AxisSpacing::kLog};
  options.haemoglobin = {0.001, 0.1, 7, AxisSpacing::kLinear};
  const SkinParameters skin;
  const SkinReflectanceTable table = skin_reflectance_table(skin, options);
  const CameraResponse filters = gaussian_camera(options.grid);
  const perfuse::image::Map lut = skin_lut(table, filters, "gaussian", "A");
  ASSERT_EQ(lut.width(), 9);
  ASSERT_EQ(lut.height(), 7);
  const double white_g = camera_integral(Spectrum(options.grid, 1.0), filters.curves[1]);
  for (int h : {0, 3, 6})
    for (int m : {0, 4, 8}) {
      SkinParameters cell = skin;
      cell.melanin_fraction = options.melanin.value(m);
      cell.blood_fraction = options.haemoglobin.value(h);
      const auto rgb = camera_rgb(kubelka_munk_reflectance(cell, options.grid), filters);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(lut.at(m, h, c), rgb[c] / white_g, 1e-6 * (1 + rgb[c] / white_g))
            << m << " " << h << " " << c;
    }
  // Darker with more melanin (every channel) and with more haemoglobin (green).
  for (int h = 0; h < 7; ++h)
    for (int m = 1; m < 9; ++m)
      for (int c = 0; c < 3; ++c)
        EXPECT_LT(lut.at(m, h, c), lut.at(m - 1, h, c));
  for (int h = 1; h < 7; ++h)
    EXPECT_LT(lut.at(0, h, 1), lut.at(0, h - 1, 1));
}

TEST(SkinLut, WritesExrWithMetadata) {
  perfuse::testing::ScratchFolder scratch;
  SkinLutOptions options;
  options.melanin.count = 16;
  options.haemoglobin.count = 8;
  const SkinReflectanceTable table = skin_reflectance_table(SkinParameters(), options);
  const perfuse::image::Map lut = skin_lut(table, gaussian_camera(options.grid), "gaussian", "A");
  perfuse::image::write_map(lut, scratch / "lut.exr");
  const perfuse::image::Map back = perfuse::image::read_map(scratch / "lut.exr");
  EXPECT_EQ(back.at(5, 3, 2), lut.at(5, 3, 2));
  EXPECT_EQ(back.metadata().at("perfuse:Model").to_string().substr(0, 2), "km");
  EXPECT_EQ(back.metadata().at("perfuse:MelaninAxis").to_string().substr(0, 16), "0.001:0.5 x16 lo");
  EXPECT_EQ(back.metadata().at("perfuse:Wavelengths").to_string(), "400:700:10 nm");
}

TEST(SkinLut, MonteCarloTableFallsWithHaemoglobinAndMelanin) {
  // White Monte Carlo on a small table: monotone along both axes (at 420 and 540 nm for haemoglobin).
  SkinLutOptions options;
  options.model = SkinModel::kMonteCarlo;
  options.grid = WavelengthGrid(420, 540, 120);
  options.melanin = {0.01, 0.4, 4, AxisSpacing::kLog};
  options.haemoglobin = {0.005, 0.1, 4, AxisSpacing::kLog};
  options.monte_carlo.photons = 20000;
  const SkinReflectanceTable table = skin_reflectance_table(SkinParameters(), options);
  for (int l = 0; l < 2; ++l)
    for (int h = 0; h < 4; ++h)
      for (int m = 0; m < 4; ++m) {
        const double r = table.spectrum(m, h)[l];
        EXPECT_GT(r, 0);
        if (m > 0) EXPECT_LT(r, table.spectrum(m - 1, h)[l]);
        // Under much melanin the light that reaches the dermis is below float resolution (at 420 nm,
        // exp(−μa_epi · 0.5 mm) ≈ 1e-9): there the table may only not rise.
        if (h > 0 && m == 0) EXPECT_LT(r, table.spectrum(m, h - 1)[l]);
        if (h > 0) EXPECT_LE(r, table.spectrum(m, h - 1)[l]);
      }
}

}  // namespace
