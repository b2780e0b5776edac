// Tests for perfuse/spectral/skin_fit.h and skin_presets.h: the fit recovers the parameters of spectra
// made by the model itself, meets issue 12's targets on the measured NIST skin spectra (read from
// ../shared/data/skin at test time, skipped when absent), and rejects bad input by name.
#include "perfuse/spectral/skin_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/skin_presets.h"
#include "spectral/spectral_test_util.h"

namespace perfuse::spectral {
namespace {

using perfuse::testing::error_message;

const std::filesystem::path kSkinSpectra = std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "skin" /
                                           "real_skin_reflectance_nist_odd_subjects_380-800nm.csv";

struct Known {
  double melanin, blood, gain;
};

// A CSV table of gain · f(λ) for each known (Cm, Ch) on `grid`.
SpectralTable model_spectra(const SkinParameters& structure, const std::vector<Known>& known,
                            const WavelengthGrid& grid) {
  std::vector<Spectrum> columns;
  std::ostringstream text;
  text << "# made by the model\nwavelength_nm";
  for (std::size_t k = 0; k < known.size(); ++k) {
    SkinParameters skin = structure;
    skin.melanin_fraction = known[k].melanin;
    skin.blood_fraction = known[k].blood;
    columns.push_back(kubelka_munk_measured_reflectance(skin, grid) * known[k].gain);
    text << ",s" << k;
  }
  text << "\n";
  text.precision(17);
  for (int i = 0; i < grid.size(); ++i) {
    text << grid.nm(i);
    for (const Spectrum& column : columns)
      text << "," << column[i];
    text << "\n";
  }
  return parse_spectral_table(text.str(), "model spectra");
}

TEST(SkinFit, SurfaceReflectanceIsFresnelAtNormalIncidence) {
  EXPECT_NEAR(surface_reflectance(1.4), 0.16 / 5.76, 1e-15);  // ((1.4 − 1) / (1.4 + 1))²
  EXPECT_DOUBLE_EQ(surface_reflectance(1.0), 0.0);
  EXPECT_NE(error_message([] { surface_reflectance(0.5); }).find("refractive index"), std::string::npos);
}

TEST(SkinFit, MeasuredReflectanceIsSurfacePlusTransmittedDiffuse) {
  SkinParameters skin = skin_preset("default");
  skin.melanin_fraction = 0.03;
  skin.blood_fraction = 0.015;
  const WavelengthGrid grid(450, 680, 10);
  const Spectrum diffuse = kubelka_munk_reflectance(skin, grid);
  const Spectrum measured = kubelka_munk_measured_reflectance(skin, grid);
  const double rsp = surface_reflectance(skin.refractive_index);
  for (int i = 0; i < grid.size(); ++i)
    EXPECT_NEAR(measured[i], rsp + (1 - rsp) * diffuse[i], 1e-12) << grid.nm(i);
}

TEST(SkinFit, RoundTripRecoversMelaninHaemoglobinAndGain) {
  const SkinParameters structure = skin_preset("default");
  const std::vector<Known> known = {
      {0.01, 0.005, 0.9}, {0.05, 0.02, 1.1}, {0.2, 0.05, 0.95}, {0.003, 0.08, 1.0}};
  const SkinFitResult fit = fit_skin_spectra(model_spectra(structure, known, WavelengthGrid(440, 700, 5)),
                                             structure, SkinFitOptions{});
  ASSERT_EQ(fit.spectra.size(), known.size());
  for (std::size_t k = 0; k < known.size(); ++k) {
    EXPECT_NEAR(fit.spectra[k].melanin_fraction, known[k].melanin, 0.01 * known[k].melanin) << k;
    EXPECT_NEAR(fit.spectra[k].blood_fraction, known[k].blood, 0.01 * known[k].blood) << k;
    EXPECT_NEAR(fit.spectra[k].gain, known[k].gain, 0.01) << k;
    EXPECT_LT(fit.spectra[k].rms, 1e-5) << k;
  }
  EXPECT_EQ(fit.outer_evaluations, 0);
}

TEST(SkinFit, RoundTripRecoversSharedStructure) {
  SkinParameters truth = skin_preset("thesis");
  truth.epidermis_thickness_mm = 0.12;
  truth.dermis_scattering_scale = 0.7;
  const std::vector<Known> known = {
      {0.01, 0.01, 1.0}, {0.04, 0.03, 0.9}, {0.12, 0.006, 1.05}, {0.3, 0.02, 1.0}};
  SkinParameters start = truth;
  start.epidermis_thickness_mm = 0.25;
  start.dermis_scattering_scale = 0.5;
  SkinFitOptions options;
  options.grid = WavelengthGrid(450, 680, 10);
  options.free = parse_free_parameters("epidermis_thickness,dermis_scattering_scale");
  const SkinFitResult fit = fit_skin_spectra(model_spectra(truth, known, options.grid), start, options);
  EXPECT_NEAR(fit.skin.epidermis_thickness_mm, 0.12, 0.12 * 0.03);
  EXPECT_NEAR(fit.skin.dermis_scattering_scale, 0.7, 0.7 * 0.03);
  EXPECT_LT(fit.median_rms, 2e-4);
  EXPECT_GT(fit.outer_evaluations, 0);
}

TEST(SkinFit, MonteCarloRoundTripThroughTheWhiteMonteCarloTable) {
  // Spectra taken from a white-Monte-Carlo table at known cells (plus the surface reflection, times a
  // gain); the fit builds the same table (same seed) and must find the cells again.
  SkinFitOptions options;
  options.model = SkinModel::kMonteCarlo;
  options.grid = WavelengthGrid(450, 680, 23);
  options.melanin = {0.002, 0.4, 12, AxisSpacing::kLog};
  options.haemoglobin = {0.002, 0.2, 12, AxisSpacing::kLog};
  options.monte_carlo = {3000, 7, 0, nullptr};
  const SkinParameters skin = skin_preset("default");
  SkinLutOptions lut;
  lut.model = SkinModel::kMonteCarlo;
  lut.melanin = options.melanin;
  lut.haemoglobin = options.haemoglobin;
  lut.grid = options.grid;
  lut.monte_carlo = options.monte_carlo;
  const SkinReflectanceTable table = skin_reflectance_table(skin, lut);
  const std::vector<std::pair<int, int>> cells = {{2, 3}, {6, 5}, {9, 8}};
  const double rsp = surface_reflectance(skin.refractive_index), gain = 0.92;
  std::ostringstream text;
  text.precision(17);
  text << "wavelength_nm,a,b,c\n";
  for (int l = 0; l < options.grid.size(); ++l) {
    text << options.grid.nm(l);
    for (const auto& [m, h] : cells)
      text << "," << gain * (rsp + table.spectrum(m, h)[l]);
    text << "\n";
  }
  const SkinFitResult fit = fit_skin_spectra(parse_spectral_table(text.str(), "mc spectra"), skin, options);
  for (std::size_t k = 0; k < cells.size(); ++k) {
    EXPECT_NEAR(fit.spectra[k].melanin_fraction, options.melanin.value(cells[k].first),
                0.01 * options.melanin.value(cells[k].first));
    EXPECT_NEAR(fit.spectra[k].blood_fraction, options.haemoglobin.value(cells[k].second),
                0.01 * options.haemoglobin.value(cells[k].second));
    EXPECT_NEAR(fit.spectra[k].gain, gain, 1e-3);
  }
}

TEST(SkinFit, SpearmanRankCorrelationByHand) {
  // Ranks 0..4 against 1 0 3 2 4: Σd² = 4, ρ = 1 − 6 · 4 / (5 · 24) = 0.8.
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4, 5}, {2, 1, 4, 3, 5}), 0.8, 1e-12);
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4}, {40, 30, 20, 10}), -1.0, 1e-12);
  // A tie shares its average rank: ranks (0, 1.5, 1.5, 3) against (0, 1, 2, 3) give 3 / √10.
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 2, 3}, {1, 2, 3, 4}), 3 / std::sqrt(10.0), 1e-12);
  EXPECT_TRUE(std::isnan(spearman_rank_correlation({1, 2}, {1, 2})));
  EXPECT_TRUE(std::isnan(spearman_rank_correlation({1, 1, 1}, {1, 2, 3})));
}

