// perfuse lut build --model km|mc --camera FILE|camera.json [--light FILE|A|D65|blackbody:T|none] --out
// lut.exr [--grid N]
// [--melanin-range a:b] [--haemoglobin-range a:b] [--spacing log|linear] [--photons N]
// [--params FILE|thesis|default] [--overwrite] — the RGB skin
// lookup table of docs/science.md §3, in camera RGB under the light, as EXR with metadata.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/inversion_evaluation.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct LutBuildOptions {
  std::string model = "km", camera, light, out;
  std::string melanin_range = "0.001:0.5", haemoglobin_range = "0.001:0.1", spacing = "log";
  std::string wavelengths = "400:700:10";
  int grid = 256;
  std::int64_t photons = 1000000;
  std::uint64_t seed = 1;
  std::string params = spectral::kVerbDefaultSkinParameters;
  // Given on the command line, these override the --params preset or file.
  CLI::Option *epidermis = nullptr, *eumelanin_share = nullptr, *oxygen_saturation = nullptr;
  double epidermis_mm = 0, eumelanin_share_value = 0, oxygen_saturation_value = 0;
  OutputFlags output;

  spectral::SkinParameters skin() const {
    spectral::SkinParameters out = spectral::skin_parameters_from(params, "--params");
    if (epidermis && epidermis->count()) out.epidermis_thickness_mm = epidermis_mm;
    if (eumelanin_share && eumelanin_share->count()) out.eumelanin_share = eumelanin_share_value;
    if (oxygen_saturation && oxygen_saturation->count()) out.oxygen_saturation = oxygen_saturation_value;
    out.validate();
    return out;
  }
};

bool is_camera_json(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension == ".json";
}

spectral::AxisSpacing parse_spacing(const std::string& text) {
  if (text == "log") return spectral::AxisSpacing::kLog;
  if (text == "linear") return spectral::AxisSpacing::kLinear;
  throw Error(ErrorCode::kInvalidArgument, fmt::format("--spacing must be log or linear, got \"{}\"", text));
}

// The table's model, wavelengths and axes from the verb's options.
spectral::SkinLutOptions lut_build_options(const LutBuildOptions& options) {
  spectral::SkinLutOptions lut;
  lut.model = spectral::parse_skin_model(options.model);
  lut.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  const spectral::AxisSpacing spacing = parse_spacing(options.spacing);
  if (options.grid < 2)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--grid must be >= 2, got {}", options.grid));
  lut.melanin =
      spectral::LutAxis::parse_range(options.melanin_range, "--melanin-range", options.grid, spacing);
  lut.haemoglobin =
      spectral::LutAxis::parse_range(options.haemoglobin_range, "--haemoglobin-range", options.grid, spacing);
  if (options.photons <= 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--photons must be > 0, got {}", options.photons));
  }
  return lut;
}

// The camera × light the table is built for: read first, so a bad file fails before the long part, with
// notes on what was resampled or given twice; `light_description` as the table records it.
spectral::CameraResponse lut_build_filters(const LutBuildOptions& options,
                                           const spectral::WavelengthGrid& grid,
                                           std::string& light_description) {
  // A camera.json from `perfuse calibrate` holds camera × calibration light already: its light is
  // "none" (flat) unless another is asked for.
  const bool calibrated = is_camera_json(options.camera);
  std::string light_name = options.light;
  if (light_name.empty()) {
    if (!calibrated) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("--light is required with a camera CSV ({}); give A, D65, blackbody:T or a file",
                      options.camera));
    }
    light_name = "none";
  }
  // Read the inputs first, so a bad file fails before the long part.
  check_json_kind(options.camera, {"camera_calibration"}, "lut build --camera");
  const spectral::CameraResponse camera = spectral::read_camera_response(options.camera, grid);
  if (!camera.resampling_note.empty())
    std::fprintf(stderr, "perfuse: note: %s\n", camera.resampling_note.c_str());
  std::string light_note;
  const spectral::Spectrum light = light_name == "none"
                                       ? spectral::Spectrum(grid, 1.0)
                                       : spectral::light_spectrum(light_name, grid, &light_note);
  if (!light_note.empty()) std::fprintf(stderr, "perfuse: note: %s\n", light_note.c_str());
  if (calibrated && light_name != "none") {
    std::fprintf(
        stderr,
        "perfuse: note: %s holds camera x calibration light already; --light %s multiplies it again\n",
        options.camera.c_str(), light_name.c_str());
  }
  light_description = light_name == "none"
                          ? (calibrated ? "none (in the calibrated camera curves)" : "none (flat)")
                          : light_name;
  return spectral::combined_with_light(camera, light);
}

