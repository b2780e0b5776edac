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
    // A noisy condition is drawn `draws` times (seeds 1…draws) and its figure is the RMS over the draws;
    // the σ and SNR reported are the first draw's.
    const int draws = condition.noise_thermal > 0 ? options.draws : 1;
    std::array<double, 3> squared{};
    capture::CalibrationResult first;
    double snr_db = 0;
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
        first = result, snr_db = photo.snr_db;
        sigma_rule = result.cross_validation_rule;
      }
    }
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
      const double error = std::sqrt(squared[c]);
      summary[condition.name][names[c]] = error;
      csv += fmt::format("{},{},{:.6f},{:.6g},{}\n", condition.name, names[c], error, first.sigma[c],
                         std::isfinite(snr_db) ? fmt::format("{:.2f}", snr_db) : "");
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

std::string lut_metadata(const image::Map& lut, const char* key, const std::string& path) {
  const auto it = lut.metadata().find(key);
  if (it == lut.metadata().end())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no {} metadata (not from `perfuse lut build`)", path, key));
  return it->second.to_string();
}

// "eumelanin_share=0.7 oxygen_saturation=0.75 ..." (SkinParameters::to_string) over the thesis values.
spectral::SkinParameters parse_skin_parameters(const std::string& text, const std::string& path) {
  spectral::SkinParameters skin = spectral::SkinParameters::thesis();
  std::istringstream words(text);
  std::string word;
  while (words >> word) {
    const auto equals = word.find('=');
    if (equals == std::string::npos) continue;
    const std::string key = word.substr(0, equals);
    const double value = std::stod(word.substr(equals + 1));
    if (key == "eumelanin_share")
      skin.eumelanin_share = value;
    else if (key == "oxygen_saturation")
      skin.oxygen_saturation = value;
    else if (key == "epidermis_thickness_mm")
      skin.epidermis_thickness_mm = value;
    else if (key == "refractive_index")
      skin.refractive_index = value;
    else if (key == "anisotropy")
      skin.anisotropy = value;
    else if (key == "dermis_scattering_scale")
      skin.dermis_scattering_scale = value;
    else if (key == "km_scattering_factor")
      skin.km_scattering_factor = value;
    else
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: unknown skin parameter '{}' in perfuse:SkinParameters", path, key));
  }
  skin.validate();
  return skin;
}

void write_png(const image::Map& rgb, const std::filesystem::path& path) {
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kUInt8;
  image::write_map(rgb, path, options);
}

std::vector<capture::CameraEffect> inversion_effects() {
  std::vector<capture::CameraEffect> effects;
  effects.push_back({"ideal"});
  effects.push_back({"bits16", 16});
  effects.push_back({"bits8", 8});
  for (int q = 50; q <= 100; q += 10) {
    capture::CameraEffect e{fmt::format("jpeg{}", q)};
    e.jpeg_quality = q;
    effects.push_back(e);
  }
  for (int d : {-10, -5, 5, 10}) {
    capture::CameraEffect e{fmt::format("gamma{:+.2f}", d / 100.0)};
    e.gamma = true, e.gamma_delta = d / 100.0;
    effects.push_back(e);
  }
  for (int k = 0; k < 8; ++k) {  // thesis §3.5.4: σp 0 … 0.01 in 8 steps, σt = 0.0003
    capture::CameraEffect e{fmt::format("noise{:.4f}", 0.01 * k / 7)};
    e.noise_photon = 0.01 * k / 7, e.noise_thermal = 0.0003, e.bits = 16;
    effects.push_back(e);
  }
  return effects;
}

// The normalisation × method pairs of the thesis' §3.4.2 comparison (bilinear works in cotton space only).
struct Combination {
  capture::Normalisation normalisation;
  capture::InversionMethod method;
};