TEST(SkinFit, CieLabOfFlatSpectraIsTheClosedForm) {
  const WavelengthGrid visible(380, 780, 5);
  // A perfect reflector is the white point: L* = 100, a* = b* = 0.
  const std::array<double, 3> white = cielab_d65(Spectrum(visible, 1.0));
  EXPECT_NEAR(white[0], 100, 1e-9);
  EXPECT_NEAR(white[1], 0, 1e-9);
  EXPECT_NEAR(white[2], 0, 1e-9);
  // A flat grey has Y/Yn = X/Xn = Z/Zn = R: L* = 116 R^(1/3) − 16 (CIE 015 Eq 8.1), no hue, and ITA° is
  // ±90° (lightness without yellowness), +90 above L* = 50 and −90 below.
  const std::array<double, 3> grey = cielab_d65(Spectrum(visible, 0.5));
  EXPECT_NEAR(grey[0], 116 * std::cbrt(0.5) - 16, 1e-9);
  EXPECT_NEAR(grey[1], 0, 1e-9);
  EXPECT_NEAR(grey[2], 0, 1e-9);
  EXPECT_NEAR(individual_typology_angle_degrees(Spectrum(visible, 0.5)), 90, 1e-6);
  EXPECT_NEAR(std::abs(individual_typology_angle_degrees(Spectrum(visible, 0.1))), 90, 1e-6);
  // Below (6/29)³ the linear segment: L* = (29/3)³ R = 903.3 R.
  EXPECT_NEAR(cielab_d65(Spectrum(visible, 0.005))[0], std::pow(29.0 / 3, 3) * 0.005, 1e-9);
  // Reflectance rising towards the red (as skin's does) is yellow and red: b* > 0, a* > 0, and so its ITA°
  // lies between 0 and 90 when L* > 50.
  std::vector<double> rising;
  for (double nm : visible.wavelengths_nm())
    rising.push_back(0.3 + 0.4 * (nm - 380) / 400);
  const std::array<double, 3> skin_like = cielab_d65(Spectrum(visible, rising));
  EXPECT_GT(skin_like[1], 0);
  EXPECT_GT(skin_like[2], 0);
  const double ita = individual_typology_angle_degrees(Spectrum(visible, rising));
  EXPECT_NEAR(ita, std::atan2(skin_like[0] - 50, skin_like[2]) * 180 / std::acos(-1.0), 1e-9);
  EXPECT_GT(ita, 0);
  EXPECT_LT(ita, 90);
  // A measured table that does not reach 400–700 nm gives no ITA°, and the order is then NaN.
  const SpectralTable narrow = parse_spectral_table("wavelength_nm,a\n450,0.3\n700,0.5\n", "narrow.csv");
  EXPECT_TRUE(std::isnan(measured_ita_degrees(narrow, "a")));
  const SpectralTable wide = parse_spectral_table("wavelength_nm,a\n380,0.5\n800,0.5\n", "wide.csv");
  EXPECT_NEAR(measured_ita_degrees(wide, "a"), 90, 1e-6);
}

