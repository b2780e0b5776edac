// perfuse albedo --melanin M.exr --haemoglobin H.exr [--space ACEScg] --out albedo.exr [--lut-out LUT.exr]
// [--params FILE|thesis|default] [--overwrite]
// — forward albedo for lookdev: melanin and haemoglobin maps → diffuse albedo in a render working space
// (reflectance × D65 → CIE XYZ → OpenColorIO), through an albedo LUT that hosts can also sample.
#include <memory>
#include <string>

#include <fmt/format.h>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/color/color_config.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/albedo.h"
#include "perfuse/spectral/skin_presets.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct AlbedoOptions {
  std::string melanin, haemoglobin, out, lut_out;
  std::string space = "ACEScg", config, model = "km";
  std::string params = spectral::kVerbDefaultSkinParameters;
  std::string melanin_range = "0.001:0.5", haemoglobin_range = "0.001:0.1", spacing = "log";
  int grid = 256;
  std::int64_t photons = 1000000;
  OutputFlags output;
};

void run_albedo(const AlbedoOptions& options) {
  const color::Config config = color::Config::load(options.config);
  config.resolve(options.space);  // fail fast on a typo
  const spectral::SkinParameters skin = spectral::skin_parameters_from(options.params, "--params");
  spectral::SkinLutOptions lut;
  lut.model = spectral::parse_skin_model(options.model);
  if (options.spacing != "log" && options.spacing != "linear") {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--spacing must be log or linear, got \"{}\"", options.spacing));
  }
  const auto spacing =
      options.spacing == "log" ? spectral::AxisSpacing::kLog : spectral::AxisSpacing::kLinear;
  lut.melanin =
      spectral::LutAxis::parse_range(options.melanin_range, "--melanin-range", options.grid, spacing);
  lut.haemoglobin =
      spectral::LutAxis::parse_range(options.haemoglobin_range, "--haemoglobin-range", options.grid, spacing);
  lut.monte_carlo.photons = options.photons;
  std::vector<std::filesystem::path> outputs = {options.out};
  if (!options.lut_out.empty()) outputs.push_back(options.lut_out);
  check_outputs(outputs, options.output.policy());
  for (const auto& output : outputs)
    check_writable_target(output);

  Progress progress("albedo", 4);
  check_not_swapped(options.melanin, options.haemoglobin, "albedo");
  const image::Map melanin = read_checked_quantity(options.melanin, "melanin", "albedo --melanin");
  const image::Map haemoglobin =
      read_checked_quantity(options.haemoglobin, "haemoglobin", "albedo --haemoglobin");
  progress.advance();
  const spectral::SkinReflectanceTable table = spectral::skin_reflectance_table(skin, lut);
  const image::Map albedo_lut = spectral::albedo_lut(table, options.space, config);
  progress.advance();
  image::Map albedo = spectral::albedo(melanin, haemoglobin, albedo_lut, lut.melanin, lut.haemoglobin);
  albedo.metadata()["perfuse:MelaninMap"] = image::MetadataValue::from_string(options.melanin);
  albedo.metadata()["perfuse:HaemoglobinMap"] = image::MetadataValue::from_string(options.haemoglobin);
  progress.advance();
  image::write_map(albedo, options.out);
  if (!options.lut_out.empty()) image::write_map(albedo_lut, options.lut_out);
  progress.advance();
  progress.finish();
}

Run add_albedo(CLI::App& app) {
  auto options = std::make_shared<AlbedoOptions>();
  CLI::App* verb = app.add_subcommand(
      "albedo", "Melanin and haemoglobin maps to diffuse albedo in a render working space (lookdev)");
  verb->add_option("--melanin", options->melanin,
                   "Melanin volume fraction map (one channel, or a \"melanin\" one)")
      ->required();
  verb->add_option("--haemoglobin", options->haemoglobin,
                   "Blood volume fraction map (one channel, or a \"haemoglobin\" one)")
      ->required();
  verb->add_option("--out", options->out, "Output image (R, G, B in --space)")->required();
  verb->add_option("--space", options->space, "OpenColorIO working space")->capture_default_str();
  verb->add_option("--config", options->config,
                   "OpenColorIO config file (default: $OCIO, else Perfuse's own)");
  verb->add_option("--lut-out", options->lut_out,
                   "Also write the albedo LUT texture (x = melanin, y = haemoglobin) that hosts sample");
  verb->add_option("--model", options->model, "km (Kubelka-Munk) or mc (white Monte Carlo)")
      ->capture_default_str();
  verb->add_option("--params", options->params,
                   "Skin structural parameters: thesis, default (fitted to real skin) or a JSON file")
      ->capture_default_str();
  verb->add_option("--grid", options->grid, "LUT values per axis")->capture_default_str();
  verb->add_option("--melanin-range", options->melanin_range, "LUT melanin range FIRST:LAST")
      ->capture_default_str();
  verb->add_option("--haemoglobin-range", options->haemoglobin_range, "LUT blood fraction range FIRST:LAST")
      ->capture_default_str();
  verb->add_option("--spacing", options->spacing, "LUT spacing, log or linear")->capture_default_str();
  verb->add_option("--photons", options->photons, "Monte Carlo photons per wavelength")
      ->capture_default_str();
  add_output_flags(verb, options->output);
  return [options] { run_albedo(*options); };
}

const VerbRegistration registration("albedo", 43, add_albedo);

}  // namespace

}  // namespace perfuse::cli
