// perfuse skin spectrum --model km|mc --melanin F --haemoglobin F [--params FILE|thesis|default]
// [--wavelengths 400:700:10] [--photons N] [--json] [--plot out.png] — the skin model's diffuse
// reflectance (specular excluded), docs/science.md §1.
// perfuse skin fit SPECTRA.csv --model km|mc [--free LIST] [--params FILE|thesis|default] --out fit.json
// [--plot-dir D] [--json] — the model fitted to measured skin spectra (docs/science.md §1.3, skin_fit.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/text.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/skin_fit.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

// Structural options given on the command line override the --params preset or file.
struct StructureOverrides {
  CLI::Option *eumelanin_share = nullptr, *oxygen_saturation = nullptr, *epidermis = nullptr,
              *anisotropy = nullptr;
  double eumelanin_share_value = 0, oxygen_saturation_value = 0, epidermis_value = 0, anisotropy_value = 0;
};

struct SkinSpectrumOptions {
  std::string model = "km";
  std::string wavelengths = "400:700:10";
  std::string plot;
  std::string params = spectral::kVerbDefaultSkinParameters;
  double melanin = 0, haemoglobin = 0;
  StructureOverrides overrides;
  std::int64_t photons = 100000;
  std::uint64_t seed = 1;
  bool json = false;
  OutputFlags output;
};

spectral::SkinParameters skin_parameters(const SkinSpectrumOptions& options) {
  spectral::SkinParameters skin = spectral::skin_parameters_from(options.params, "--params");
  const StructureOverrides& o = options.overrides;
  if (o.eumelanin_share && o.eumelanin_share->count()) skin.eumelanin_share = o.eumelanin_share_value;
  if (o.oxygen_saturation && o.oxygen_saturation->count()) skin.oxygen_saturation = o.oxygen_saturation_value;
  if (o.epidermis && o.epidermis->count()) skin.epidermis_thickness_mm = o.epidermis_value;
  if (o.anisotropy && o.anisotropy->count()) skin.anisotropy = o.anisotropy_value;
  skin.melanin_fraction = options.melanin;
  skin.blood_fraction = options.haemoglobin;
  skin.validate();
  return skin;
}

// Plots are drawn by a tiny rasteriser into a Map written as PNG (no plotting library is a dependency):
// one panel is a frame with grid lines every 0.1 in reflectance and curves against the grid's index.
struct PlotCurve {
  const spectral::Spectrum* spectrum;
  float red, green, blue;
};

void draw_panel(image::Map& map, int left, int top_y, int width, int height, double top,
                const std::vector<PlotCurve>& curves) {
  const auto set = [&](int x, int y, float r, float g, float b) {
    if (x < 0 || y < 0 || x >= map.width() || y >= map.height()) return;
    map.at(x, y, 0) = r;
    map.at(x, y, 1) = g;
    map.at(x, y, 2) = b;
  };
  const auto to_y = [&](double r) { return top_y + height - height * (r / top); };
  // Grid lines every 0.1 in reflectance, the axes in black.
  for (int k = 0; k * 0.1 <= top + 1e-9; ++k) {
    const int y = static_cast<int>(std::lround(to_y(k * 0.1)));
    for (int x = left; x <= left + width; ++x)
      set(x, y, k == 0 ? 0.0f : 0.8f, k == 0 ? 0.0f : 0.8f, k == 0 ? 0.0f : 0.8f);
  }
  for (int y = top_y; y <= top_y + height; ++y)
    set(left, y, 0.0f, 0.0f, 0.0f);
  for (const PlotCurve& curve : curves) {
    const spectral::Spectrum& s = *curve.spectrum;
    const auto to_x = [&](int i) { return left + width * (s.size() > 1 ? double(i) / (s.size() - 1) : 0.5); };
    const int radius = width >= 300 ? 1 : 0;
    for (int i = 0; i + 1 < s.size(); ++i) {
      constexpr int kSteps = 64;
      for (int step = 0; step <= kSteps; ++step) {
        const double t = double(step) / kSteps;
        const int px = static_cast<int>(std::lround(to_x(i) * (1 - t) + to_x(i + 1) * t));
        const int py = static_cast<int>(std::lround(to_y(s[i] * (1 - t) + s[i + 1] * t)));
        for (int dy = -radius; dy <= radius; ++dy)
          for (int dx = -radius; dx <= radius; ++dx)
            set(px + dx, py + dy, curve.red, curve.green, curve.blue);
      }
    }
  }
}

