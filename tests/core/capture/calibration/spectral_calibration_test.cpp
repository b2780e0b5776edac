// The Finlayson–Hubel solver through the whole path a technician takes: simulate a chart photo
// (16-bit TIFF) → sample the patches from four points → calibrate, and compare the recovered curves with
// the true camera × light curves (green peak matched, as the thesis scales them).
#include "perfuse/capture/spectral_calibration.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "calibration_fixture.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/curve_plot.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"

namespace perfuse::capture {
namespace {

using spectral::CameraResponse;
using spectral::Spectrum;
using spectral::WavelengthGrid;

CameraResponse gaussian_camera(const WavelengthGrid& grid) {
  CameraResponse camera;
  const double centre[3] = {600, 540, 460}, width[3] = {30, 32, 25};
  for (int c = 0; c < 3; ++c) {
    camera.curves[c] = Spectrum(grid);
    for (int k = 0; k < grid.size(); ++k)
      camera.curves[c][k] = std::exp(-0.5 * std::pow((grid.nm(k) - centre[c]) / width[c], 2));
  }
  return camera;
}

using testing::curve_errors;

// The ColorChecker 24 on the default grid and gaussian_camera × CIE A: the set-up most tests here share.
struct GaussianChart {
  WavelengthGrid grid;
  Chart chart;
  CameraResponse filters;
};

GaussianChart gaussian_chart_under_a() {
  const WavelengthGrid grid;
  return {grid, read_chart("colorchecker24", grid),
          spectral::combined_with_light(gaussian_camera(grid), spectral::light_spectrum("A", grid))};
}

std::filesystem::path temporary_file(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("perfuse_calibration_test_" + name);
}

// simulate → write 16-bit TIFF → read → sample → calibrate.
CalibrationResult calibrate_through_photo(const Chart& chart, const CameraResponse& filters,
                                          const ChartPhotoOptions& photo_options,
                                          const CalibrationOptions& options,
                                          ChartSamples* samples_out = nullptr) {
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  const std::filesystem::path tiff = temporary_file("chart.tif");
  image::write_map(photo.image, tiff);
  const image::Map read = image::read_map(tiff);
  std::filesystem::remove(tiff);
  ChartSamples samples = sample_chart(read, chart, photo.corner_centres);
  if (samples_out) *samples_out = samples;
  return calibrate_camera(chart, samples, options);
}

TEST(SpectralCalibration, RecoversAnAnalyticCameraUnderCieA) {
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  CalibrationOptions options;
  options.grid = grid;
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0;
  const CalibrationResult result = calibrate_through_photo(chart, filters, photo_options, options);
  const auto errors = curve_errors(filters, result.response);
  EXPECT_TRUE(result.sigma_cross_validated);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LT(errors[c], 0.05) << "channel " << c << " sigma " << result.sigma[c];
    EXPECT_LT(result.residual_rms[c], 0.05) << "channel " << c;
  }
}

TEST(SpectralCalibration, IlluminationCorrectionUsesTheNeutralPatches) {
  // The recovered irradiance at the neutral patches is the simulated one (up to a common scale).
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0.3;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  const ChartSamples samples = sample_chart(photo.image, chart, photo.corner_centres);
  CalibrationOptions options;
  options.grid = grid;
  options.sigma = 0.01;
  options.illumination_model = IlluminationModel::kSpring;
  options.gamma = 1.0;  // linear asserted: this checks the irradiance alone
  const CalibrationResult result = calibrate_camera(chart, samples, options);
  EXPECT_EQ(result.illumination_model, IlluminationModel::kSpring);
  // The neutral row (where the irradiance is measured) matches the truth up to one scale; the rows above
  // are spring-interpolated, which smooths a falloff along the row (docs/calibration.md).
  double truth_mean = 0, recovered_mean = 0;
  for (int p : chart.neutral_patches) {
    truth_mean += photo.irradiance[p] / chart.neutral_patches.size();
    recovered_mean += result.irradiance[p] / chart.neutral_patches.size();
  }
  for (int p : chart.neutral_patches)
    EXPECT_NEAR(result.irradiance[p] / recovered_mean, photo.irradiance[p] / truth_mean, 5e-3) << p;
  // Without the correction the same photo fits worse.
  options.correct_illumination = false;
  const CalibrationResult uncorrected = calibrate_camera(chart, samples, options);
  EXPECT_GT(uncorrected.residual_rms[1], result.residual_rms[1]);
}

// Relative irradiance errors over every patch, both normalised to mean 1 over the neutral patches.
std::vector<double> irradiance_errors(const Chart& chart, const std::vector<double>& truth,
                                      const std::vector<double>& recovered) {
  double truth_mean = 0, recovered_mean = 0;
  for (int p : chart.neutral_patches) {
    truth_mean += truth[p] / chart.neutral_patches.size();
    recovered_mean += recovered[p] / chart.neutral_patches.size();
  }
  std::vector<double> errors;
  for (int p = 0; p < chart.patch_count(); ++p)
    errors.push_back(recovered[p] / recovered_mean - truth[p] / truth_mean);
  return errors;
}

TEST(SpectralCalibration, SelfCalibratedIrradianceRecoversAFalloffInBothDirections) {
  // The ColorChecker 24's neutral patches are all in the bottom row: spring interpolation cannot see a
  // vertical falloff, the self-calibrated quadratic surface (auto for this chart) can.
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0.1;
  photo_options.illumination_falloff_vertical = 0.1;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  const ChartSamples samples = sample_chart(photo.image, chart, photo.corner_centres);
  CalibrationOptions options;
  options.grid = grid;
  options.free_ends = {{{false, true}, {false, false}, {true, false}}};
  options.sigma = 0.01;  // fixed: cross-validated σ on 24 patches is noisy (docs/calibration.md)
  options.gamma = 1.0;   // linear asserted: this checks the irradiance alone
  const CalibrationResult surface = calibrate_camera(chart, samples, options);
  EXPECT_EQ(surface.illumination_model, IlluminationModel::kSurface);
  ASSERT_EQ(surface.irradiance_surface.size(), 6u);
  double worst_surface = 0;
  for (double e : irradiance_errors(chart, photo.irradiance, surface.irradiance))
    worst_surface = std::max(worst_surface, std::abs(e));
  EXPECT_LT(worst_surface, 5e-3);
  // The surface evaluated at a patch centre is that patch's irradiance.
  EXPECT_NEAR(irradiance_at(surface, chart.rows, chart.columns, 2.5, 1.5), surface.irradiance[8], 1e-12);
  options.illumination_model = IlluminationModel::kSpring;
  const CalibrationResult spring = calibrate_camera(chart, samples, options);
  double worst_spring = 0;
  for (double e : irradiance_errors(chart, photo.irradiance, spring.irradiance))
    worst_spring = std::max(worst_spring, std::abs(e));
  EXPECT_GT(worst_spring, 3 * worst_surface) << worst_spring << " " << worst_surface;
  const auto surface_errors = curve_errors(filters, surface.response);
  const auto spring_errors = curve_errors(filters, spring.response);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(surface_errors[c], 0.05) << "channel " << c << " spring " << spring_errors[c];
}

TEST(SpectralCalibration, EstimatesAKnownGammaFromTheNeutralPatches) {
  // A photo encoded as v^(1/γ) per pixel (Eq 3.11) under a falloff: the estimate recovers γ, and the curves
  // solved from the linearised samples match the ones from the linear photo.
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0.1;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  CalibrationOptions options;
  options.grid = grid;
  options.sigma = 0.01;
  options.free_ends = {{{false, true}, {false, false}, {true, false}}};
  options.gamma.reset();  // estimate it
  for (double gamma : {1.0, 1.8, 2.2, 2.6}) {
    image::Map encoded = photo.image;
    for (int y = 0; y < encoded.height(); ++y)
      for (int x = 0; x < encoded.width(); ++x)
        for (int c = 0; c < 3; ++c)
          encoded.at(x, y, c) = static_cast<float>(std::pow(encoded.at(x, y, c), 1 / gamma));
    const ChartSamples samples = sample_chart(encoded, chart, photo.corner_centres);
    const GammaEstimate first = estimate_gamma(chart, samples);  // plain mean reflectances, no irradiance
    const CalibrationResult result = calibrate_camera(chart, samples, options);
    EXPECT_TRUE(result.gamma_estimated);
    EXPECT_NEAR(result.gamma, gamma, 0.005 * gamma) << "first estimate " << first.gamma;
    const auto errors = curve_errors(filters, result.response);
    for (int c = 0; c < 3; ++c)
      EXPECT_LT(errors[c], 0.05) << "gamma " << gamma << " channel " << c;
    // Given, the same γ gives the same result as the estimate to within its error.
    CalibrationOptions given = options;
    given.gamma = gamma;
    const CalibrationResult told = calibrate_camera(chart, samples, given);
    EXPECT_FALSE(told.gamma_estimated);
    EXPECT_DOUBLE_EQ(told.gamma, gamma);
  }
  // Too few neutral patches: a clear error that suggests --gamma.
  Chart no_neutral = chart;
  no_neutral.neutral_patches = {18};
  try {
    estimate_gamma(no_neutral, sample_chart(photo.image, chart, photo.corner_centres));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--gamma"), std::string::npos) << e.what();
  }
}

TEST(CurvePlot, ChartFieldMapsLowToDarkAndHighToBright) {
  // A 2 x 3 field rising patch by patch: the false colour runs from viridis' dark purple to its yellow, the
  // patch centres sit at left + (column + ½) · cell, top + (row + ½) · cell (60, 40 and 80 px).
  const std::vector<double> values = {0.90, 0.92, 0.94, 0.96, 0.98, 1.00};
  auto field = [&](double x, double y) {
    return values[std::min(1, static_cast<int>(y)) * 3 + std::min(2, static_cast<int>(x))];
  };
  const image::Map map = plot_chart_field(2, 3, field, values, {}, "TEST");
  ASSERT_GT(map.width(), 60 + 3 * 80);
  ASSERT_GT(map.height(), 40 + 2 * 80);
  auto brightness = [&](int column, int row) {
    const int x = 60 + column * 80 + 12, y = 40 + row * 80 + 12;  // inside the patch, off its label
    return map.at(x, y, 0) + map.at(x, y, 1) + map.at(x, y, 2);
  };
  EXPECT_LT(brightness(0, 0), brightness(2, 0));
  EXPECT_LT(brightness(2, 0), brightness(2, 1));
  EXPECT_NEAR(map.at(60 + 12, 40 + 12, 0), 0.267, 0.02);                // viridis at 0
  EXPECT_NEAR(map.at(60 + 2 * 80 + 12, 40 + 80 + 12, 1), 0.906, 0.02);  // viridis at 1
  EXPECT_THROW(plot_chart_field(2, 3, field, {1.0, 2.0}, {}, "TEST"), Error);
}

TEST(SpectralCalibration, IlluminationModelNames) {
  EXPECT_EQ(parse_illumination_model("surface", "--m"), IlluminationModel::kSurface);
  EXPECT_STREQ(illumination_model_name(parse_illumination_model("spring", "--m")), "spring");
  try {
    parse_illumination_model("flat", "--illumination-model");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--illumination-model"), std::string::npos) << e.what();
  }
}

class RealCameraCalibration : public ::testing::TestWithParam<const char*> {};

TEST_P(RealCameraCalibration, RecoversTheMeasuredCurvesUnderCieA) {
  const std::filesystem::path file =
      std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "cameras/ampas" / GetParam();
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "skipped: camera curves " << file << " are absent";
  const WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  const CameraResponse filters = spectral::combined_with_light(spectral::read_camera_response(file, grid),
                                                               spectral::light_spectrum("A", grid));
  CalibrationOptions options;
  options.grid = grid;
  options.free_ends = {
      {{false, true}, {false, false}, {true, false}}};  // red at 700, blue at 400 do not vanish
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0;  // even light: the correction must then change nothing
  const CalibrationResult result = calibrate_through_photo(chart, filters, photo_options, options);
  const auto errors = curve_errors(filters, result.response);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(errors[c], 0.05) << GetParam() << " channel " << c;
}

INSTANTIATE_TEST_SUITE_P(Ampas, RealCameraCalibration,
                         ::testing::Values("Nikon_D850_380_780_5.csv", "Canon_EOS_5D_Mark_III_380_780_5.csv",
                                           "Sony_ILCE-7M3_380_780_5.csv"));

TEST(SpectralCalibration, SaturatedPatchesAreExcludedWithAWarning) {
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions photo_options;
  photo_options.exposure = 1.4;  // the white patch clips
  CalibrationOptions options;
  options.grid = grid;
  options.sigma = 0.01;
  ChartSamples samples;
  const CalibrationResult result = calibrate_through_photo(chart, filters, photo_options, options, &samples);
  EXPECT_GT(samples.patches[18].saturated_pixels, 0);
  EXPECT_EQ(std::count(result.used_patches.begin(), result.used_patches.end(), 18), 0);
  bool warned = false;
  for (const auto& warning : result.warnings)
    warned = warned || warning.find("patch 19") != std::string::npos;
  EXPECT_TRUE(warned);
  for (const auto& patch : samples.patches)
    if (patch.saturated_pixels == 0)
      EXPECT_LT(*std::max_element(patch.rgb.begin(), patch.rgb.end()), samples.saturation_level);
}

TEST(SpectralCalibration, TooFewPatchesForTheResolutionSaysSo) {
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  const ChartPhoto photo = simulate_chart_photo(chart, filters);
  const ChartSamples samples = sample_chart(photo.image, chart, photo.corner_centres);
  CalibrationOptions options;
  options.grid = grid;
  options.sigma = 0.0;
  try {
    calibrate_camera(chart, samples, options);
    FAIL() << "expected an error: 24 patches (rank < 31) cannot give 31 wavelengths without smoothness";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sigma"), std::string::npos) << e.what();
  }
  // A chart on another grid than the calibration's is refused, naming both.
  options.grid = WavelengthGrid(400, 700, 5);
  EXPECT_THROW(calibrate_camera(chart, samples, options), Error);
}

TEST(SpectralCalibration, ResampledChartIsReported) {
  // The ColorChecker at 20 nm, read onto 400:700:10, is resampled and the calibration says so.
  const WavelengthGrid grid;
  const Chart reference = read_chart("colorchecker24", grid);
  std::string text = "# rows: 4\n# columns: 6\n# neutral: 19,20,21,22,23,24\nwavelength_nm";
  for (int p = 0; p < 24; ++p)
    text += ",p" + std::to_string(p + 1);
  for (int k = 0; k < grid.size(); k += 2) {
    text += "\n" + std::to_string(int(grid.nm(k)));
    for (int p = 0; p < 24; ++p)
      text += "," + std::to_string(reference.reflectances[p][k]);
  }
  const Chart chart = parse_chart_csv(text + "\n", "chart20nm.csv", grid);
  ASSERT_FALSE(chart.resampling_note.empty());
  EXPECT_TRUE(read_chart("colorchecker24", grid).resampling_note.empty());  // 5 nm onto 10 nm: exact
  const CameraResponse filters =
      spectral::combined_with_light(gaussian_camera(grid), spectral::light_spectrum("A", grid));
  const ChartPhoto photo = simulate_chart_photo(chart, filters);
  CalibrationOptions options;
  options.grid = grid;
  options.sigma = 0.01;
  const CalibrationResult result =
      calibrate_camera(chart, sample_chart(photo.image, chart, photo.corner_centres), options);
  ASSERT_FALSE(result.warnings.empty());
  EXPECT_NE(result.warnings.front().find("chart20nm.csv"), std::string::npos) << result.warnings.front();
}

TEST(ChartSampling, PointsOutsideOrOutOfOrderAreErrors) {
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  const ChartPhoto photo = simulate_chart_photo(chart, filters);
  std::array<Point2, 4> outside = photo.corner_centres;
  outside[1].x = photo.image.width() + 3;
  EXPECT_THROW(sample_chart(photo.image, chart, outside), Error);
  std::array<Point2, 4> swapped = photo.corner_centres;
  std::swap(swapped[1], swapped[2]);
  try {
    sample_chart(photo.image, chart, swapped);
    FAIL() << "expected an error for points out of order";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("order"), std::string::npos) << e.what();
  }
  std::array<Point2, 4> reversed = {photo.corner_centres[1], photo.corner_centres[0], photo.corner_centres[3],
                                    photo.corner_centres[2]};
  EXPECT_THROW(sample_chart(photo.image, chart, reversed), Error);
}

