// perfuse evaluate calibration --camera CAM --light L --chart C --out-dir D [--json] — the thesis' §3.3
// experiments (SPEC §2.2): simulate a chart photo, degrade it (8 bit, JPEG 50–100, gamma mismatch, noise),
// sample, calibrate, and compare the recovered curves with the true camera × light curves.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/curve_plot.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct EvaluateOptions {
  std::string camera, light = "A", chart = "colorchecker24", out_dir, wavelengths = "400:700:10",
                      free_ends = "R:long,B:short";
  bool json = false;
};

struct Condition {
  std::string name;
  int bits = 16;
  int jpeg_quality = 0;  // 0: none
  double gamma_delta = 0;
  bool gamma = false;
  double noise_thermal = 0;
};

std::vector<Condition> thesis_conditions() {
  std::vector<Condition> conditions = {{"ideal"}, {"bits8", 8}};
  for (int q = 50; q <= 100; q += 10)
    conditions.push_back({fmt::format("jpeg{}", q), 8, q});
  for (int d = -10; d <= 10; d += 5)
    conditions.push_back({fmt::format("gamma{:+.2f}", d / 100.0), 16, 0, d / 100.0, true});
  for (int k = 0; k < 8; ++k) {
    const double sigma_t = 0.01 + k * 0.005;
    conditions.push_back({fmt::format("noise{:.3f}", sigma_t), 16, 0, 0, false, sigma_t});
  }
  return conditions;
}

// RMS of the recovered curve minus the true one, relative to the true peak, green peaks matched.
std::array<double, 3> curve_errors(const spectral::CameraResponse& truth,
                                   const spectral::CameraResponse& recovered) {
  const double scale = truth.curves[1].max_value() / std::max(recovered.curves[1].max_value(), 1e-300);
  std::array<double, 3> errors{};
  for (int c = 0; c < 3; ++c) {
    double squared = 0;
    for (int k = 0; k < truth.curves[c].size(); ++k)
      squared += std::pow(scale * recovered.curves[c][k] - truth.curves[c][k], 2);
    errors[c] = std::sqrt(squared / truth.curves[c].size()) / truth.curves[c].max_value();
  }
  return errors;
}

image::Map degraded(const image::Map& photo, const Condition& condition,
                    const std::filesystem::path& out_dir) {
  image::Map result = photo;
  if (condition.gamma) {
    // Eq 3.11: encoded with γ = 2.2, decoded with 2.2 + δ.
    for (std::size_t i = 0; i < result.pixel_count() * result.channels(); ++i)
      result.data()[i] =
          static_cast<float>(std::pow(std::pow(result.data()[i], 1 / 2.2), 2.2 + condition.gamma_delta));
  }
  if (condition.bits < 16 || condition.jpeg_quality > 0) {
    const double levels = std::pow(2.0, condition.bits) - 1;
    for (std::size_t i = 0; i < result.pixel_count() * result.channels(); ++i)
      result.data()[i] =
          static_cast<float>(std::round(std::clamp<double>(result.data()[i], 0, 1) * levels) / levels);
  }
  if (condition.jpeg_quality > 0) {
    const std::filesystem::path jpeg = out_dir / fmt::format("chart_{}.jpg", condition.name);
    image::WriteOptions options;
    options.jpeg_quality = condition.jpeg_quality;
    image::write_map(result, jpeg, options);
    result = image::read_map(jpeg);
  }
  return result;
}

// True (solid) and recovered (dashed, green peaks matched) curves, like thesis Fig 3.7b–3.11.
void write_plot(const spectral::CameraResponse& truth, const spectral::CameraResponse& recovered,
                const std::string& condition, const std::filesystem::path& path) {
  const double peak = truth.curves[1].max_value();
  const double scale = peak / std::max(recovered.curves[1].max_value(), 1e-300);
  const std::array<std::array<float, 3>, 3> colours = {
      {{0.85f, 0.1f, 0.1f}, {0.1f, 0.6f, 0.1f}, {0.1f, 0.2f, 0.9f}}};
  const char* names[3] = {"R", "G", "B"};
  std::vector<capture::PlotSeries> series;
  for (int c = 0; c < 3; ++c) {
    series.push_back({truth.curves[c] * (1 / peak), fmt::format("{} TRUE", names[c]), colours[c], false});
    series.push_back(
        {recovered.curves[c] * (scale / peak), fmt::format("{} RECOVERED", names[c]), colours[c], true});
  }
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kUInt8;
  image::write_map(capture::plot_curves(series, "CAMERA X LIGHT: " + condition, "RELATIVE (GREEN PEAK = 1)"),
                   path, options);
}

