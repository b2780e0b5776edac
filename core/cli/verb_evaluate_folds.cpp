// perfuse evaluate folds --camera CSV --light L --out-dir D [--lut lut.exr] [--size WxH]
// [--melanin-range a:b] [--haemoglobin-range a:b] [--params P] [--bits N] [--noise SP,ST] [--json]
// [--overwrite] — the fold study of docs/inversion.md: simulated photos (exact Kubelka–Munk per pixel) of
// truth maps over a melanin range, smooth and with fine structure and marks, inverted with each fold choice
// (the dominant sheet, continuity, continuity with the known shading); all-pixel errors, the marks' own
// errors, before / after heatmaps.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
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
#include "perfuse/capture/inversion_evaluation.h"
#include "perfuse/capture/inversion_plots.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/skin_photo_simulation.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"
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

void write_png(const image::Map& rgb, const fs::path& path) {
  image::WriteOptions options;
  options.pixel_type = image::PixelType::kUInt8;
  image::write_map(rgb, path, options);
}

// A relative-error map in false colour (0 → `top`, linear) with its key.
image::Map error_picture(const image::Map& error, double top, const std::string& label) {
  const capture::ColourKey key{
      capture::viridis,
      {{0.0, "0"}, {0.5, fmt::format("{:.3g}", top / 2)}, {1.0, fmt::format("{:.3g}", top)}},
      label,
      {}};
  return capture::with_key(capture::false_colour(error, 0, 0.0, top, false), key);
}

const char* const kChoices[] = {"dominant", "continuity", "shading"};
const char* const kTruths[] = {"smooth", "marks"};

std::vector<fs::path> fold_outputs(const fs::path& out_dir) {
  std::vector<fs::path> outputs = {out_dir / "folds_summary.csv"};
  for (const char* truth : kTruths)
    for (const char* chromophore : {"melanin", "haemoglobin"})
      outputs.push_back(out_dir / fmt::format("fold_errors_{}_{}.png", truth, chromophore));
  return outputs;
}