// A line plot of reflectance (0..1, or up to the maximum) against wavelength.
void write_plot(const spectral::Spectrum& reflectance, const std::string& path) {
  constexpr int kWidth = 640, kHeight = 400, kMargin = 40;
  image::Map map(kWidth, kHeight, {"R", "G", "B"}, 1.0f);
  map.set_color_space("sRGB");
  const double top = std::max(0.1, std::ceil(reflectance.max_value() * 10) / 10);
  draw_panel(map, kMargin, kMargin, kWidth - 2 * kMargin, kHeight - 2 * kMargin, top,
             {{&reflectance, 0.8f, 0.1f, 0.1f}});
  map.metadata()["perfuse:Plot"] = image::MetadataValue::from_string(
      fmt::format("diffuse reflectance 0..{} (grid lines every 0.1) against wavelength {} nm", top,
                  reflectance.grid().to_string()));
  image::write_map(map, path);
}

// Small multiples of measured (black) against fitted (red) spectra, one panel per spectrum in file order,
// left to right then down; every panel spans 0..top in reflectance and the fit range in wavelength.
void write_fit_plot(const spectral::SkinFitResult& fit, const std::string& path) {
  constexpr int kColumns = 10, kPanelWidth = 160, kPanelHeight = 120, kGap = 16;
  const int count = static_cast<int>(fit.spectra.size());
  const int rows = (count + kColumns - 1) / kColumns;
  image::Map map(kColumns * (kPanelWidth + kGap) + kGap, rows * (kPanelHeight + kGap) + kGap, {"R", "G", "B"},
                 1.0f);
  map.set_color_space("sRGB");
  double top = 0.1;
  for (const spectral::SpectrumFit& s : fit.spectra)
    top = std::max({top, s.measured.max_value(), s.fitted.max_value()});
  top = std::ceil(top * 10) / 10;
  for (int k = 0; k < count; ++k) {
    const int left = kGap + (k % kColumns) * (kPanelWidth + kGap);
    const int top_y = kGap + (k / kColumns) * (kPanelHeight + kGap);
    draw_panel(map, left, top_y, kPanelWidth, kPanelHeight, top,
               {{&fit.spectra[k].measured, 0.0f, 0.0f, 0.0f}, {&fit.spectra[k].fitted, 0.85f, 0.1f, 0.1f}});
  }
  map.metadata()["perfuse:Plot"] = image::MetadataValue::from_string(fmt::format(
      "measured (black) and fitted (red) reflectance 0..{} (grid lines every 0.1) against wavelength {} nm, "
      "one panel per spectrum in file order ({} columns)",
      top, fit.spectra.empty() ? "" : fit.spectra[0].measured.grid().to_string(), kColumns));
  image::write_map(map, path);
}

void run_skin_spectrum(const SkinSpectrumOptions& options) {
  const spectral::SkinModel model = spectral::parse_skin_model(options.model);
  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  const spectral::SkinParameters skin = skin_parameters(options);
  if (!options.plot.empty()) check_output(options.plot, options.output.policy());
  spectral::Spectrum reflectance, errors;
  if (model == spectral::SkinModel::kKubelkaMunk) {
    reflectance = spectral::kubelka_munk_reflectance(skin, grid);
  } else {
    if (options.photons <= 0) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--photons must be > 0, got {}", options.photons));
    }
    Progress progress("Monte Carlo skin spectrum",
                      spectral::monte_carlo_chunks(options.photons) * grid.size());
    spectral::MonteCarloOptions mc;
    mc.photons = options.photons;
    mc.seed = options.seed;
    mc.progress = &progress;
    reflectance = spectral::monte_carlo_reflectance(skin, grid, mc, &errors);
    progress.finish();
  }
  if (!options.plot.empty()) write_plot(reflectance, options.plot);
  if (options.json) {
    nlohmann::json out;
    out["model"] = options.model;
    out["melanin"] = skin.melanin_fraction;
    out["haemoglobin"] = skin.blood_fraction;
    out["params"] = options.params;
    out["skin_parameters"] = skin.to_string(false);
    out["wavelength_nm"] = grid.wavelengths_nm();
    out["reflectance"] = reflectance.values();
    if (model == spectral::SkinModel::kMonteCarlo) {
      out["reflectance_stderr"] = errors.values();
      out["photons"] = options.photons;
    }
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("# {} skin, melanin {}, haemoglobin {} (diffuse reflectance, specular excluded)\n",
                           options.model, skin.melanin_fraction, skin.blood_fraction);
  std::cout << fmt::format("# params {}: {}\n", options.params, skin.to_string(false));
  std::cout << (model == spectral::SkinModel::kMonteCarlo ? "wavelength_nm,reflectance,stderr\n"
                                                          : "wavelength_nm,reflectance\n");
  for (int i = 0; i < grid.size(); ++i) {
    if (model == spectral::SkinModel::kMonteCarlo) {
      std::cout << fmt::format("{},{:.6f},{:.6f}\n", grid.nm(i), reflectance[i], errors[i]);
    } else {
      std::cout << fmt::format("{},{:.6f}\n", grid.nm(i), reflectance[i]);
    }
  }
}

