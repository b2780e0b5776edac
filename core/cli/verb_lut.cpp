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

#include <fmt/format.h>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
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

void run_lut_build(const LutBuildOptions& options) {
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
  const spectral::SkinParameters skin = options.skin();
  check_output(options.out, options.output.policy());
  perfuse::check_writable_target(options.out);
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
  const spectral::CameraResponse camera = spectral::read_camera_response(options.camera, lut.grid);
  if (!camera.resampling_note.empty())
    std::fprintf(stderr, "perfuse: note: %s\n", camera.resampling_note.c_str());
  std::string light_note;
  const spectral::Spectrum light = light_name == "none"
                                       ? spectral::Spectrum(lut.grid, 1.0)
                                       : spectral::light_spectrum(light_name, lut.grid, &light_note);
  if (!light_note.empty()) std::fprintf(stderr, "perfuse: note: %s\n", light_note.c_str());
  if (calibrated && light_name != "none") {
    std::fprintf(
        stderr,
        "perfuse: note: %s holds camera x calibration light already; --light %s multiplies it again\n",
        options.camera.c_str(), light_name.c_str());
  }
  const std::string light_description =
      light_name == "none" ? (calibrated ? "none (in the calibrated camera curves)" : "none (flat)")
                           : light_name;

  const std::int64_t units = lut.model == spectral::SkinModel::kMonteCarlo
                                 ? spectral::monte_carlo_chunks(options.photons) * lut.grid.size()
                                 : 1;
  Progress progress(fmt::format("building {} skin LUT", options.model), units + 1);
  lut.monte_carlo.photons = options.photons;
  lut.monte_carlo.seed = options.seed;
  lut.monte_carlo.progress = &progress;
  const spectral::SkinReflectanceTable table = spectral::skin_reflectance_table(skin, lut);
  if (lut.model == spectral::SkinModel::kKubelkaMunk) progress.advance();
  image::Map map = spectral::skin_lut(table, spectral::combined_with_light(camera, light), options.camera,
                                      light_description);
  if (lut.model == spectral::SkinModel::kMonteCarlo) {
    map.metadata()["perfuse:Photons"] = image::MetadataValue::from_string(std::to_string(options.photons));
    map.metadata()["perfuse:Seed"] = image::MetadataValue::from_string(std::to_string(options.seed));
  }
  image::write_map(map, options.out);
  progress.advance();
  progress.finish();
}

Run add_lut(CLI::App& app) {
  auto options = std::make_shared<LutBuildOptions>();
  CLI::App* verb = app.add_subcommand("lut", "Skin lookup tables (docs/science.md §3)");
  verb->require_subcommand(1);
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
  return [options, build] {
    if (build->parsed()) run_lut_build(*options);
  };
}

const VerbRegistration registration("lut", 42, add_lut);

}  // namespace

}  // namespace perfuse::cli