TEST(SkinFit, BoundedGainIsTheFreeGainClamped) {
  // Spectra made at gain 1.2: a free gain recovers 1.2 with no residual; the range 1:1 holds the gain at 1
  // and leaves a residual; 0.9:1.1 stops at its upper bound.
  const SkinParameters structure = skin_preset("default");
  const SpectralTable spectra = model_spectra(structure, {{0.05, 0.02, 1.2}}, WavelengthGrid(440, 700, 5));
  const SkinFitResult free = fit_skin_spectra(spectra, structure, SkinFitOptions{});
  EXPECT_NEAR(free.spectra[0].gain, 1.2, 1e-3);
  EXPECT_LT(free.spectra[0].rms, 1e-5);
  SkinFitOptions fixed;
  fixed.gain_min = fixed.gain_max = 1;
  const SkinFitResult one = fit_skin_spectra(spectra, structure, fixed);
  EXPECT_EQ(one.spectra[0].gain, 1.0);
  EXPECT_GT(one.spectra[0].rms, 1e-4);
  SkinFitOptions band;
  band.gain_min = 0.9, band.gain_max = 1.1;
  EXPECT_EQ(fit_skin_spectra(spectra, structure, band).spectra[0].gain, 1.1);
  SkinFitOptions bad;
  bad.gain_min = 2, bad.gain_max = 1;
  EXPECT_NE(error_message([&] { fit_skin_spectra(spectra, structure, bad); }).find("--gain-range"),
            std::string::npos);
}