struct SkinFitCliOptions {
  std::string spectra, model = "km", free, params = spectral::kVerbDefaultSkinParameters, out, plot_dir;
  std::string wavelengths = "450:680:5";
  std::string gain_range = "free";
  std::int64_t photons = 20000;
  std::uint64_t seed = 1;
  bool json = false;
  OutputFlags output;
};

// The fit's options from the verb's (usage errors name the option).
spectral::SkinFitOptions skin_fit_options(const SkinFitCliOptions& cli) {
  spectral::SkinFitOptions options;
  options.model = spectral::parse_skin_model(cli.model);
  options.grid = spectral::WavelengthGrid::parse(cli.wavelengths, "--wavelengths");
  options.free = spectral::parse_free_parameters(cli.free);
  if (cli.gain_range != "free") {
    const std::size_t colon = cli.gain_range.find(':');
    const auto low = parse_finite_double(cli.gain_range.substr(0, colon));
    const auto high =
        colon == std::string::npos ? std::nullopt : parse_finite_double(cli.gain_range.substr(colon + 1));
    if (!low || !high) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--gain-range: expected free or MIN:MAX (e.g. 1:1 or 0.9:1.1), got \"{}\"",
                              cli.gain_range));
    }
    options.gain_min = *low, options.gain_max = *high;
  }
  if (cli.photons <= 0) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--photons must be > 0, got {}", cli.photons));
  }
  options.monte_carlo.photons = cli.photons;
  options.monte_carlo.seed = cli.seed;
  return options;
}

// The output JSON: what was fitted how, the summary and one entry per spectrum.
nlohmann::ordered_json skin_fit_json(const SkinFitCliOptions& cli, const spectral::SkinFitOptions& options,
                                     const spectral::SkinFitResult& fit) {
  nlohmann::ordered_json out;
  out["source"] = cli.spectra;
  out["model"] = cli.model;
  out["params"] = cli.params;
  out["fit_range"] = options.grid.to_string();
  out["surface_reflectance"] = spectral::surface_reflectance(fit.skin.refractive_index);
  std::vector<std::string> free_names;
  for (spectral::FreeParameter p : options.free)
    free_names.push_back(spectral::free_parameter_name(p));
  out["free"] = free_names;
  if (cli.gain_range == "free")
    out["gain_range"] = "free";
  else
    out["gain_range"] = {options.gain_min, options.gain_max};
  out["outer_evaluations"] = fit.outer_evaluations;
  if (options.model == spectral::SkinModel::kMonteCarlo) out["photons"] = cli.photons;
  out["parameters"] = nlohmann::ordered_json::parse(spectral::skin_parameters_json(
      fit.skin, fmt::format("perfuse skin fit {} --model {} --free \"{}\" --params {}", cli.spectra,
                            cli.model, cli.free, cli.params)));
  out["summary"] = {{"spectra", fit.spectra.size()},
                    {"median_rms", fit.median_rms},
                    {"p90_rms", fit.p90_rms},
                    {"mean_rms", fit.mean_rms},
                    {"max_rms", fit.max_rms},
                    {"melanin_order_spearman", fit.melanin_order_spearman},
                    {"melanin_order_against", "ITA (CIE L*a*b*, D65, 2 degree observer, 380-780 nm)"}};
  nlohmann::ordered_json spectra = nlohmann::ordered_json::array();
  for (const spectral::SpectrumFit& s : fit.spectra) {
    spectra.push_back({{"name", s.name},
                       {"melanin_fraction", s.melanin_fraction},
                       {"blood_fraction", s.blood_fraction},
                       {"gain", s.gain},
                       {"rms", s.rms},
                       {"ita_degrees", std::isfinite(s.ita_degrees) ? nlohmann::ordered_json(s.ita_degrees)
                                                                    : nlohmann::ordered_json()}});
  }
  out["spectra"] = spectra;
  return out;
}