TEST(ChartSampling, PatchCentresAndMeansAreTheSimulatedOnes) {
  // Noise-free, no falloff: every sampled mean is the patch's Eq 3.6 value times the exposure scale.
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  const ChartSamples samples = sample_chart(photo.image, chart, photo.corner_centres);
  double brightest = 0;
  for (const auto& r : chart.reflectances)
    for (double v : spectral::camera_rgb(r, filters))
      brightest = std::max(brightest, v);
  for (int p = 0; p < chart.patch_count(); ++p) {
    const auto expected = spectral::camera_rgb(chart.reflectances[p], filters);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(samples.patches[p].rgb[c], photo_options.exposure * expected[c] / brightest, 1.0 / 65535)
          << p;
    EXPECT_GT(samples.patches[p].pixels, 50);
  }
  // A JSON round trip keeps every number.
  const ChartSamples again = parse_samples_json(samples_json(samples), "samples.json");
  ASSERT_EQ(again.patches.size(), samples.patches.size());
  EXPECT_EQ(again.patches[7].rgb, samples.patches[7].rgb);
  EXPECT_EQ(again.points[2].x, samples.points[2].x);
}

TEST(ChartSimulation, BayerMosaicNoiseAndSnr) {
  // Without noise, the demosaiced patch interiors are the RGB render's (flat patches demosaic exactly).
  const auto [grid, chart, filters] = gaussian_chart_under_a();
  ChartPhotoOptions rgb_options;
  rgb_options.illumination_falloff = 0;
  ChartPhotoOptions bayer_options = rgb_options;
  bayer_options.bayer = true;
  const ChartPhoto rgb = simulate_chart_photo(chart, filters, rgb_options);
  const ChartPhoto bayer = simulate_chart_photo(chart, filters, bayer_options);
  const ChartSamples rgb_samples = sample_chart(rgb.image, chart, rgb.corner_centres);
  const ChartSamples bayer_samples = sample_chart(bayer.image, chart, bayer.corner_centres);
  for (int p = 0; p < chart.patch_count(); ++p)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(bayer_samples.patches[p].rgb[c], rgb_samples.patches[p].rgb[c], 1e-6);
  // Thermal noise only: SNR = 20 log10(mean signal / σt), the mean taken from the noise-free mosaic.
  bayer_options.noise_thermal = 0.01;
  const ChartPhoto noisy = simulate_chart_photo(chart, filters, bayer_options);
  double sum = 0;
  for (int y = 0; y < bayer.image.height(); ++y)
    for (int x = 0; x < bayer.image.width(); ++x)
      sum += bayer.image.at(x, y, (y % 2 == 0) ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2));
  const double mean = sum / bayer.image.pixel_count();
  EXPECT_NEAR(noisy.snr_db, 20 * std::log10(mean / 0.01), 0.1);
  EXPECT_TRUE(std::isinf(bayer.snr_db));
}