TEST(SkinFit, DefaultPresetMeetsTheTargetsOnMeasuredSkin) {
  if (!std::filesystem::exists(kSkinSpectra)) GTEST_SKIP() << "no " << kSkinSpectra.string();
  const SpectralTable measured = read_measured_spectra(kSkinSpectra);
  ASSERT_EQ(measured.column_names.size(), 50u);
  const SkinFitResult fit = fit_skin_spectra(measured, skin_preset("default"), SkinFitOptions{});
  const SkinFitResult thesis = fit_skin_spectra(measured, skin_preset("thesis"), SkinFitOptions{});
  std::printf("KM default preset: median RMS %.5f, p90 %.5f; thesis preset: median %.5f, p90 %.5f\n",
              fit.median_rms, fit.p90_rms, thesis.median_rms, thesis.p90_rms);
  // Issue 12: KM with the default preset, 450–680 nm, gain removed.
  EXPECT_LE(fit.median_rms, 0.007);
  EXPECT_LE(fit.p90_rms, 0.012);
  EXPECT_LT(fit.median_rms, thesis.median_rms);
  // Physiological ranges, and melanin ordered like the skin's colour (ITA°: darker skin, more melanin).
  std::vector<double> melanin, ita, brightness;
  for (std::size_t s = 0; s < fit.spectra.size(); ++s) {
    EXPECT_GE(fit.spectra[s].melanin_fraction, 0.002) << fit.spectra[s].name;
    EXPECT_LE(fit.spectra[s].melanin_fraction, 0.5) << fit.spectra[s].name;
    EXPECT_GE(fit.spectra[s].blood_fraction, 0.001) << fit.spectra[s].name;
    EXPECT_LE(fit.spectra[s].blood_fraction, 0.1) << fit.spectra[s].name;
    // The NIST set spans light to dark skin (docs/skin_fit.md: 2° … 58°).
    EXPECT_GT(fit.spectra[s].ita_degrees, -30) << fit.spectra[s].name;
    EXPECT_LT(fit.spectra[s].ita_degrees, 70) << fit.spectra[s].name;
    melanin.push_back(fit.spectra[s].melanin_fraction);
    ita.push_back(fit.spectra[s].ita_degrees);
    brightness.push_back(measured.resampled(measured.column_names[s], WavelengthGrid(650, 650, 1))[0]);
  }
  // A second measure of lightness agrees in rank: ITA° against the reflectance at 650 nm (0.71 measured;
  // R(650) leaves out b*, the yellowness that ITA° weighs).
  EXPECT_GT(spearman_rank_correlation(ita, brightness), 0.6);
  // Issue 21: the default preset's melanin ranks like ITA° (−0.92 measured, docs/skin_fit.md).
  EXPECT_LT(fit.melanin_order_spearman, -0.85);
  EXPECT_DOUBLE_EQ(fit.melanin_order_spearman, spearman_rank_correlation(melanin, ita));
  // The dark end carries clearly more melanin: the ten lowest ITA° against the ten highest.
  std::vector<std::size_t> order(ita.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ita[a] < ita[b]; });
  double darkest = 0, brightest = 0;
  for (std::size_t k = 0; k < 10; ++k) {
    darkest += melanin[order[k]] / 10;
    brightest += melanin[order[order.size() - 1 - k]] / 10;
  }
  EXPECT_GT(darkest, 1.5 * brightest);
}