// The fit as text: a header, one CSV row per spectrum, the RMS summary.
void print_skin_fit(const SkinFitCliOptions& cli, const spectral::SkinFitOptions& options,
                    const spectral::SkinFitResult& fit) {
  std::cout << fmt::format("# {} fit of {} spectra from {} over {} nm (gain {})\n", cli.model,
                           fit.spectra.size(), cli.spectra, options.grid.to_string(),
                           cli.gain_range == "free" ? "free, removed" : "within " + cli.gain_range);
  std::cout << fmt::format(
      "# median RMS {:.5f}, p90 {:.5f}; melanin vs ITA (CIE L*a*b*, D65): Spearman {:.3f}\n", fit.median_rms,
      fit.p90_rms, fit.melanin_order_spearman);
  std::cout << fmt::format("# structure: {}\n", fit.skin.to_string(false));
  std::cout << "name,melanin_fraction,blood_fraction,gain,rms,ita_degrees\n";
  for (const spectral::SpectrumFit& s : fit.spectra)
    std::cout << fmt::format("{},{:.5f},{:.5f},{:.4f},{:.5f},{:.2f}\n", s.name, s.melanin_fraction,
                             s.blood_fraction, s.gain, s.rms, s.ita_degrees);
  std::cout << fmt::format("# RMS median {:.5f}, 90th percentile {:.5f}, mean {:.5f}, max {:.5f}\n",
                           fit.median_rms, fit.p90_rms, fit.mean_rms, fit.max_rms);
}

void run_skin_fit(const SkinFitCliOptions& cli) {
  spectral::SkinFitOptions options = skin_fit_options(cli);
  const spectral::SkinParameters start = spectral::skin_parameters_from(cli.params, "--params");
  std::vector<std::filesystem::path> outputs = {cli.out};
  if (!cli.plot_dir.empty()) outputs.push_back(std::filesystem::path(cli.plot_dir) / "fit_spectra.png");
  if (!cli.plot_dir.empty()) std::filesystem::create_directories(cli.plot_dir);
  check_outputs(outputs, cli.output.policy());
  perfuse::check_writable_target(cli.out);
  const spectral::SpectralTable measured = spectral::read_measured_spectra(cli.spectra);
  // A bar for the white Monte Carlo runs (the long part) of a fit without --free; an outer fit repeats
  // them an unknown number of times, so it gets none.
  const std::int64_t runs = options.model == spectral::SkinModel::kMonteCarlo
                                ? spectral::monte_carlo_chunks(cli.photons) * options.grid.size()
                                : 0;
  Progress progress("fitting skin spectra (white Monte Carlo)", std::max<std::int64_t>(runs, 1),
                    options.model == spectral::SkinModel::kMonteCarlo && options.free.empty());
  if (options.model == spectral::SkinModel::kMonteCarlo && options.free.empty())
    options.monte_carlo.progress = &progress;
  const spectral::SkinFitResult fit = spectral::fit_skin_spectra(measured, start, options);
  progress.finish();

  const nlohmann::ordered_json out = skin_fit_json(cli, options, fit);
  const std::string text = out.dump(2) + "\n";
  write_text_atomically(cli.out, text);
  if (!cli.plot_dir.empty()) {
    std::filesystem::create_directories(cli.plot_dir);
    write_fit_plot(fit, (std::filesystem::path(cli.plot_dir) / "fit_spectra.png").string());
  }
  if (cli.json) {
    std::cout << text;
    return;
  }
  print_skin_fit(cli, options, fit);
}

