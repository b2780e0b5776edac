// Set-up shared by the calibration tests (tests/core/capture/calibration/*_test.cpp): the curve error of
// docs/calibration.md (RMS of the true peak, green peaks matched), the analytic camera and the measured
// cameras' folder, and a simulated chart photo degraded and sampled as `perfuse evaluate calibration`
// makes it.
#pragma once

#include <array>
#include <cmath>
#include <filesystem>
#include <string>

#include "perfuse/capture/chart.h"
#include "perfuse/capture/chart_sampling.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"

namespace perfuse::testing {

inline double gaussian(double nm, double centre, double width) {
  return std::exp(-0.5 * std::pow((nm - centre) / width, 2));
}

// RMS error per channel relative to the true curve's peak, after one scale that matches the green peaks
// (as the thesis scales them).
inline std::array<double, 3> curve_errors(const spectral::CameraResponse& truth,
                                          const spectral::CameraResponse& recovered) {
  const double scale = truth.curves[1].max_value() / recovered.curves[1].max_value();
  std::array<double, 3> errors{};
  for (int c = 0; c < 3; ++c) {
    double squared = 0;
    for (int k = 0; k < truth.curves[c].size(); ++k)
      squared += std::pow(scale * recovered.curves[c][k] - truth.curves[c][k], 2);
    errors[c] = std::sqrt(squared / truth.curves[c].size()) / truth.curves[c].max_value();
  }
  return errors;
}

// core/data/cameras/analytic_dual_peak_380_780_5.csv (ours, issue 23's camera the project has never seen).
inline std::filesystem::path analytic_camera_file() {
  return std::filesystem::path(PERFUSE_SOURCE_DIR) / "core/data/cameras/analytic_dual_peak_380_780_5.csv";
}

// ../shared/data/cameras/ampas: the measured cameras (absent in a bare clone: the tests skip).
inline std::filesystem::path measured_cameras_folder() {
  return std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "cameras/ampas";
}

// A camera file × a light (spectral::light_spectrum's names, e.g. "A", "blackbody:3150") on `grid`.
inline spectral::CameraResponse camera_under(const std::filesystem::path& camera, const std::string& light,
                                             const spectral::WavelengthGrid& grid) {
  return spectral::combined_with_light(spectral::read_camera_response(camera, grid),
                                       spectral::light_spectrum(light, grid));
}

// The chart photographed under even light (simulate_chart_photo's defaults otherwise), quantised to 8 bit
// and, with `jpeg_quality` > 0, JPEG-encoded at that quality (degrade_chart_photo, its JPEG written to
// `scratch`/chart.jpg), then sampled; 0 bits: the 16-bit photo itself.
inline capture::ChartSamples degraded_chart_samples(const capture::Chart& chart,
                                                    const spectral::CameraResponse& truth, int bits,
                                                    int jpeg_quality, const std::filesystem::path& scratch) {
  capture::ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0;
  const capture::ChartPhoto photo = capture::simulate_chart_photo(chart, truth, photo_options);
  if (bits == 0) return capture::sample_chart(photo.image, chart, photo.corner_centres);
  return capture::sample_chart(
      capture::degrade_chart_photo(photo.image, {bits, jpeg_quality}, scratch / "chart.jpg"), chart,
      photo.corner_centres);
}

}  // namespace perfuse::testing