TEST(SkinFit, MonteCarloWithTheDefaultPresetMeetsItsTargetOnMeasuredSkin) {
  if (!std::filesystem::exists(kSkinSpectra)) GTEST_SKIP() << "no " << kSkinSpectra.string();
  // A lighter white Monte Carlo than the CLI's (1e4 photons per wavelength) to keep the test short;
  // docs/skin_fit.md has the full run (2e4 photons).
  SkinFitOptions options;
  options.model = SkinModel::kMonteCarlo;
  options.monte_carlo = {10000, 1, 0, nullptr};
  const SkinFitResult fit =
      fit_skin_spectra(read_measured_spectra(kSkinSpectra), skin_preset("default"), options);
  std::printf("MC default preset: median RMS %.5f, p90 %.5f\n", fit.median_rms, fit.p90_rms);
  EXPECT_LE(fit.median_rms, 0.010);  // issue 12
}

TEST(SkinFit, BadInputIsRejectedByName) {
  const auto table = [](const std::string& text) { return parse_spectral_table(text, "bad.csv"); };
  EXPECT_NE(error_message([&] { table("wavelength_nm,a\n450,0.3\n460,nan\n"); }).find("finite"),
            std::string::npos);
  EXPECT_NE(error_message([&] { table("wavelength_nm,a\n450,0.3\n440,0.3\n"); }).find("increase"),
            std::string::npos);
  const std::string above =
      error_message([&] { validate_measured_spectra(table("wavelength_nm,a\n450,0.3\n460,1.2\n")); });
  EXPECT_NE(above.find("[0, 1]"), std::string::npos) << above;
  EXPECT_NE(above.find("\"a\""), std::string::npos) << above;
  const std::string range = error_message([&] {
    fit_skin_spectra(table("wavelength_nm,a\n500,0.3\n700,0.4\n"), SkinParameters{}, SkinFitOptions{});
  });
  EXPECT_NE(range.find("does not cover the fit range 450"), std::string::npos) << range;
  const std::string free = error_message([] { parse_free_parameters("epidermis_thickness,melanin"); });
  EXPECT_NE(free.find("\"melanin\""), std::string::npos) << free;
  SkinFitOptions mc;
  mc.model = SkinModel::kMonteCarlo;
  mc.free = parse_free_parameters("scattering_scale");
  EXPECT_NE(error_message([&] {
              fit_skin_spectra(table("wavelength_nm,a\n400,0.3\n700,0.4\n"), SkinParameters{}, mc);
            }).find("km only"),
            std::string::npos);
}

TEST(SkinPresets, NamesFilesAndErrors) {
  const SkinParameters thesis = skin_preset("thesis");
  EXPECT_EQ(thesis.to_string(), SkinParameters{}.to_string());
  EXPECT_NE(error_message([] { skin_preset("studio"); }).find("thesis or default"), std::string::npos);
  EXPECT_FALSE(skin_preset_provenance("default").empty());
  // A parameter file round trip, and a fit output ({"parameters": {...}}) read as parameters.
  const std::filesystem::path folder = std::filesystem::temp_directory_path() / "perfuse_skin_presets_test";
  std::filesystem::create_directories(folder);
  SkinParameters studio = skin_preset("default");
  studio.epidermis_thickness_mm = 0.0875;
  studio.oxygen_saturation = 0.6;
  std::ofstream(folder / "studio.json") << skin_parameters_json(studio, "a test");
  EXPECT_EQ(skin_parameters_from((folder / "studio.json").string()).to_string(false),
            studio.to_string(false));
  std::ofstream(folder / "fit.json")
      << "{\"model\": \"km\", \"parameters\": {\"epidermis_thickness_mm\": 0.09}}";
  EXPECT_DOUBLE_EQ(read_skin_parameters(folder / "fit.json").epidermis_thickness_mm, 0.09);
  std::ofstream(folder / "unknown.json") << "{\"epidermis_mm\": 0.1}";
  EXPECT_NE(error_message([&] { read_skin_parameters(folder / "unknown.json"); }).find("\"epidermis_mm\""),
            std::string::npos);
  std::ofstream(folder / "range.json") << "{\"oxygen_saturation\": 1.5}";
  EXPECT_NE(error_message([&] { read_skin_parameters(folder / "range.json"); }).find("oxygen saturation"),
            std::string::npos);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace perfuse::spectral