// `skin spectrum`: its options.
Run add_skin_spectrum(CLI::App* verb) {
  auto options = std::make_shared<SkinSpectrumOptions>();
  CLI::App* spectrum = verb->add_subcommand("spectrum", "Diffuse reflectance of skin (specular excluded)");
  spectrum->add_option("--model", options->model, "km (Kubelka-Munk) or mc (Monte Carlo)")
      ->capture_default_str();
  spectrum->add_option("--melanin", options->melanin, "Melanin volume fraction Cm, [0, 1]")->required();
  spectrum->add_option("--haemoglobin", options->haemoglobin, "Blood volume fraction Ch, [0, 1]")->required();
  spectrum
      ->add_option("--params", options->params,
                   "Structural parameters: thesis, default (fitted to real skin) or a JSON file")
      ->capture_default_str();
  spectrum->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  spectrum->add_option("--photons", options->photons, "Monte Carlo photons per wavelength")
      ->capture_default_str();
  spectrum->add_option("--seed", options->seed, "Monte Carlo seed")->capture_default_str();
  StructureOverrides& o = options->overrides;
  o.eumelanin_share = spectrum->add_option("--eumelanin-share", o.eumelanin_share_value,
                                           "Eumelanin share of melanin (overrides --params)");
  o.oxygen_saturation = spectrum->add_option("--oxygen-saturation", o.oxygen_saturation_value,
                                             "Blood oxygen saturation (overrides --params)");
  o.epidermis = spectrum->add_option("--epidermis-mm", o.epidermis_value,
                                     "Epidermis thickness in mm (overrides --params)");
  o.anisotropy = spectrum->add_option("--anisotropy", o.anisotropy_value,
                                      "Henyey-Greenstein g, Monte Carlo (overrides --params)");
  spectrum->add_flag("--json", options->json, "Machine-readable output: wavelength_nm and reflectance lists");
  spectrum->add_option("--plot", options->plot, "Also draw the spectrum into this PNG");
  add_output_flags(spectrum, options->output);
  return [spectrum, options] {
    if (spectrum->parsed()) run_skin_spectrum(*options);
  };
}

// `skin fit`: its options.
Run add_skin_fit(CLI::App* verb) {
  auto fit = std::make_shared<SkinFitCliOptions>();
  CLI::App* fit_command = verb->add_subcommand(
      "fit", "Fit the model to measured skin spectra (melanin, haemoglobin per spectrum)");
  fit_command
      ->add_option("spectra", fit->spectra, "CSV: wavelength_nm, then one reflectance column per spectrum")
      ->required();
  fit_command->add_option("--model", fit->model, "km (Kubelka-Munk) or mc (white Monte Carlo table)")
      ->capture_default_str();
  fit_command->add_option("--free", fit->free,
                          "Shared structural parameters to fit over the set, comma-separated: "
                          "epidermis_thickness, scattering_scale, dermis_scattering_scale, eumelanin_share, "
                          "oxygen_saturation");
  fit_command->add_option("--params", fit->params, "Starting structure: thesis, default or a JSON file")
      ->capture_default_str();
  fit_command->add_option("--out", fit->out, "Output JSON (usable as --params)")->required();
  fit_command->add_option("--plot-dir", fit->plot_dir,
                          "Also write fit_spectra.png (measured vs fitted) here");
  fit_command->add_option("--wavelengths", fit->wavelengths, "Fit range FIRST:LAST:STEP in nm")
      ->capture_default_str();
  fit_command->add_option("--photons", fit->photons, "Monte Carlo photons per wavelength (white run)")
      ->capture_default_str();
  fit_command->add_option("--seed", fit->seed, "Monte Carlo seed")->capture_default_str();
  fit_command
      ->add_option("--gain-range", fit->gain_range,
                   "Per-spectrum gain: free, or MIN:MAX (1:1 for absolutely calibrated spectra)")
      ->capture_default_str();
  fit_command->add_flag("--json", fit->json, "Print the output JSON on stdout");
  add_output_flags(fit_command, fit->output);
  return [fit_command, fit] {
    if (fit_command->parsed()) run_skin_fit(*fit);
  };
}

Run add_skin(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("skin", "The spectral skin model (docs/science.md §1)");
  verb->require_subcommand(1);

  return run_chosen({add_skin_spectrum(verb), add_skin_fit(verb)});
}

const VerbRegistration registration("skin", 40, add_skin);

}  // namespace

}  // namespace perfuse::cli