std::vector<Combination> inversion_combinations() {
  std::vector<Combination> combinations;
  for (auto n : {capture::Normalisation::kSpherical, capture::Normalisation::kCotton})
    for (auto m : {capture::InversionMethod::kMesh, capture::InversionMethod::kNatural,
                   capture::InversionMethod::kNearest, capture::InversionMethod::kBilinear})
      if (m != capture::InversionMethod::kBilinear || n == capture::Normalisation::kCotton)
        combinations.push_back({n, m});
  return combinations;
}

// Every file `evaluate inversion` writes into `out_dir`.
std::vector<std::filesystem::path> inversion_outputs(const std::filesystem::path& out_dir) {
  std::vector<std::filesystem::path> outputs = {out_dir / "inversion_summary.csv",
                                                out_dir / "haemoglobin_errors.png"};
  for (const Combination& c : inversion_combinations()) {
    outputs.push_back(out_dir / fmt::format("errors_{}_{}.png", capture::normalisation_name(c.normalisation),
                                            capture::inversion_method_name(c.method)));
    if (c.method == capture::InversionMethod::kMesh)
      outputs.push_back(out_dir /
                        fmt::format("metamerism_{}.png", capture::normalisation_name(c.normalisation)));
  }
  const std::vector<capture::CameraEffect> effects = inversion_effects();
  for (const capture::CameraEffect& effect : effects)
    if (effect.jpeg_quality > 0) outputs.push_back(out_dir / fmt::format("skin_{}.jpg", effect.name));
  for (std::size_t row = 0; row * 6 < effects.size(); ++row)
    outputs.push_back(out_dir / fmt::format("camera_effects_{}.png", row + 1));
  return outputs;
}

