// Issue 23: the prior learned from measured cameras (perfuse/capture/camera_prior.h; docs/calibration.md,
// "A prior learned from measured cameras").
#include "perfuse/capture/camera_prior.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "calibration_fixture.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/spectral/light_spectrum.h"
#include "scratch_folder.h"

namespace perfuse::capture {
namespace {

using spectral::CameraResponse;
using spectral::WavelengthGrid;

using testing::curve_errors;
using testing::gaussian;

// Gaussian channels whose centres move with `shift` nm.
CameraResponse shifted_camera(const WavelengthGrid& grid, double shift) {
  CameraResponse camera;
  const double centres[3] = {600 + shift, 535 - shift / 2, 455 + shift / 3};
  for (int c = 0; c < 3; ++c) {
    camera.curves[c] = spectral::Spectrum(grid);
    for (int k = 0; k < grid.size(); ++k)
      camera.curves[c][k] = (1 + 0.01 * shift) * gaussian(grid.nm(k), centres[c], 25 + shift);
  }
  camera.origin = "shift " + std::to_string(shift);
  return camera;
}

TEST(CameraPrior, MeanAndVarianceOfTheTrainingCurves) {
  const WavelengthGrid grid;  // 400:700:10
  std::vector<CameraResponse> cameras;
  for (double shift : {-12.0, -5.0, 0.0, 4.0, 9.0})
    cameras.push_back(shifted_camera(grid, shift));
  const spectral::Spectrum light = spectral::light_spectrum("blackbody:3150", grid);
  const CameraPrior prior = camera_prior(cameras, light, 10);  // clipped to N - 1 = 4
  EXPECT_EQ(prior.cameras, 5);
  for (int c = 0; c < 3; ++c) {
    ASSERT_EQ(prior.components[c].size(), 4u);
    // Independently: the peak-normalised curves, their mean and total variance (the trace of the
    // covariance, which the N - 1 principal variances of N curves must sum to).
    std::vector<std::vector<double>> rows;
    for (const CameraResponse& camera : cameras) {
      std::vector<double> row(grid.size());
      double peak = 0;
      for (int k = 0; k < grid.size(); ++k)
        peak = std::max(peak, row[k] = camera.curves[c][k] * light[k]);
      for (double& v : row)
        v /= peak;
      rows.push_back(row);
    }
    double trace = 0;
    for (int k = 0; k < grid.size(); ++k) {
      double mean = 0;
      for (const auto& row : rows)
        mean += row[k] / rows.size();
      EXPECT_NEAR(prior.mean[c][k], mean, 1e-12) << "channel " << c << ", " << grid.nm(k) << " nm";
      for (const auto& row : rows)
        trace += std::pow(row[k] - mean, 2) / rows.size();
    }
    double variances = 0;
    for (double v : prior.variances[c])
      variances += v;
    EXPECT_NEAR(variances, trace, 1e-12 * trace + 1e-15) << "channel " << c;
    for (std::size_t a = 0; a < 4; ++a)
      for (std::size_t b = 0; b < 4; ++b) {
        double dot = 0;
        for (int k = 0; k < grid.size(); ++k)
          dot += prior.components[c][a][k] * prior.components[c][b][k];
        EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-10) << "channel " << c << ", components " << a << ", " << b;
      }
  }
}

// The leave-one-out representation error (CameraPrior::held_out_residuals): with k = N − 2 components the
// other N − 1 curves' mean and components span exactly those curves, so each residual is orthogonal to
// every other (peak-normalised) curve, and to its own reconstruction; curves from a one-parameter linear
// family (g₀ + s g₁, then scaled to unit peak) lie in a plane that the mean and one component span, so their
// residuals vanish.
TEST(CameraPrior, HeldOutResidualsAreWhatTheOtherCamerasCannotSpan) {
  const WavelengthGrid grid;
  const spectral::Spectrum light = spectral::light_spectrum("blackbody:3150", grid);
  std::vector<CameraResponse> cameras;
  for (double shift : {-12.0, -5.0, 0.0, 4.0, 9.0})
    cameras.push_back(shifted_camera(grid, shift));
  const CameraPrior prior = camera_prior(cameras, light, 10);
  const auto normalised = [&](const CameraResponse& camera, int c) {
    std::vector<double> row(grid.size());
    double peak = 0;
    for (int k = 0; k < grid.size(); ++k)
      peak = std::max(peak, row[k] = camera.curves[c][k] * light[k]);
    for (double& v : row)
      v /= peak;
    return row;
  };
  for (int c = 0; c < 3; ++c) {
    ASSERT_EQ(prior.held_out_residuals[c].size(), cameras.size());
    for (std::size_t i = 0; i < cameras.size(); ++i) {
      const std::vector<double>& residual = prior.held_out_residuals[c][i];
      const std::vector<double> own = normalised(cameras[i], c);
      double norm = 0, own_dot = 0;
      for (int k = 0; k < grid.size(); ++k)
        norm += residual[k] * residual[k], own_dot += residual[k] * (own[k] - residual[k]);
      EXPECT_GT(std::sqrt(norm), 1e-4) << "channel " << c << ", camera " << i;  // shifts are not a plane
      EXPECT_NEAR(own_dot, 0, 1e-12) << "channel " << c << ", camera " << i;
      for (std::size_t j = 0; j < cameras.size(); ++j) {
        if (j == i) continue;
        const std::vector<double> other = normalised(cameras[j], c);
        double dot = 0;
        for (int k = 0; k < grid.size(); ++k)
          dot += residual[k] * other[k];
        EXPECT_NEAR(dot, 0, 1e-10) << "channel " << c << ", camera " << i << " against " << j;
      }
    }
  }
  std::vector<CameraResponse> family;
  for (double s : {0.0, 0.2, 0.5, 0.7, 1.0}) {
    CameraResponse camera;
    for (int c = 0; c < 3; ++c) {
      camera.curves[c] = spectral::Spectrum(grid);
      for (int k = 0; k < grid.size(); ++k)
        camera.curves[c][k] =
            gaussian(grid.nm(k), 450 + 70 * c, 25) + s * gaussian(grid.nm(k), 480 + 70 * c, 30);
    }
    family.push_back(camera);
  }
  const CameraPrior plane = camera_prior(family, light, 1);
  for (int c = 0; c < 3; ++c)
    for (const std::vector<double>& residual : plane.held_out_residuals[c])
      for (double v : residual)
        EXPECT_NEAR(v, 0, 1e-12) << "channel " << c;
}

TEST(CameraPrior, FolderLeavesOutByPrefixAndRefusesTooFew) {
  const testing::ScratchFolder folder;
  const WavelengthGrid grid;
  for (const char* name : {"Alpha_1.csv", "Alpha_2.csv", "Beta_1.csv"}) {
    std::ofstream file(folder.path() / name);
    file << "wavelength_nm,R,G,B\n";
    for (int nm = 380; nm <= 780; nm += 5)
      file << nm << "," << gaussian(nm, 600, 30) << "," << gaussian(nm, 530, 30) << ","
           << gaussian(nm, 450, 30) << "\n";
  }
  std::ofstream(folder.path() / "INDEX.csv") << "file,maker\nAlpha_1.csv,Alpha\n";  // not a camera: skipped
  EXPECT_EQ(read_prior_cameras(folder.path().string(), grid).size(), 3u);
  try {
    read_prior_cameras(folder.path().string(), grid, split_prefixes("Beta_,"));
    FAIL() << "two cameras accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(folder.path().string()), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("Beta_"), std::string::npos) << error.what();
  }
  EXPECT_EQ(split_prefixes("Sony_,,Canon_EOS_5D"), (std::vector<std::string>{"Sony_", "Canon_EOS_5D"}));
  EXPECT_TRUE(split_prefixes("").empty());
}

// The camera by name (a std::string, so the test's name shows it, not a pointer) and the JPEG quality (0:
// 8-bit PNG).
class MeasuredCameraDegraded : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

// Issue 23's targets (8 bit ≤ 7 %, JPEG q80 ≤ 8 % RMS of the peak per channel) on the two measured cameras
// the smoothness prior misses them on (today 7.5 / 8.8 % and 7.7 / 12.3 %, the red), with the prior learned
// from the other measured cameras, every camera of the same brand left out; the truth is the camera's own
// curves × A. Skipped without ../shared/data.
TEST_P(MeasuredCameraDegraded, WithinTheTargetsWithALearnedPrior) {
  const auto [name, quality] = GetParam();
  const std::filesystem::path folder = testing::measured_cameras_folder();
  const std::filesystem::path file = folder / (std::string(name) + "_380_780_5.csv");
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "skipped: camera curves " << file << " are absent";
  const testing::ScratchFolder scratch;
  const WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  const spectral::Spectrum light = spectral::light_spectrum("A", grid);
  const CameraResponse truth = testing::camera_under(file, "A", grid);
  const ChartSamples samples = testing::degraded_chart_samples(chart, truth, 8, quality, scratch.path());
  CalibrationOptions options;
  options.grid = grid;
  options.free_ends = parse_free_ends("R:long,B:short");
  const std::string brand = std::string(name).substr(0, std::string(name).find('_') + 1);
  options.prior = camera_prior(read_prior_cameras(folder.string(), grid, {brand}), light);
  const CalibrationResult result = calibrate_camera(chart, samples, options);
  const auto errors = curve_errors(truth, result.response);
  const double target = quality > 0 ? 0.08 : 0.07;
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(errors[c], target) << name << (quality > 0 ? ", JPEG q" + std::to_string(quality) : ", 8 bit")
                                 << ", channel " << c << ", learned prior "
                                 << result.sigma_choice[c].learned_prior;
}

INSTANTIATE_TEST_SUITE_P(SonyAndPanasonic, MeasuredCameraDegraded,
                         ::testing::Combine(::testing::Values(std::string("Sony_ILCE-7M3"),
                                                              std::string("Panasonic_DC-GX9")),
                                            ::testing::Values(0, 80)));

// The analytic camera × 3150 K on the ColorChecker 24, photographed at `bits` (0: 16 bit), with the options
// of the tests below (the smoothness prior alone) and the prior from every measured camera in `folder`.
struct AnalyticPriorCase {
  WavelengthGrid grid;
  Chart chart;
  CameraResponse truth;
  ChartSamples samples;
  CameraPrior prior;
  CalibrationOptions options;
};

AnalyticPriorCase analytic_prior_case(const std::filesystem::path& folder, int bits,
                                      const std::filesystem::path& scratch) {
  AnalyticPriorCase analytic;
  analytic.chart = read_chart("colorchecker24", analytic.grid);
  analytic.truth = testing::camera_under(testing::analytic_camera_file(), "blackbody:3150", analytic.grid);
  analytic.samples = testing::degraded_chart_samples(analytic.chart, analytic.truth, bits, 0, scratch);
  analytic.prior = camera_prior(read_prior_cameras(folder.string(), analytic.grid),
                                spectral::light_spectrum("blackbody:3150", analytic.grid));
  analytic.options.grid = analytic.grid;
  analytic.options.free_ends = parse_free_ends("R:long,B:short");
  return analytic;
}

// "Ideal unchanged": on a camera unlike the measured ones (the analytic camera's dual-peaked red and narrow
// blue, 16 bit, 3150 K) the evidence keeps the smoothness prior in every channel, so the curves are the
// smoothness prior's exactly. Skipped without ../shared/data.
TEST(CameraPrior, AnalyticCameraKeepsTheSmoothnessPriorWhenIdeal) {
  const std::filesystem::path folder = testing::measured_cameras_folder();
  if (!std::filesystem::exists(folder)) GTEST_SKIP() << "skipped: camera curves " << folder << " are absent";
  const testing::ScratchFolder scratch;
  AnalyticPriorCase analytic = analytic_prior_case(folder, 0, scratch.path());
  auto& [grid, chart, truth, samples, prior, options] = analytic;
  const CalibrationResult smooth = calibrate_camera(chart, samples, options);
  options.prior = prior;
  const CalibrationResult learned = calibrate_camera(chart, samples, options);
  for (int c = 0; c < 3; ++c) {
    EXPECT_FALSE(learned.sigma_choice[c].learned_prior)
        << "channel " << c << ", margin " << learned.sigma_choice[c].prior_evidence_margin;
    EXPECT_LT(learned.sigma_choice[c].prior_evidence_margin, 0) << "channel " << c;
    for (int k = 0; k < grid.size(); ++k)
      EXPECT_DOUBLE_EQ(learned.response.curves[c][k], smooth.response.curves[c][k]) << "channel " << c;
  }
  const auto errors = curve_errors(truth, learned.response);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(errors[c], 0.01) << "channel " << c;  // docs/calibration.md: 0.8 / 0.5 / 0.4 %
}

// The misfit check: on the analytic camera's 8-bit photo the evidence prefers the learned prior in blue
// (the rounding hides how badly it fits), but its χ² per patch is several times the smoothness curve's, so
// the channel keeps the smoothness prior and its curve equals the calibration's without the prior (measured
// in the replay: χ² 10.5 against 1.1, 8.0 with the prior's representation error added; the check off,
// blue's error grows). Skipped without ../shared/data.
TEST(CameraPrior, MisfitCheckKeepsTheSmoothnessPriorForAnUnlikeCamera) {
  const std::filesystem::path folder = testing::measured_cameras_folder();
  if (!std::filesystem::exists(folder)) GTEST_SKIP() << "skipped: camera curves " << folder << " are absent";
  const testing::ScratchFolder scratch;
  AnalyticPriorCase analytic = analytic_prior_case(folder, 8, scratch.path());
  auto& [grid, chart, truth, samples, prior, options] = analytic;
  const CalibrationResult smooth = calibrate_camera(chart, samples, options);
  options.prior = prior;
  const CalibrationResult checked = calibrate_camera(chart, samples, options);
  const SigmaChoice& blue = checked.sigma_choice[2];
  EXPECT_GT(blue.prior_evidence_margin, 0);
  EXPECT_TRUE(blue.prior_misfit);
  EXPECT_FALSE(blue.learned_prior);
  EXPECT_GT(blue.prior_chi_squared, options.prior_chi_squared_ratio * blue.chi_squared[blue.chosen]);
  for (int c : {0, 2}) {  // red: the evidence keeps it; green fits either way (χ² 1.9 against 1.8) and may go
    EXPECT_FALSE(checked.sigma_choice[c].learned_prior) << "channel " << c;
    for (int k = 0; k < grid.size(); ++k)
      EXPECT_DOUBLE_EQ(checked.response.curves[c][k], smooth.response.curves[c][k]) << "channel " << c;
  }
  options.prior_chi_squared_limit = std::numeric_limits<double>::infinity();  // the check off
  const CalibrationResult unchecked = calibrate_camera(chart, samples, options);
  EXPECT_TRUE(unchecked.sigma_choice[2].learned_prior);
  EXPECT_GT(curve_errors(truth, unchecked.response)[2], curve_errors(truth, smooth.response)[2]);
}

}  // namespace
}  // namespace perfuse::capture