void run_lut_build(const LutBuildOptions& options) {
  spectral::SkinLutOptions lut = lut_build_options(options);
  const spectral::SkinParameters skin = options.skin();
  check_output(options.out, options.output.policy());
  perfuse::check_writable_target(options.out);
  std::string light_description;
  const spectral::CameraResponse filters = lut_build_filters(options, lut.grid, light_description);
  const std::int64_t units = lut.model == spectral::SkinModel::kMonteCarlo
                                 ? spectral::monte_carlo_chunks(options.photons) * lut.grid.size()
                                 : 1;
  Progress progress(fmt::format("building {} skin LUT", options.model), units + 1);
  lut.monte_carlo.photons = options.photons;
  lut.monte_carlo.seed = options.seed;
  lut.monte_carlo.progress = &progress;
  const spectral::SkinReflectanceTable table = spectral::skin_reflectance_table(skin, lut);
  if (lut.model == spectral::SkinModel::kKubelkaMunk) progress.advance();
  image::Map map = spectral::skin_lut(table, filters, options.camera, light_description);
  if (lut.model == spectral::SkinModel::kMonteCarlo) {
    map.metadata()["perfuse:Photons"] = image::MetadataValue::from_string(std::to_string(options.photons));
    map.metadata()["perfuse:Seed"] = image::MetadataValue::from_string(std::to_string(options.seed));
  }
  image::write_map(map, options.out);
  progress.advance();
  progress.finish();
}

struct LutFoldsOptions {
  std::string model = "km", camera, light, lut, params = spectral::kVerbDefaultSkinParameters;
  std::string wavelengths = "400:700:10";
  std::string melanin_range =
      fmt::format("{:.4g}:{:.4g}", capture::kRealSkinMelanin[0], capture::kRealSkinMelanin[1]);
  std::string haemoglobin_range =
      fmt::format("{:.4g}:{:.4g}", capture::kRealSkinHaemoglobin[0], capture::kRealSkinHaemoglobin[1]);
  int grid = 128, supersample = 2;
  bool json = false;
};

// Where the skin table of a camera x light folds over the real-skin domain (docs/inversion.md).
// The table surveyed: --lut (its camera and light from its metadata), or one built for --camera and
// --light.
image::Map folds_table(const LutFoldsOptions& options, std::string& camera_name, std::string& light_name) {
  image::Map map;
  camera_name = options.camera, light_name = options.light;
  if (!options.lut.empty()) {
    if (!options.camera.empty() || !options.light.empty())
      throw Error(ErrorCode::kInvalidArgument, "lut folds: give --lut, or --camera and --light, not both");
    check_image_kind(options.lut, {"skin_table"}, "lut folds --lut");
    map = image::read_map(options.lut);
    const auto text = [&](const char* key) {
      const auto it = map.metadata().find(key);
      return it == map.metadata().end() ? std::string() : it->second.to_string();
    };
    camera_name = text("perfuse:Camera"), light_name = text("perfuse:Light");
  } else {
    if (options.camera.empty() || options.light.empty())
      throw Error(
          ErrorCode::kInvalidArgument,
          "lut folds: give --camera (CSV or camera.json) and --light (A, D65, blackbody:T, FILE:COLUMN), "
          "or --lut");
    if (options.grid < 8)
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--grid must be >= 8, got {}", options.grid));
    spectral::SkinLutOptions lut;
    lut.model = spectral::parse_skin_model(options.model);
    lut.grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
    lut.melanin = spectral::LutAxis::parse_range(options.melanin_range, "--melanin-range", options.grid,
                                                 spectral::AxisSpacing::kLog);
    lut.haemoglobin = spectral::LutAxis::parse_range(options.haemoglobin_range, "--haemoglobin-range",
                                                     options.grid, spectral::AxisSpacing::kLog);
    check_json_kind(options.camera, {"camera_calibration"}, "lut folds --camera");
    const spectral::CameraResponse camera = spectral::read_camera_response(options.camera, lut.grid);
    const spectral::Spectrum light = options.light == "none"
                                         ? spectral::Spectrum(lut.grid, 1.0)
                                         : spectral::light_spectrum(options.light, lut.grid);
    const spectral::SkinParameters skin = spectral::skin_parameters_from(options.params, "--params");
    map = spectral::skin_lut(spectral::skin_reflectance_table(skin, lut),
                             spectral::combined_with_light(camera, light), options.camera, options.light);
  }
  return map;
}