void run_evaluate(const EvaluateOptions& options) {
  const std::filesystem::path out_dir(options.out_dir);
  if (!std::filesystem::is_directory(out_dir))
    throw Error(ErrorCode::kFileWrite, fmt::format("--out-dir '{}': not a folder", options.out_dir));
  capture::CalibrationOptions calibration;
  calibration.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  calibration.free_ends = capture::parse_free_ends(options.free_ends);
  const capture::Chart chart = capture::read_chart(options.chart, calibration.grid);
  const spectral::CameraResponse truth =
      spectral::combined_with_light(capture::read_camera(options.camera, calibration.grid),
                                    spectral::light_spectrum(options.light, calibration.grid));
  const std::vector<Condition> conditions = thesis_conditions();
  Progress progress("evaluating " + options.camera, static_cast<std::int64_t>(conditions.size()));
  nlohmann::json summary = nlohmann::json::object();
  std::string csv = "condition,channel,rms_relative,sigma,snr_db\n";
  for (const Condition& condition : conditions) {
    capture::ChartPhotoOptions photo_options;
    photo_options.illumination_falloff = 0;  // the thesis' §3.3 experiments isolate the camera effects
    if (condition.noise_thermal > 0)
      photo_options.noise_photon = 0.01, photo_options.noise_thermal = condition.noise_thermal;
    const capture::ChartPhoto photo = capture::simulate_chart_photo(chart, truth, photo_options);
    const image::Map seen = degraded(photo.image, condition, out_dir);
    const capture::ChartSamples samples = capture::sample_chart(seen, chart, photo.corner_centres);
    const capture::CalibrationResult result = capture::calibrate_camera(chart, samples, calibration);
    const auto errors = curve_errors(truth, result.response);
    write_plot(truth, result.response, condition.name,
               out_dir / fmt::format("curves_{}.png", condition.name));
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
      summary[condition.name][names[c]] = errors[c];
      csv += fmt::format("{},{},{:.6f},{:.6g},{}\n", condition.name, names[c], errors[c], result.sigma[c],
                         std::isfinite(photo.snr_db) ? fmt::format("{:.2f}", photo.snr_db) : "");
    }
    progress.advance();
  }
  progress.finish();
  const std::filesystem::path csv_path = out_dir / "calibration_errors.csv";
  write_atomically(csv_path, [&](const std::filesystem::path& temporary) {
    std::ofstream file(temporary, std::ios::binary);
    file << csv;
    if (!file.flush()) throw Error(ErrorCode::kFileWrite, fmt::format("{}: cannot write", csv_path.string()));
  });
  if (options.json)
    std::cout << summary.dump(2) << "\n";
  else
    std::cout << csv;
}

Run add_evaluate(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("evaluate", "Evaluate a camera for calibration (thesis 3.3)");
  verb->require_subcommand(1);
  auto options = std::make_shared<EvaluateOptions>();
  CLI::App* calibration =
      verb->add_subcommand("calibration", "Recovered vs true curves under camera effects");
  calibration
      ->add_option("--camera", options->camera, "Camera curves: CSV wavelength_nm,R,G,B or camera.json")
      ->required();
  calibration->add_option("--light", options->light, "A, D65, blackbody:T (K) or a CSV file")
      ->capture_default_str();
  calibration->add_option("--chart", options->chart, "colorchecker24, or a chart CSV / CGATS file")
      ->capture_default_str();
  calibration
      ->add_option("--out-dir", options->out_dir,
                   "Folder for calibration_errors.csv and curves_CONDITION.png")
      ->required();
  calibration->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")
      ->capture_default_str();
  calibration->add_option("--free-ends", options->free_ends, "Unclamped ends")->capture_default_str();
  calibration->add_flag("--json", options->json, "Summary: RMS per condition and channel");
  return [options, calibration] {
    if (calibration->parsed()) run_evaluate(*options);
  };
}

const VerbRegistration registration("evaluate", 64, add_evaluate);

}  // namespace

}  // namespace perfuse::cli
