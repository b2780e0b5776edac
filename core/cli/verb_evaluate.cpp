// perfuse evaluate calibration --camera CAM --light L --chart C --out-dir D [--json] — the thesis' §3.3
// experiments (docs/science.md §2.2): simulate a chart photo, degrade it (8 bit, JPEG 50–100, gamma mismatch,
// noise), sample, calibrate, and compare the recovered curves with the true camera × light curves. perfuse
// evaluate inversion --lut lut.exr --out-dir D [--supersample 4] [--grid 1024] [--json] — the thesis' §3.4.2
// and §3.5 experiments (docs/science.md §3): every normalisation × method on a supersampled synthetic skin
// image, the metamerism picture, camera effects; heatmaps PNG and inversion_summary.csv. Both make --out-dir
// when it is missing and refuse to replace its files unless --overwrite, and end with a verdict: what the
// camera (or table) is good enough for, by which figure, against which threshold (docs/calibration.md and
// docs/inversion.md, "Verdict"), also in --json as "verdict".
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "evaluate_folds.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/capture/camera_prior.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/curve_plot.h"
#include "perfuse/capture/inversion_evaluation.h"
#include "perfuse/capture/inversion_plots.h"
#include "perfuse/capture/inversion_study.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_presets.h"
#include "verbs.h"
#include "verdicts.h"

