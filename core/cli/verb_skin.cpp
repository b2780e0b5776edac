// perfuse skin spectrum --model km|mc --melanin F --haemoglobin F [--wavelengths 400:700:10] [--photons N]
// [--json] [--plot out.png] — the skin model's diffuse reflectance (specular excluded), SPEC §1.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/skin_lut.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

struct SkinSpectrumOptions {
  std::string model = "km";
  std::string wavelengths = "400:700:10";
  std::string plot;
  spectral::SkinParameters skin;
  std::int64_t photons = 100000;
  std::uint64_t seed = 1;
  bool json = false;
};

// A line plot of reflectance (0..1, or up to the maximum) against wavelength: a tiny rasteriser into
// a Map written as PNG (no plotting library is a dependency).
void write_plot(const spectral::Spectrum& reflectance, const std::string& path) {
  constexpr int kWidth = 640, kHeight = 400, kMargin = 40;
  image::Map map(kWidth, kHeight, {"R", "G", "B"}, 1.0f);
  map.set_color_space("sRGB");
  const double top = std::max(0.1, std::ceil(reflectance.max_value() * 10) / 10);
  const auto to_x = [&](int i) {
    return kMargin +
           (kWidth - 2 * kMargin) * (reflectance.size() > 1 ? double(i) / (reflectance.size() - 1) : 0.5);
  };
  const auto to_y = [&](double r) { return kHeight - kMargin - (kHeight - 2 * kMargin) * (r / top); };
  const auto dot = [&](double x, double y, float r, float g, float b) {
    const int px = static_cast<int>(std::lround(x)), py = static_cast<int>(std::lround(y));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int qx = px + dx, qy = py + dy;
        if (qx < 0 || qy < 0 || qx >= kWidth || qy >= kHeight) continue;
        map.at(qx, qy, 0) = r;
        map.at(qx, qy, 1) = g;
        map.at(qx, qy, 2) = b;
      }
  };
  // Axes and a grid line every 0.1 in reflectance.
  for (double r = 0; r <= top + 1e-9; r += 0.1)
    for (int x = kMargin; x <= kWidth - kMargin; ++x)
      map.at(x, static_cast<int>(std::lround(to_y(r))), 0) =
          map.at(x, static_cast<int>(std::lround(to_y(r))), 1) =
              map.at(x, static_cast<int>(std::lround(to_y(r))), 2) = r == 0 ? 0.0f : 0.8f;
  for (int y = kMargin; y <= kHeight - kMargin; ++y)
    map.at(kMargin, y, 0) = map.at(kMargin, y, 1) = map.at(kMargin, y, 2) = 0.0f;
  for (int i = 0; i + 1 < reflectance.size(); ++i) {
    const int steps = 64;
    for (int s = 0; s <= steps; ++s) {
      const double t = double(s) / steps;
      dot(to_x(i) * (1 - t) + to_x(i + 1) * t, to_y(reflectance[i] * (1 - t) + reflectance[i + 1] * t), 0.8f,
          0.1f, 0.1f);
    }
  }
  map.metadata()["perfuse:Plot"] = image::MetadataValue::from_string(
      fmt::format("diffuse reflectance 0..{} (grid lines every 0.1) against wavelength {} nm", top,
                  reflectance.grid().to_string()));
  image::write_map(map, path);
}

void run_skin_spectrum(const SkinSpectrumOptions& options) {
  const spectral::SkinModel model = spectral::parse_skin_model(options.model);
  const spectral::WavelengthGrid grid = spectral::WavelengthGrid::parse(options.wavelengths, "--wavelengths");
  options.skin.validate();
  spectral::Spectrum reflectance, errors;
  if (model == spectral::SkinModel::kKubelkaMunk) {
    reflectance = spectral::kubelka_munk_reflectance(options.skin, grid);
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
    reflectance = spectral::monte_carlo_reflectance(options.skin, grid, mc, &errors);
    progress.finish();
  }
  if (!options.plot.empty()) write_plot(reflectance, options.plot);
  if (options.json) {
    nlohmann::json out;
    out["model"] = options.model;
    out["melanin"] = options.skin.melanin_fraction;
    out["haemoglobin"] = options.skin.blood_fraction;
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
                           options.model, options.skin.melanin_fraction, options.skin.blood_fraction);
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

Run add_skin(CLI::App& app) {
  auto options = std::make_shared<SkinSpectrumOptions>();
  CLI::App* verb = app.add_subcommand("skin", "The spectral skin model (SPEC 1)");
  verb->require_subcommand(1);
  CLI::App* spectrum = verb->add_subcommand("spectrum", "Diffuse reflectance of skin (specular excluded)");
  spectrum->add_option("--model", options->model, "km (Kubelka-Munk) or mc (Monte Carlo)")
      ->capture_default_str();
  spectrum->add_option("--melanin", options->skin.melanin_fraction, "Melanin volume fraction Cm, [0, 1]")
      ->required();
  spectrum->add_option("--haemoglobin", options->skin.blood_fraction, "Blood volume fraction Ch, [0, 1]")
      ->required();
  spectrum->add_option("--wavelengths", options->wavelengths, "FIRST:LAST:STEP in nm")->capture_default_str();
  spectrum->add_option("--photons", options->photons, "Monte Carlo photons per wavelength")
      ->capture_default_str();
  spectrum->add_option("--seed", options->seed, "Monte Carlo seed")->capture_default_str();
  spectrum->add_option("--eumelanin-share", options->skin.eumelanin_share, "Eumelanin share of melanin")
      ->capture_default_str();
  spectrum->add_option("--oxygen-saturation", options->skin.oxygen_saturation, "Blood oxygen saturation")
      ->capture_default_str();
  spectrum->add_option("--epidermis-mm", options->skin.epidermis_thickness_mm, "Epidermis thickness in mm")
      ->capture_default_str();
  spectrum->add_option("--anisotropy", options->skin.anisotropy, "Henyey-Greenstein g (Monte Carlo)")
      ->capture_default_str();
  spectrum->add_flag("--json", options->json, "Machine-readable output: wavelength_nm and reflectance lists");
  spectrum->add_option("--plot", options->plot, "Also draw the spectrum into this PNG");
  return [options, spectrum] {
    if (spectrum->parsed()) run_skin_spectrum(*options);
  };
}

const VerbRegistration registration("skin", 40, add_skin);

}  // namespace

}  // namespace perfuse::cli