void run_lut_folds(const LutFoldsOptions& options) {
  std::string camera_name, light_name;
  const image::Map map = folds_table(options, camera_name, light_name);
  const std::string source =
      options.lut.empty() ? fmt::format("{} x {}", options.camera, options.light) : options.lut;
  const capture::FoldSurvey survey = capture::survey_folds(map, source, options.supersample);
  const spectral::SkinLutAxes axes = spectral::skin_lut_axes(map, source);
  const auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  if (options.json) {
    nlohmann::ordered_json out = {{"camera", camera_name},
                                  {"light", light_name},
                                  {"melanin_range", {axes.melanin.first, axes.melanin.last}},
                                  {"haemoglobin_range", {axes.haemoglobin.first, axes.haemoglobin.last}},
                                  {"fold_fraction", survey.fold_fraction},
                                  {"folded_fraction", survey.folded_fraction},
                                  {"melanin_onset", number(survey.melanin_onset)},
                                  {"folded_onset", number(survey.folded_onset)},
                                  {"points", survey.points},
                                  {"column_melanin", survey.column_melanin},
                                  {"column_fold_fraction", survey.column_fraction}};
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format(
      "{}: over melanin {:.4g}-{:.4g} x haemoglobin {:.4g}-{:.4g} (log area), {:.1f} % folds "
      "(two skins give one normalised colour), {:.1f} % on a folded sheet; folds from melanin {}\n",
      source, axes.melanin.first, axes.melanin.last, axes.haemoglobin.first, axes.haemoglobin.last,
      100 * survey.fold_fraction, 100 * survey.folded_fraction,
      std::isfinite(survey.melanin_onset) ? fmt::format("{:.3g}", survey.melanin_onset)
                                          : std::string("(none)"));
}

// `lut build`: its options.
Run add_lut_build(CLI::App* verb) {
  auto options = std::make_shared<LutBuildOptions>();
  CLI::App* build =
      verb->add_subcommand("build", "RGB skin lookup table over (melanin, haemoglobin), as EXR");
  build->add_option("--model", options->model, "km (Kubelka-Munk) or mc (white Monte Carlo)")
      ->capture_default_str();
  build
      ->add_option("--camera", options->camera,
                   "Camera curves: CSV wavelength_nm,R,G,B, or the camera.json of 'perfuse calibrate'")
      ->required();
  build->add_option(
      "--light", options->light,
      "A, D65, blackbody:T (K), a CSV file (FILE or FILE:COLUMN) or none (flat); required with a "
      "camera CSV, default none with a camera.json (its curves hold the calibration light)");
  build->add_option("--out", options->out, "Output EXR (x = melanin, y = haemoglobin; R, G, B)")->required();
  build->add_option("--grid", options->grid, "Values per axis")->capture_default_str();
  build->add_option("--melanin-range", options->melanin_range, "Melanin fraction FIRST:LAST")
      ->capture_default_str();
  build->add_option("--haemoglobin-range", options->haemoglobin_range, "Blood fraction FIRST:LAST")
      ->capture_default_str();
  build->add_option("--spacing", options->spacing, "log or linear")->capture_default_str();
  build->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  build->add_option("--photons", options->photons, "Monte Carlo photons per wavelength")
      ->capture_default_str();
  build->add_option("--seed", options->seed, "Monte Carlo seed")->capture_default_str();
  build
      ->add_option("--params", options->params,
                   "Skin structural parameters: thesis, default (fitted to real skin) or a JSON file")
      ->capture_default_str();
  options->epidermis = build->add_option("--epidermis-mm", options->epidermis_mm,
                                         "Epidermis thickness in mm (overrides --params)");
  options->eumelanin_share = build->add_option("--eumelanin-share", options->eumelanin_share_value,
                                               "Eumelanin share of melanin (overrides --params)");
  options->oxygen_saturation = build->add_option("--oxygen-saturation", options->oxygen_saturation_value,
                                                 "Blood oxygen saturation (overrides --params)");
  add_output_flags(build, options->output);
  return [build, options] {
    if (build->parsed()) run_lut_build(*options);
  };
}

// `lut folds`: its options.
Run add_lut_folds(CLI::App* verb) {
  auto folds_options = std::make_shared<LutFoldsOptions>();
  CLI::App* folds = verb->add_subcommand(
      "folds", "Where a camera x light's skin table folds over the real-skin domain (metamers)");
  folds->add_option("--camera", folds_options->camera,
                    "Camera curves: CSV wavelength_nm,R,G,B or camera.json");
  folds->add_option("--light", folds_options->light,
                    "A, D65, blackbody:T (K), a CSV file (FILE or FILE:COLUMN) or none");
  folds->add_option("--lut", folds_options->lut, "Survey this skin LUT instead (its own axes)");
  folds->add_option("--model", folds_options->model, "km or mc")->capture_default_str();
  folds
      ->add_option("--params", folds_options->params,
                   "Skin structural parameters: thesis, default or a JSON file")
      ->capture_default_str();
  folds
      ->add_option("--melanin-range", folds_options->melanin_range,
                   "Melanin FIRST:LAST (default: the fitted NIST population's range widened 1.5x)")
      ->capture_default_str();
  folds
      ->add_option("--haemoglobin-range", folds_options->haemoglobin_range,
                   "Blood fraction FIRST:LAST (default: as melanin)")
      ->capture_default_str();
  folds->add_option("--grid", folds_options->grid, "Table values per axis (log spacing)")
      ->capture_default_str();
  folds->add_option("--supersample", folds_options->supersample, "Test points per cell and axis")
      ->capture_default_str();
  folds->add_option("--wavelengths", folds_options->wavelengths, "FIRST:LAST:STEP in nm")
      ->capture_default_str();
  folds->add_flag("--json", folds_options->json, "Fractions, onsets and the per-melanin profile as JSON");
  return [folds, folds_options] {
    if (folds->parsed()) run_lut_folds(*folds_options);
  };
}

Run add_lut(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("lut", "Skin lookup tables (docs/science.md §3)");
  verb->require_subcommand(1);

  return run_chosen({add_lut_build(verb), add_lut_folds(verb)});
}

const VerbRegistration registration("lut", 42, add_lut);

}  // namespace

}  // namespace perfuse::cli