namespace perfuse::cli {

namespace {

struct EvaluateOptions {
  std::string camera, light = "A", chart = "colorchecker24", out_dir, wavelengths = "400:700:10",
                      free_ends = "R:long,B:short", prior_cameras, prior_leave_out;
  int draws = 1, prior_components = 8;
  bool json = false;
  OutputFlags output;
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
  std::vector<Condition> conditions = {{"ideal"}};
  for (int bits : {6, 7, 8, 10, 12})
    conditions.push_back({fmt::format("bits{}", bits), bits});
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

std::vector<std::string> condition_names(const std::vector<Condition>& conditions) {
  std::vector<std::string> names;
  for (const Condition& c : conditions)
    names.push_back(c.name);
  return names;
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
  capture::ChartDegradation degradation;
  degradation.bits = condition.bits;
  degradation.jpeg_quality = condition.jpeg_quality;
  degradation.gamma = condition.gamma;
  degradation.gamma_delta = condition.gamma_delta;
  return capture::degrade_chart_photo(photo, degradation,
                                      out_dir / fmt::format("chart_{}.jpg", condition.name));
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

// The report's folder: made when missing (a fresh folder per camera is the common case), and the files
// the run will write refused there unless --overwrite.
void prepare_report_folder(const std::string& folder, const std::vector<std::filesystem::path>& outputs,
                           const OutputPolicy& policy) {
  std::error_code ec;
  if (!std::filesystem::exists(folder, ec)) std::filesystem::create_directories(folder, ec);
  if (!std::filesystem::is_directory(folder, ec)) {
    throw Error(ErrorCode::kFileWrite, fmt::format("--out-dir '{}': not a folder and cannot be made{}",
                                                   folder, ec ? " (" + ec.message() + ")" : ""));
  }
  check_outputs(outputs, policy);
}

// One condition of the thesis' §3.3 experiments: its figure per channel (the RMS over the draws), the first
// draw's σ, SNR and σ rule.
struct ConditionErrors {
  std::array<double, 3> rms{}, sigma{};
  double snr_db = 0;
  std::string sigma_rule;
};

ConditionErrors evaluate_condition(const capture::Chart& chart, const spectral::CameraResponse& truth,
                                   const capture::CalibrationOptions& calibration, const Condition& condition,
                                   int draws_wanted, const std::filesystem::path& out_dir) {
  // A noisy condition is drawn `draws` times (seeds 1…draws) and its figure is the RMS over the draws;
  // the σ and SNR reported are the first draw's.
  const int draws = condition.noise_thermal > 0 ? draws_wanted : 1;
  ConditionErrors outcome;
  std::array<double, 3> squared{};
  for (int draw = 0; draw < draws; ++draw) {
    capture::ChartPhotoOptions photo_options;
    photo_options.illumination_falloff = 0;  // the thesis' §3.3 experiments isolate the camera effects
    photo_options.seed = static_cast<std::uint64_t>(draw + 1);
    if (condition.noise_thermal > 0)
      photo_options.noise_photon = 0.01, photo_options.noise_thermal = condition.noise_thermal;
    const capture::ChartPhoto photo = capture::simulate_chart_photo(chart, truth, photo_options);
    const image::Map seen = degraded(photo.image, condition, out_dir);
    const capture::ChartSamples samples = capture::sample_chart(seen, chart, photo.corner_centres);
    const capture::CalibrationResult result = capture::calibrate_camera(chart, samples, calibration);
    const auto errors = curve_errors(truth, result.response);
    for (int c = 0; c < 3; ++c)
      squared[c] += errors[c] * errors[c] / draws;
    if (draw == 0) {
      write_plot(truth, result.response, condition.name,
                 out_dir / fmt::format("curves_{}.png", condition.name));
      outcome.sigma = result.sigma, outcome.snr_db = photo.snr_db;
      outcome.sigma_rule = result.cross_validation_rule;
    }
  }
  for (int c = 0; c < 3; ++c)
    outcome.rms[c] = std::sqrt(squared[c]);
  return outcome;
}

// The calibration `evaluate calibration` runs: the grid, the free ends and, with --prior-cameras, the learned
// prior (the camera under test never teaches its own prior: its file is left out by name).
capture::CalibrationOptions evaluation_calibration(const EvaluateOptions& options) {
  capture::CalibrationOptions calibration;
  calibration.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  calibration.free_ends = capture::parse_free_ends(options.free_ends);
  if (options.prior_cameras.empty()) return calibration;
  std::vector<std::string> leave_out = capture::split_prefixes(options.prior_leave_out);
  leave_out.push_back(std::filesystem::path(options.camera).filename().string());
  calibration.prior = capture::camera_prior(
      capture::read_prior_cameras(options.prior_cameras, calibration.grid, leave_out),
      spectral::light_spectrum(options.light, calibration.grid), options.prior_components);
  return calibration;
}

void run_evaluate(const EvaluateOptions& options) {
  const std::filesystem::path out_dir(options.out_dir);
  const std::vector<Condition> conditions = thesis_conditions();
  std::vector<std::filesystem::path> outputs = {out_dir / "calibration_errors.csv"};
  for (const Condition& condition : conditions) {
    outputs.push_back(out_dir / fmt::format("curves_{}.png", condition.name));
    if (condition.jpeg_quality > 0) outputs.push_back(out_dir / fmt::format("chart_{}.jpg", condition.name));
  }
  prepare_report_folder(options.out_dir, outputs, options.output.policy());
  const capture::CalibrationOptions calibration = evaluation_calibration(options);
  const capture::Chart chart = capture::read_chart(options.chart, calibration.grid);
  check_json_kind(options.camera, {"camera_calibration"}, "evaluate calibration --camera");
  const spectral::CameraResponse truth =
      spectral::combined_with_light(capture::read_camera(options.camera, calibration.grid),
                                    spectral::light_spectrum(options.light, calibration.grid));
  Progress progress("evaluating " + options.camera, static_cast<std::int64_t>(conditions.size()));
  if (options.draws < 1)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--draws: expected >= 1, got {}", options.draws));
  nlohmann::json summary = nlohmann::json::object();
  std::string sigma_rule;
  std::string csv = "condition,channel,rms_relative,sigma,snr_db\n";
  for (const Condition& condition : conditions) {
    const ConditionErrors outcome =
        evaluate_condition(chart, truth, calibration, condition, options.draws, out_dir);
    sigma_rule = outcome.sigma_rule;
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
      const double error = outcome.rms[c];
      summary[condition.name][names[c]] = error;
      csv += fmt::format("{},{},{:.6f},{:.6g},{}\n", condition.name, names[c], error, outcome.sigma[c],
                         std::isfinite(outcome.snr_db) ? fmt::format("{:.2f}", outcome.snr_db) : "");
    }
    progress.advance();
  }
  progress.finish();
  const std::filesystem::path csv_path = out_dir / "calibration_errors.csv";
  write_text_atomically(csv_path, csv);
  const Verdict verdict =
      calibration_verdict(summary, condition_names(conditions), options.camera, options.light);
  summary["verdict"] = verdict.json();
  if (options.json)
    std::cout << summary.dump(2) << "\n";
  else
    std::cout << csv << "\nsigma per channel: " << sigma_rule << "\n\n" << verdict.text << "\n";
}

struct EvaluateInversionOptions {
  std::string lut, out_dir, camera, light, method = "natural", normalise = "spherical";
  int supersample = 4, grid = 1024;
  double heatmap_top = 0.01, heatmap_top_camera = 0.25;
  bool json = false;
  OutputFlags output;
};

void run_evaluate_inversion(const EvaluateInversionOptions& options) {
  const std::filesystem::path out_dir(options.out_dir);
  prepare_report_folder(options.out_dir, capture::inversion_study_outputs(out_dir), options.output.policy());
  check_image_kind(options.lut, {"skin_table"}, "evaluate inversion --lut");
  capture::InversionStudyOptions study_options;
  study_options.lut = options.lut, study_options.out_dir = out_dir;
  study_options.camera = options.camera, study_options.light = options.light;
  study_options.method = options.method, study_options.normalise = options.normalise;
  study_options.supersample = options.supersample, study_options.grid = options.grid;
  study_options.heatmap_top = options.heatmap_top,
  study_options.heatmap_top_camera = options.heatmap_top_camera;
  study_options.progress = [](const std::string& label, std::int64_t total) {
    return std::make_unique<Progress>(label, total);
  };
  const capture::InversionStudy study = capture::evaluate_inversion_study(study_options);
  nlohmann::json summary = nlohmann::json::object();
  for (const capture::InversionStudyRow& row : study.rows) {
    const capture::InversionErrors& e = row.errors;
    summary[row.experiment][fmt::format("{}/{}/{}", capture::normalisation_name(row.normalisation),
                                        capture::inversion_method_name(row.method), row.condition)] = {
        {"melanin_median", e.melanin_median},
        {"melanin_p95", e.melanin_p95},
        {"haemoglobin_median", e.haemoglobin_median},
        {"haemoglobin_p95", e.haemoglobin_p95},
        {"flagged_fraction", e.flagged_fraction}};
  }
  const Verdict verdict = inversion_verdict(study.camera_effects, options.lut,
                                            fmt::format("{} {}", options.normalise, options.method));
  summary["verdict"] = verdict.json();
  if (options.json)
    std::cout << summary.dump(2) << "\n";
  else
    std::cout << study.csv << "\n" << verdict.text << "\n";
}

// `evaluate calibration`: its options.
Run add_evaluate_calibration(CLI::App* verb) {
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
                   "Folder for calibration_errors.csv and curves_CONDITION.png (made if missing)")
      ->required();
  calibration->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")
      ->capture_default_str();
  calibration->add_option("--free-ends", options->free_ends, "Unclamped ends")->capture_default_str();
  calibration
      ->add_option("--draws", options->draws,
                   "Noise conditions: photos drawn (seeds 1..N), figure = RMS over the draws")
      ->capture_default_str();
  calibration
      ->add_option("--prior-cameras", options->prior_cameras,
                   "Folder of measured camera CSVs for the learned prior (x --light), as calibrate's; the "
                   "--camera file itself is always left out")
      ->check(CLI::ExistingDirectory);
  calibration->add_option("--prior-leave-out", options->prior_leave_out,
                          "Comma-separated file-name prefixes left out of --prior-cameras (e.g. Sony_)");
  calibration->add_option("--prior-components", options->prior_components, "Principal components")
      ->capture_default_str();
  calibration->add_flag("--json", options->json, "Summary: RMS per condition and channel");
  add_output_flags(calibration, options->output);
  return [calibration, options] {
    if (calibration->parsed()) run_evaluate(*options);
  };
}

// `evaluate inversion`: its options.
Run add_evaluate_inversion(CLI::App* verb) {
  auto inversion_options = std::make_shared<EvaluateInversionOptions>();
  CLI::App* inversion = verb->add_subcommand(
      "inversion",
      "Chromophore inversion: every normalisation x method, metamerism, camera effects (thesis §3.4–3.5)");
  inversion->add_option("--lut", inversion_options->lut, "Skin LUT EXR from `perfuse lut build`")->required();
  inversion
      ->add_option("--out-dir", inversion_options->out_dir,
                   "Folder for the heatmaps and inversion_summary.csv (made if missing)")
      ->required();
  inversion->add_option("--camera", inversion_options->camera,
                        "Camera curves (default: the LUT's perfuse:Camera)");
  inversion->add_option("--light", inversion_options->light, "Light (default: the LUT's perfuse:Light)");
  inversion
      ->add_option("--supersample", inversion_options->supersample, "Test image points per LUT cell and axis")
      ->capture_default_str();
  inversion->add_option("--grid", inversion_options->grid, "Dense inverse grid nodes per side (0: exact)")
      ->capture_default_str();
  inversion->add_option("--method", inversion_options->method, "Method for the camera-effect runs")
      ->capture_default_str();
  inversion
      ->add_option("--normalise", inversion_options->normalise, "Normalisation for the camera-effect runs")
      ->capture_default_str();
  inversion
      ->add_option("--heatmap-top", inversion_options->heatmap_top,
                   "Relative error at the top of the colour bar, method heatmaps")
      ->capture_default_str();
  inversion
      ->add_option("--heatmap-top-camera", inversion_options->heatmap_top_camera,
                   "Relative error at the top of the colour bar, camera-effect heatmaps")
      ->capture_default_str();
  inversion->add_flag("--json", inversion_options->json, "Summary as JSON");
  add_output_flags(inversion, inversion_options->output);
  return [inversion, inversion_options] {
    if (inversion->parsed()) run_evaluate_inversion(*inversion_options);
  };
}

Run add_evaluate(CLI::App& app) {
  CLI::App* verb = app.add_subcommand(
      "evaluate", "Evaluate a camera for calibration (thesis §3.3) or inversion (thesis §3.4–3.5)");
  verb->require_subcommand(1);

  return run_chosen({add_evaluate_calibration(verb), add_evaluate_inversion(verb),
                     add_evaluate_folds(*verb) /* verb_evaluate_folds.cpp */});
}

const VerbRegistration registration("evaluate", 64, add_evaluate);

}  // namespace

}  // namespace perfuse::cli