void run_evaluate_folds(const EvaluateFoldsOptions& options) {
  const fs::path out_dir(options.out_dir);
  std::error_code ec;
  if (!fs::exists(out_dir, ec)) fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir, ec))
    throw Error(ErrorCode::kFileWrite,
                fmt::format("--out-dir '{}': not a folder and cannot be made", options.out_dir));
  check_outputs(fold_outputs(out_dir), options.output.policy());
  const auto [width, height] = [&] {
    const auto at = options.size.find('x');
    try {
      if (at != std::string::npos)
        return std::pair<int, int>{std::stoi(options.size.substr(0, at)),
                                   std::stoi(options.size.substr(at + 1))};
    } catch (const std::exception&) {
    }
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--size must be WxH, got '{}'", options.size));
  }();
  const auto melanin = parse_pair(options.melanin_range, ':', "--melanin-range");
  const auto haemoglobin = parse_pair(options.haemoglobin_range, ':', "--haemoglobin-range");
  const double melanin_range[2] = {melanin.first, melanin.second};
  const double haemoglobin_range[2] = {haemoglobin.first, haemoglobin.second};
  capture::SkinPhotoOptions photo_options;
  photo_options.bits = options.bits;
  if (!options.noise.empty())
    std::tie(photo_options.noise_photon, photo_options.noise_thermal) =
        parse_pair(options.noise, ',', "--noise");

  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  check_json_kind(options.camera, {"camera_calibration"}, "evaluate folds --camera");
  const spectral::CameraResponse filters = spectral::combined_with_light(
      capture::read_camera(options.camera, grid), spectral::light_spectrum(options.light, grid));
  const spectral::SkinParameters skin = spectral::skin_parameters_from(options.params, "--params");
  Progress progress("fold study", 9);
  image::Map lut;
  if (!options.lut.empty()) {
    check_image_kind(options.lut, {"skin_table"}, "evaluate folds --lut");
    lut = image::read_map(options.lut);
  } else {
    spectral::SkinLutOptions lut_options;  // `lut build`'s defaults: 256², melanin 0.001–0.5, blood 0.001–0.1
    lut_options.grid = grid;
    lut = spectral::skin_lut(spectral::skin_reflectance_table(skin, lut_options), filters, options.camera,
                             options.light);
  }
  const std::string lut_name = options.lut.empty() ? "the 256² table of `lut build`'s defaults" : options.lut;
  const capture::SkinInverse inverse(
      capture::NormalisedSkinTable(lut, capture::Normalisation::kSpherical, lut_name),
      capture::InverseOptions{});
  progress.advance();

  std::string csv =
      "truth,choice,fold_fraction,unresolved_fraction,melanin_median,melanin_p95,haemoglobin_median,"
      "haemoglobin_p95,marks_melanin_median,marks_melanin_p95,invert_seconds\n";
  nlohmann::ordered_json summary = {{"camera", options.camera},
                                    {"light", options.light},
                                    {"lut", lut_name},
                                    {"size", {width, height}},
                                    {"melanin_range", {melanin.first, melanin.second}},
                                    {"haemoglobin_range", {haemoglobin.first, haemoglobin.second}},
                                    {"runs", nlohmann::ordered_json::array()}};
  for (int t = 0; t < 2; ++t) {
    const bool marks = t == 1;
    const capture::FoldTruth truth =
        capture::fold_truth_maps(width, height, melanin_range, haemoglobin_range, marks);
    const image::Map photo = capture::simulate_skin_photo(truth.melanin, truth.haemoglobin, &truth.shading,
                                                          skin, filters, photo_options);
    progress.advance();
    std::vector<image::Map> pictures[2];
    for (int c = 0; c < 3; ++c) {
      capture::InversionOptions invert;
      invert.resolve_folds = c >= 1;
      if (c == 2) invert.shading = &truth.shading, invert.shading_source = "the truth's shading";
      const auto start = std::chrono::steady_clock::now();
      const capture::InversionMaps maps = capture::invert_photo(photo, inverse, nullptr, invert);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const capture::AllPixelErrors e =
          capture::all_pixel_errors(maps, truth.melanin, truth.haemoglobin, marks ? &truth.marks : nullptr);
      const double pixels = static_cast<double>(maps.counts.pixels);
      const double fold = maps.counts.fold / pixels, unresolved = maps.counts.fold_unresolved / pixels;
      csv += fmt::format("{},{},{:.5f},{:.5f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.3f}\n", kTruths[t],
                         kChoices[c], fold, unresolved, e.melanin_median, e.melanin_p95, e.haemoglobin_median,
                         e.haemoglobin_p95, e.region_melanin_median, e.region_melanin_p95, seconds);
      const auto number = [](double v) {
        return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
      };
      summary["runs"].push_back({{"truth", kTruths[t]},
                                 {"choice", kChoices[c]},
                                 {"fold_fraction", fold},
                                 {"unresolved_fraction", unresolved},
                                 {"melanin_median", e.melanin_median},
                                 {"melanin_p95", e.melanin_p95},
                                 {"haemoglobin_median", e.haemoglobin_median},
                                 {"haemoglobin_p95", e.haemoglobin_p95},
                                 {"marks_melanin_median", number(e.region_melanin_median)},
                                 {"marks_melanin_p95", number(e.region_melanin_p95)},
                                 {"invert_seconds", seconds}});
      if (c <= 1) {
        const char* when = c == 0 ? "before: dominant sheet" : "after: continuity";
        pictures[0].push_back(
            error_picture(e.melanin, options.heatmap_top, fmt::format("melanin relative error, {}", when)));
        pictures[1].push_back(error_picture(e.haemoglobin, options.heatmap_top,
                                            fmt::format("haemoglobin relative error, {}", when)));
      }
      progress.advance();
    }
    write_png(capture::side_by_side(pictures[0]),
              out_dir / fmt::format("fold_errors_{}_melanin.png", kTruths[t]));
    write_png(capture::side_by_side(pictures[1]),
              out_dir / fmt::format("fold_errors_{}_haemoglobin.png", kTruths[t]));
  }
  write_text_atomically(out_dir / "folds_summary.csv", csv);
  progress.finish();
  if (options.json)
    std::cout << summary.dump(2) << "\n";
  else
    std::cout << csv;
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