namespace perfuse::capture {
namespace {

// The misfit check scaled to the prior's representation error (docs/calibration.md, "The misfit check
// scaled to the prior's representation error"): the Nikon D850 and the Canon EOS 5D Mark III under the NIST
// 4-LED light, 16-bit photos, their brand left out of the prior. The learned curves miss the clean patches
// by more than their 0.1 % floor (χ² 3.7 / 12.7 without the representation error) but by less than the
// prior represents the cameras it was not built from, so every channel takes the learned prior and every
// curve is within 3 % of its peak (measured 1.75 % / 2.54 %, the figures without any check); with the
// uncertainties alone a channel of each goes back to the smoothness prior and is worse than 5 % (6.1 /
// 10.4 %). Skipped without ../shared/data.
TEST(CameraPrior, LedPhotosKeepTheLearnedPriorWithTheRepresentationError) {
  const std::filesystem::path folder = testing::measured_cameras_folder();
  const std::string led = (std::filesystem::path(PERFUSE_SHARED_DATA_DIR) /
                           "spectra/light_sources_incandescent_led_nist_380-780nm_5nm.csv")
                              .string();
  if (!std::filesystem::exists(folder) || !std::filesystem::exists(led))
    GTEST_SKIP() << "skipped: " << folder << " or " << led << " is absent";
  const testing::ScratchFolder scratch;
  const WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  const std::string light = led + ":4-LED Yellow";
  for (const std::string name : {"Nikon_D850", "Canon_EOS_5D_Mark_III"}) {
    const CameraResponse truth = testing::camera_under(folder / (name + "_380_780_5.csv"), light, grid);
    const ChartSamples samples = testing::degraded_chart_samples(chart, truth, 0, 0, scratch.path());
    CalibrationOptions options;
    options.grid = grid;
    options.free_ends = parse_free_ends("R:long,B:short");
    options.prior =
        camera_prior(read_prior_cameras(folder.string(), grid, {name.substr(0, name.find('_') + 1)}),
                     spectral::light_spectrum(light, grid));
    const CalibrationResult scaled = calibrate_camera(chart, samples, options);
    const auto errors = curve_errors(truth, scaled.response);
    for (int c = 0; c < 3; ++c) {
      const SigmaChoice& choice = scaled.sigma_choice[c];
      EXPECT_TRUE(choice.learned_prior)
          << name << ", channel " << c << ", chi2 " << choice.prior_chi_squared_represented;
      EXPECT_LT(choice.prior_chi_squared_represented, choice.prior_chi_squared) << name << ", channel " << c;
      EXPECT_LT(errors[c], 0.03) << name << ", channel " << c;
    }
    options.prior_representation_error = false;
    const CalibrationResult unscaled = calibrate_camera(chart, samples, options);
    const auto unscaled_errors = curve_errors(truth, unscaled.response);
    bool misfit = false;
    double worst = 0;
    for (int c = 0; c < 3; ++c)
      misfit |= unscaled.sigma_choice[c].prior_misfit, worst = std::max(worst, unscaled_errors[c]);
    EXPECT_TRUE(misfit) << name;
    EXPECT_GT(worst, 0.05) << name;
  }
}

}  // namespace
}  // namespace perfuse::capture
