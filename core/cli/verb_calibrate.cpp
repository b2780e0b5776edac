// perfuse calibrate --samples samples.json --chart C --out camera.json [--overwrite] — camera × light curves
// from chart samples by the Finlayson–Hubel solver (docs/science.md §2.1, Eq 3.10).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/camera_prior.h"
#include "perfuse/capture/curve_plot.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct CalibrateOptions {
  std::string samples, chart = "colorchecker24", out, wavelengths = "400:700:10", free_ends = "R:long";
  std::string illumination_model = "auto", irradiance_png;
  std::string prior_cameras, prior_light, prior_leave_out;
  int prior_components = 8;
  double sigma = -1, alpha = 1, gamma = -1;
  bool no_illumination = false, json = false, assume_linear = false;
  OutputFlags output;
};

std::string read_text(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(ErrorCode::kFileNotFound, fmt::format("--samples '{}': no such file", path));
  check_json_file_size(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

std::string camera_csv(const capture::CalibrationResult& result, const capture::Chart& chart) {
  std::string text =
      "# Camera x light curves (relative) from 'perfuse calibrate', chart " + chart.origin + "\n";
  text += "wavelength_nm,R,G,B\n";
  for (int k = 0; k < chart.grid().size(); ++k)
    text += fmt::format("{},{:.9g},{:.9g},{:.9g}\n", chart.grid().nm(k), result.response.curves[0][k],
                        result.response.curves[1][k], result.response.curves[2][k]);
  return text;
}

// The calibration's options from the verb's (usage errors name the option; the learned prior read with
// --prior-cameras).
capture::CalibrationOptions calibration_options(const CalibrateOptions& options) {
  capture::CalibrationOptions calibration;
  calibration.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  if (options.sigma >= 0) calibration.sigma = options.sigma;
  calibration.alpha = options.alpha;
  calibration.free_ends = capture::parse_free_ends(options.free_ends);
  calibration.correct_illumination = !options.no_illumination;
  if (options.assume_linear && options.gamma >= 0)
    throw Error(ErrorCode::kInvalidArgument, "--assume-linear and --gamma: give one (linear is --gamma 1)");
  if (options.gamma >= 0 && !(options.gamma > 0))
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--gamma: expected > 0, got {}", options.gamma));
  calibration.gamma.reset();  // estimated unless given
  if (options.assume_linear) calibration.gamma = 1.0;
  if (options.gamma > 0) calibration.gamma = options.gamma;
  calibration.illumination_model =
      capture::parse_illumination_model(options.illumination_model, "--illumination-model");
  if (options.prior_cameras.empty() != options.prior_light.empty())
    throw Error(
        ErrorCode::kInvalidArgument,
        "--prior-cameras and --prior-light: give both (the learned prior is of camera x light curves)");
  if (!options.prior_cameras.empty())
    calibration.prior = capture::camera_prior(
        capture::read_prior_cameras(options.prior_cameras, calibration.grid,
                                    capture::split_prefixes(options.prior_leave_out)),
        spectral::light_spectrum(options.prior_light, calibration.grid), options.prior_components);
  return calibration;
}

// The picture of the chart's irradiance field (--irradiance-png).
void write_irradiance_png(const CalibrateOptions& options, const capture::Chart& chart,
                          const capture::CalibrationResult& result,
                          const capture::CalibrationOptions& calibration) {
  std::vector<bool> neutral(chart.patch_count(), false);
  for (int p : chart.neutral_patches)
    neutral[p] = true;
  const bool surface = !result.irradiance_surface.empty();
  auto field = [&](double x, double y) {
    if (surface) return capture::irradiance_at(result, chart.rows, chart.columns, x, y);
    const int column = std::clamp(static_cast<int>(x), 0, chart.columns - 1);
    const int row = std::clamp(static_cast<int>(y), 0, chart.rows - 1);
    return result.irradiance[row * chart.columns + column];
  };
  const std::string title = !calibration.correct_illumination
                                ? "IRRADIANCE: NOT CORRECTED"
                                : fmt::format("IRRADIANCE ({}, NEUTRAL PATCHES OUTLINED)",
                                              surface ? "QUADRATIC SURFACE" : "SPRING INTERPOLATION");
  image::WriteOptions write_options;
  write_options.pixel_type = image::PixelType::kUInt8;
  image::write_map(capture::plot_chart_field(chart.rows, chart.columns, field, result.irradiance, neutral,
                                             title, "MEAN OF NEUTRAL = 1"),
                   options.irradiance_png, write_options);
}

// The summary: --json, or one line.
void print_calibration(const CalibrateOptions& options, const capture::CalibrationResult& result) {
  if (options.json) {
    nlohmann::json summary = {
        {"out", options.out},
        {"sigma", result.sigma},
        {"sigma_cross_validated", result.sigma_cross_validated},
        {"sigma_rule", result.sigma_cross_validated ? result.cross_validation_rule : "given (--sigma)"},
        {"residual_rms_relative", result.residual_rms},
        {"used_patches", result.used_patches.size()},
        {"chart_rank", result.chart_rank},
        {"gamma", result.gamma},
        {"gamma_estimated", result.gamma_estimated},
        {"illumination_model", capture::illumination_model_name(result.illumination_model)},
        {"irradiance", result.irradiance},
        {"warnings", result.warnings}};
    std::cout << summary.dump(2) << "\n";
  } else {
    std::cout << fmt::format(
        "{}: {} patches, gamma {:.3f}{}, sigma R {:.3g} G {:.3g} B {:.3g}{}, residual RMS {:.2f}% {:.2f}% "
        "{:.2f}%\n",
        options.out, result.used_patches.size(), result.gamma, result.gamma_estimated ? " (estimated)" : "",
        result.sigma[0], result.sigma[1], result.sigma[2],
        result.sigma_cross_validated ? " (" + result.cross_validation_rule + ")" : " (given)",
        100 * result.residual_rms[0], 100 * result.residual_rms[1], 100 * result.residual_rms[2]);
  }
}

void run_calibrate(const CalibrateOptions& options) {
  Progress progress("calibrating from " + options.samples, 2);
  const capture::CalibrationOptions calibration = calibration_options(options);
  if (!options.irradiance_png.empty() && std::filesystem::path(options.irradiance_png).extension() != ".png")
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--irradiance-png '{}': expected a .png file", options.irradiance_png));
  std::vector<std::filesystem::path> outputs = {options.out};
  if (!options.irradiance_png.empty()) outputs.push_back(options.irradiance_png);
  check_outputs(outputs, options.output.policy());
  const capture::Chart chart = capture::read_chart(options.chart, calibration.grid);
  check_json_kind(options.samples, {"chart_samples"}, "calibrate --samples");
  const capture::ChartSamples samples =
      capture::parse_samples_json(read_text(options.samples), options.samples);
  progress.advance();
  const capture::CalibrationResult result = capture::calibrate_camera(chart, samples, calibration);
  const bool csv = std::filesystem::path(options.out).extension() == ".csv";
  const std::string text =
      csv ? camera_csv(result, chart) : capture::calibration_json(result, chart, samples, calibration);
  write_text_atomically(options.out, text);
  if (!options.irradiance_png.empty()) write_irradiance_png(options, chart, result, calibration);
  progress.advance();
  progress.finish();
  for (const std::string& warning : result.warnings)
    std::cerr << "perfuse: warning: " << warning << "\n";
  print_calibration(options, result);
}

Run add_calibrate(CLI::App& app) {
  auto options = std::make_shared<CalibrateOptions>();
  CLI::App* verb =
      app.add_subcommand("calibrate", "Camera x light curves from chart samples (Finlayson-Hubel)");
  verb->add_option("--samples", options->samples, "samples.json from 'perfuse chart sample'")->required();
  verb->add_option("--chart", options->chart, "colorchecker24, or a chart CSV / CGATS file")
      ->capture_default_str();
  verb->add_option("--out", options->out, "camera.json (or .csv: wavelength_nm,R,G,B)")->required();
  verb->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  verb->add_option("--sigma", options->sigma,
                   "Smoothness (default: per channel, the σ of largest Bayesian evidence given the patches, "
                   "docs/calibration.md \"Choosing σ\"; give one, e.g. 0.01, under a spiky LED light)");
  verb->add_option("--alpha", options->alpha, "End clamping weight")->capture_default_str();
  verb->add_option("--free-ends", options->free_ends, "Unclamped ends, e.g. R:long,B:short ('' for none)")
      ->capture_default_str();
  verb->add_flag("--no-illumination-correction", options->no_illumination, "Assume even light");
  verb->add_option(
      "--gamma", options->gamma,
      "Decode the samples as v^G before solving (default: G estimated from the neutral patches)");
  verb->add_flag("--assume-linear", options->assume_linear, "The samples are linear (--gamma 1)");
  verb->add_option("--illumination-model", options->illumination_model,
                   "auto, spring (docs/science.md §2.1, from the neutral patches) or surface (quadratic, "
                   "self-calibrated "
                   "from all patches); auto: spring when neutral patches lie in the first and last rows and "
                   "columns")
      ->capture_default_str();
  verb->add_option("--irradiance-png", options->irradiance_png,
                   "Write the irradiance map over the chart (PNG)");
  verb->add_option(
      "--prior-cameras", options->prior_cameras,
      "Folder of measured camera CSVs: per channel, a prior learned from them x --prior-light "
      "replaces the smoothness prior where its evidence is larger (docs/calibration.md \"A prior "
      "learned from measured cameras\")");
  verb->add_option("--prior-light", options->prior_light,
                   "The chart's light for --prior-cameras: A, D65, blackbody:T (K) or a CSV file");
  verb->add_option("--prior-leave-out", options->prior_leave_out,
                   "Comma-separated file-name prefixes left out of --prior-cameras (e.g. Sony_)");
  verb->add_option("--prior-components", options->prior_components,
                   "Principal components of the learned prior")
      ->capture_default_str();
  verb->add_flag("--json", options->json, "Machine-readable summary");
  add_output_flags(verb, options->output);
  return [options] { run_calibrate(*options); };
}

const VerbRegistration registration("calibrate", 62, add_calibrate);

}  // namespace

}  // namespace perfuse::cli
