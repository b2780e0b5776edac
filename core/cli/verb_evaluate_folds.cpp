// perfuse evaluate folds --camera CSV --light L --out-dir D [--lut lut.exr] [--size WxH]
// [--melanin-range a:b] [--haemoglobin-range a:b] [--params P] [--bits N] [--noise SP,ST] [--json]
// [--overwrite] — the fold study of docs/inversion.md: simulated photos (exact Kubelka–Munk per pixel) of
// truth maps over a melanin range, smooth and with fine structure and marks, inverted with each fold choice
// (the dominant sheet, continuity, continuity with the known shading); all-pixel errors, the marks' own
// errors, before / after heatmaps.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "evaluate_folds.h"
#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/capture/inversion_study.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_presets.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;

struct EvaluateFoldsOptions {
  std::string camera, light, lut, out_dir, size = "480x360", params = spectral::kVerbDefaultSkinParameters;
  std::string melanin_range = "0.01:0.30", haemoglobin_range = "0.004:0.09", noise;
  std::string wavelengths = "400:700:10";
  int bits = 16;
  double heatmap_top = 0.3;
  bool json = false;
  OutputFlags output;
};

std::pair<double, double> parse_pair(const std::string& text, char separator, const char* option) {
  const auto at = text.find(separator);
  try {
    if (at != std::string::npos) return {std::stod(text.substr(0, at)), std::stod(text.substr(at + 1))};
  } catch (const std::exception&) {
  }
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("{} must be A{}B (two numbers), got '{}'", option, separator, text));
}

// The --size WxH option.
std::pair<int, int> parse_study_size(const std::string& text) {
  const auto at = text.find('x');
  try {
    if (at != std::string::npos)
      return std::pair<int, int>{std::stoi(text.substr(0, at)), std::stoi(text.substr(at + 1))};
  } catch (const std::exception&) {
  }
  throw Error(ErrorCode::kInvalidArgument, fmt::format("--size must be WxH, got '{}'", text));
}

// The options in the study's terms, read in the order their errors are reported.
capture::FoldStudyOptions fold_study_options(const EvaluateFoldsOptions& options) {
  capture::FoldStudyOptions study;
  study.out_dir = options.out_dir;
  std::tie(study.width, study.height) = parse_study_size(options.size);
  std::tie(study.melanin_range[0], study.melanin_range[1]) =
      parse_pair(options.melanin_range, ':', "--melanin-range");
  std::tie(study.haemoglobin_range[0], study.haemoglobin_range[1]) =
      parse_pair(options.haemoglobin_range, ':', "--haemoglobin-range");
  study.photo.bits = options.bits;
  if (!options.noise.empty())
    std::tie(study.photo.noise_photon, study.photo.noise_thermal) = parse_pair(options.noise, ',', "--noise");
  study.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  check_json_kind(options.camera, {"camera_calibration"}, "evaluate folds --camera");
  study.filters = spectral::combined_with_light(capture::read_camera(options.camera, study.grid),
                                                spectral::light_spectrum(options.light, study.grid));
  study.camera = options.camera, study.light = options.light;
  study.skin = spectral::skin_parameters_from(options.params, "--params");
  study.lut = options.lut;
  study.heatmap_top = options.heatmap_top;
  study.progress = [](const std::string& label, std::int64_t total) {
    return std::make_unique<Progress>(label, total);
  };
  return study;
}

void run_evaluate_folds(const EvaluateFoldsOptions& options) {
  const fs::path out_dir(options.out_dir);
  std::error_code ec;
  if (!fs::exists(out_dir, ec)) fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir, ec))
    throw Error(ErrorCode::kFileWrite,
                fmt::format("--out-dir '{}': not a folder and cannot be made", options.out_dir));
  check_outputs(capture::fold_study_outputs(out_dir), options.output.policy());
  const capture::FoldStudyOptions study_options = fold_study_options(options);
  const capture::FoldStudy study = capture::fold_study(study_options);
  if (!options.json) {
    std::cout << study.csv;
    return;
  }
  const auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::ordered_json summary = {
      {"camera", options.camera},
      {"light", options.light},
      {"lut", study.lut_name},
      {"size", {study_options.width, study_options.height}},
      {"melanin_range", {study_options.melanin_range[0], study_options.melanin_range[1]}},
      {"haemoglobin_range", {study_options.haemoglobin_range[0], study_options.haemoglobin_range[1]}},
      {"runs", nlohmann::ordered_json::array()}};
  for (const capture::FoldStudyRow& row : study.rows) {
    const capture::AllPixelErrors& e = row.errors;
    summary["runs"].push_back({{"truth", row.truth},
                               {"choice", row.choice},
                               {"fold_fraction", row.fold_fraction},
                               {"unresolved_fraction", row.unresolved_fraction},
                               {"melanin_median", e.melanin_median},
                               {"melanin_p95", e.melanin_p95},
                               {"haemoglobin_median", e.haemoglobin_median},
                               {"haemoglobin_p95", e.haemoglobin_p95},
                               {"marks_melanin_median", number(e.region_melanin_median)},
                               {"marks_melanin_p95", number(e.region_melanin_p95)},
                               {"invert_seconds", row.invert_seconds}});
  }
  std::cout << summary.dump(2) << "\n";
}

}  // namespace

Run add_evaluate_folds(CLI::App& evaluate) {
  auto options = std::make_shared<EvaluateFoldsOptions>();
  CLI::App* folds = evaluate.add_subcommand(
      "folds",
      "Fold choice on simulated photos over a melanin range: smooth and marked truth, all-pixel errors");
  folds->add_option("--camera", options->camera, "Camera curves: CSV wavelength_nm,R,G,B or camera.json")
      ->required();
  folds->add_option("--light", options->light, "A, D65, blackbody:T (K) or a CSV file (FILE:COLUMN)")
      ->required();
  folds
      ->add_option("--out-dir", options->out_dir,
                   "Folder for folds_summary.csv and the heatmaps (made if missing)")
      ->required();
  folds->add_option("--lut", options->lut,
                    "Skin LUT to invert through (default: built like `lut build`'s default)");
  folds->add_option("--size", options->size, "Truth maps' size WxH")->capture_default_str();
  folds->add_option("--melanin-range", options->melanin_range, "Truth melanin FIRST:LAST")
      ->capture_default_str();
  folds->add_option("--haemoglobin-range", options->haemoglobin_range, "Truth blood fraction FIRST:LAST")
      ->capture_default_str();
  folds->add_option("--params", options->params, "Skin structural parameters: thesis, default or a JSON file")
      ->capture_default_str();
  folds->add_option("--bits", options->bits, "Photo quantisation bits (1-16)")->capture_default_str();
  folds->add_option("--noise", options->noise, "SIGMA_P,SIGMA_T of Eq 3.12 (relative to full scale)");
  folds->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  folds->add_option("--heatmap-top", options->heatmap_top, "Relative error at the top of the colour bar")
      ->capture_default_str();
  folds->add_flag("--json", options->json, "Summary as JSON");
  add_output_flags(folds, options->output);
  return [options, folds] {
    if (folds->parsed()) run_evaluate_folds(*options);
  };
}

}  // namespace perfuse::cli