void run_evaluate_inversion(const EvaluateInversionOptions& options) {
  namespace fs = std::filesystem;
  const fs::path out_dir(options.out_dir);
  prepare_report_folder(options.out_dir, inversion_outputs(out_dir), options.output.policy());
  check_image_kind(options.lut, {"skin_table"}, "evaluate inversion --lut");
  const image::Map lut = image::read_map(options.lut);
  const spectral::SkinLutAxes axes = spectral::skin_lut_axes(lut, options.lut);
  const std::string model_text = lut_metadata(lut, "perfuse:Model", options.lut);
  const spectral::SkinModel model = spectral::parse_skin_model(model_text.substr(0, 2));
  const spectral::SkinParameters skin =
      parse_skin_parameters(lut_metadata(lut, "perfuse:SkinParameters", options.lut), options.lut);
  std::string wavelengths = lut_metadata(lut, "perfuse:Wavelengths", options.lut);
  wavelengths = wavelengths.substr(0, wavelengths.find(' '));
  const spectral::WavelengthGrid grid =
      spectral::WavelengthGrid::parse(wavelengths, options.lut + ": perfuse:Wavelengths");
  const std::string camera_path =
      options.camera.empty() ? lut_metadata(lut, "perfuse:Camera", options.lut) : options.camera;
  const std::string light_name =
      options.light.empty() ? lut_metadata(lut, "perfuse:Light", options.lut) : options.light;
  // `lut build` records a calibrated camera.json's light as "none (in the calibrated camera curves)":
  // its curves hold the light already, so it is flat here too.
  const bool flat = light_name.rfind("none", 0) == 0;
  const spectral::CameraResponse filters = spectral::combined_with_light(
      capture::read_camera(camera_path, grid),
      flat ? spectral::Spectrum(grid, 1.0) : spectral::light_spectrum(light_name, grid));

  const std::vector<Combination> combinations = inversion_combinations();
  const std::vector<capture::CameraEffect> effects = inversion_effects();
  Progress progress("evaluating inversion with " + options.lut,
                    static_cast<std::int64_t>(3 + combinations.size() + effects.size()));

  // thesis §3.4.2: the supersampled synthetic image, at half exposure (the normalisation must remove it).
  const capture::SupersampledSkinImage truth =
      capture::supersampled_skin_image(axes, model, skin, filters, options.supersample);
  image::Map photo = truth.photo;
  for (std::size_t i = 0; i < photo.pixel_count() * photo.channels(); ++i)
    photo.data()[i] *= 0.5f;
  progress.advance();

  std::string csv =
      "experiment,normalisation,method,condition,melanin_median,melanin_p95,haemoglobin_median,"
      "haemoglobin_p95,flagged_fraction,seconds\n";
  nlohmann::json summary = nlohmann::json::object();
  const auto record = [&](const std::string& experiment, capture::Normalisation n, capture::InversionMethod m,
                          const std::string& condition, const capture::InversionErrors& e, double seconds) {
    csv += fmt::format("{},{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.2f}\n", experiment,
                       capture::normalisation_name(n), capture::inversion_method_name(m), condition,
                       e.melanin_median, e.melanin_p95, e.haemoglobin_median, e.haemoglobin_p95,
                       e.flagged_fraction, seconds);
    summary[experiment][fmt::format("{}/{}/{}", capture::normalisation_name(n),
                                    capture::inversion_method_name(m), condition)] = {
        {"melanin_median", e.melanin_median},
        {"melanin_p95", e.melanin_p95},
        {"haemoglobin_median", e.haemoglobin_median},
        {"haemoglobin_p95", e.haemoglobin_p95},
        {"flagged_fraction", e.flagged_fraction}};
  };
  std::vector<image::Map> haemoglobin_panels;
  for (const Combination& c : combinations) {
    const auto start = std::chrono::steady_clock::now();
    capture::InverseOptions inverse_options;
    inverse_options.method = c.method;
    inverse_options.grid_resolution = options.grid;
    const capture::SkinInverse inverse(capture::NormalisedSkinTable(lut, c.normalisation, options.lut),
                                       inverse_options);
    const capture::InversionMaps maps = capture::invert_photo(photo, inverse, nullptr, {});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const capture::InversionErrors e = capture::inversion_errors(maps, truth.melanin, truth.haemoglobin);
    record("methods", c.normalisation, c.method, "ideal", e, seconds);
    const std::string name = fmt::format("{} {}", capture::normalisation_name(c.normalisation),
                                         capture::inversion_method_name(c.method));
    write_png(capture::side_by_side(
                  {capture::error_heatmap(e.melanin, options.heatmap_top, "MELANIN " + name),
                   capture::error_heatmap(e.haemoglobin, options.heatmap_top, "HAEMOGLOBIN " + name)}),
              out_dir / fmt::format("errors_{}_{}.png", capture::normalisation_name(c.normalisation),
                                    capture::inversion_method_name(c.method)));
    haemoglobin_panels.push_back(capture::error_heatmap(e.haemoglobin, options.heatmap_top, name));
    if (c.method == capture::InversionMethod::kMesh)
      write_png(capture::metamerism_picture(inverse),
                out_dir / fmt::format("metamerism_{}.png", capture::normalisation_name(c.normalisation)));
    progress.advance();
  }
  write_png(capture::side_by_side(haemoglobin_panels), out_dir / "haemoglobin_errors.png");

  // The dense inverse grid's resolution: errors against the truth per resolution (0: every pixel exact),
  // with the build and lookup time, for mesh and natural neighbour in spherical space.
  for (auto method : {capture::InversionMethod::kMesh, capture::InversionMethod::kNatural})
    for (int resolution : {0, 256, 512, 1024, 2048}) {
      const auto start = std::chrono::steady_clock::now();
      const capture::SkinInverse inverse(
          capture::NormalisedSkinTable(lut, capture::Normalisation::kSpherical, options.lut),
          capture::InverseOptions{method, resolution});
      const capture::InversionMaps maps = capture::invert_photo(photo, inverse, nullptr, {});
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      record("grid", capture::Normalisation::kSpherical, method, fmt::format("grid{}", resolution),
             capture::inversion_errors(maps, truth.melanin, truth.haemoglobin), seconds);
    }
  progress.advance();

  // thesis §3.5: camera effects on the same image, through the chosen normalisation and method.
  capture::InverseOptions inverse_options;
  inverse_options.method = capture::parse_inversion_method(options.method);
  inverse_options.grid_resolution = options.grid;
  const capture::Normalisation normalisation = capture::parse_normalisation(options.normalise);
  const capture::SkinInverse inverse(capture::NormalisedSkinTable(lut, normalisation, options.lut),
                                     inverse_options);
  double brightest = 0;
  for (std::size_t i = 0; i < truth.photo.pixel_count() * truth.photo.channels(); ++i)
    brightest = std::max<double>(brightest, truth.photo.data()[i]);
  const double exposure = 0.9 / std::max(brightest, 1e-12);
  std::vector<image::Map> effect_panels;
  std::vector<std::pair<std::string, capture::InversionErrors>> effect_errors;
  for (const capture::CameraEffect& effect : effects) {
    const auto start = std::chrono::steady_clock::now();
    const image::Map seen = capture::apply_camera_effect(
        truth.photo, effect, exposure, (out_dir / fmt::format("skin_{}.jpg", effect.name)).string());
    const capture::InversionMaps maps = capture::invert_photo(seen, inverse, nullptr, {});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const capture::InversionErrors e = capture::inversion_errors(maps, truth.melanin, truth.haemoglobin);
    record("camera", normalisation, inverse_options.method, effect.name, e, seconds);
    effect_errors.emplace_back(effect.name, capture::InversionErrors{{},
                                                                     {},
                                                                     e.melanin_median,
                                                                     e.melanin_p95,
                                                                     e.haemoglobin_median,
                                                                     e.haemoglobin_p95,
                                                                     e.flagged_fraction});
    effect_panels.push_back(capture::error_heatmap(e.haemoglobin, options.heatmap_top_camera, effect.name));
    progress.advance();
  }
  // Rows of six panels.
  for (std::size_t row = 0; row * 6 < effect_panels.size(); ++row) {
    std::vector<image::Map> panels(effect_panels.begin() + row * 6,
                                   effect_panels.begin() + std::min(effect_panels.size(), row * 6 + 6));
    write_png(capture::side_by_side(panels), out_dir / fmt::format("camera_effects_{}.png", row + 1));
  }
  progress.advance();
  progress.finish();
  const fs::path csv_path = out_dir / "inversion_summary.csv";
  write_text_atomically(csv_path, csv);
  const Verdict verdict =
      inversion_verdict(effect_errors, options.lut, fmt::format("{} {}", options.normalise, options.method));
  summary["verdict"] = verdict.json();
  if (options.json)
    std::cout << summary.dump(2) << "\n";
  else
    std::cout << csv << "\n" << verdict.text << "\n";
}

// `evaluate calibration`'s options.
CLI::App* add_evaluate_calibration(CLI::App* verb, EvaluateOptions* options) {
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
  return calibration;
}

Run add_evaluate(CLI::App& app) {
  CLI::App* verb = app.add_subcommand(
      "evaluate", "Evaluate a camera for calibration (thesis §3.3) or inversion (thesis §3.4–3.5)");
  verb->require_subcommand(1);
  auto options = std::make_shared<EvaluateOptions>();
  CLI::App* calibration = add_evaluate_calibration(verb, options.get());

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
  const Run folds = add_evaluate_folds(*verb);  // verb_evaluate_folds.cpp
  return [options, calibration, inversion_options, inversion, folds] {
    if (calibration->parsed()) run_evaluate(*options);
    if (inversion->parsed()) run_evaluate_inversion(*inversion_options);
    folds();
  };
}

const VerbRegistration registration("evaluate", 64, add_evaluate);

}  // namespace

}  // namespace perfuse::cli