TEST(CurvePlot, DrawsEveryCurveInItsColour) {
  const WavelengthGrid grid;
  const CameraResponse camera = gaussian_camera(grid);
  std::vector<PlotSeries> series;
  const std::array<std::array<float, 3>, 3> colours = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (int c = 0; c < 3; ++c)
    series.push_back({camera.curves[c], "CURVE", colours[c], c == 1});
  const image::Map plot = plot_curves(series, "TEST");
  EXPECT_EQ(plot.width(), 720);
  EXPECT_EQ(plot.height(), 420);
  for (int c = 0; c < 3; ++c) {
    int count = 0;
    for (int y = 0; y < plot.height(); ++y)
      for (int x = 0; x < plot.width(); ++x)
        count += plot.at(x, y, 0) == colours[c][0] && plot.at(x, y, 1) == colours[c][1] &&
                 plot.at(x, y, 2) == colours[c][2];
    EXPECT_GT(count, 200) << c;  // the curve (≥ 2 px thick over its width) and its legend line
  }
  series[1].curve = Spectrum(WavelengthGrid(400, 700, 5));
  EXPECT_THROW(plot_curves(series, "TEST"), Error);
}

// Regression from tests/fuzz/camera_json_fuzz (issue 26): a camera.json whose curves are named r, g, b let
// nlohmann::json's out_of_range escape read_camera uncaught. Now an Error naming the file and what it needs.
TEST(ReadCamera, MalformedCurvesNameTheFile) {
  const auto path =
      std::filesystem::temp_directory_path() / ("perfuse_camera_" + std::to_string(::getpid()) + ".json");
  for (const std::string& curves : {std::string(R"({"r": [1, 1], "g": [1, 1], "b": [1, 1]})"),
                                    std::string(R"({"R": [1, 1], "G": "x", "B": [1, 1]})")}) {
    std::ofstream(path) << R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700], "curves": )"
                        << curves << "}";
    try {
      read_camera(path.string(), WavelengthGrid());
      ADD_FAILURE() << curves << ": no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_NE(
          std::string(e.what()).find(path.string() + R"(: expected "wavelengths_nm" and "curves" {R, G, B})"),
          std::string::npos)
          << e.what();
    }
  }
  // A document that is not an object (a number) let nlohmann's type_error escape too, and so did a
  // "format" that is not a string (found by the 10-minute run of camera_json_fuzz).
  for (const char* document : {"7", R"({"format": {"R": [0.1]}, "wavelengths_nm": [400], "curves": {}})",
                               R"({"format": 1, "wavelengths_nm": [400], "curves": {}})"}) {
    std::ofstream(path) << document;
    try {
      read_camera(path.string(), WavelengthGrid());
      ADD_FAILURE() << document << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("expected a camera.json written by 'perfuse calibrate'"),
                std::string::npos)
          << e.what();
    }
  }
  std::ofstream(path) << R"({"format": "perfuse camera 1", "wavelengths_nm": [400, 700], "curves": )"
                      << R"({"R": [1, 1], "G": [0.5, 0.5], "B": [0.25, 0.25]}})";
  EXPECT_NEAR(read_camera(path.string(), WavelengthGrid()).curves[1].values()[3], 0.5, 1e-12);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace perfuse::capture
