// light_spectrum.cpp — lights by name, temperature or file; the contract is in
// perfuse/spectral/light_spectrum.h.
#include "perfuse/spectral/light_spectrum.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "perfuse/base/error.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::spectral {

namespace {

// Planck's law up to a constant: λ^-5 / (exp(c2 / (λ T)) − 1), λ in m, c2 = hc/k in m·K.
double planck(double wavelength_nm, double kelvin) {
  constexpr double kC2 = 1.438776877e-2;
  const double lambda = wavelength_nm * 1e-9;
  return std::pow(lambda, -5.0) / std::expm1(kC2 / (lambda * kelvin));
}

}  // namespace

Spectrum blackbody_spectrum(double kelvin, const WavelengthGrid& grid) {
  if (!(kelvin > 0) || !std::isfinite(kelvin)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("blackbody temperature must be > 0 K and finite, got {}", kelvin));
  }
  Spectrum out(grid);
  const double at_560 = planck(560.0, kelvin);
  for (int i = 0; i < grid.size(); ++i)
    out[i] = planck(grid.nm(i), kelvin) / at_560;
  return out;
}

Spectrum light_spectrum(std::string_view light, const WavelengthGrid& grid, std::string* note) {
  if (note) note->clear();
  if (light == "A" || light == "D65") {
    return builtin_spectral_table("cie_illuminants").resampled(light, grid);
  }
  if (light.rfind("blackbody:", 0) == 0) {
    const std::string value(light.substr(10));
    char* end = nullptr;
    const double kelvin = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("--light blackbody:T needs a temperature in K (blackbody:3200), got \"{}\"", light));
    }
    return blackbody_spectrum(kelvin, grid);
  }
  // A file, or FILE:COLUMN for a file with several lights.
  std::string path(light), column;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    const auto colon = path.rfind(':');
    if (colon != std::string::npos && std::filesystem::exists(path.substr(0, colon), ec)) {
      column = path.substr(colon + 1);
      path = path.substr(0, colon);
    } else {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--light \"{}\" is not A, D65, blackbody:T or an existing CSV file", light));
    }
  }
  const SpectralTable table = read_spectral_table(path);
  if (column.empty()) {
    if (table.column_names.size() != 1) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: holds {} lights ({}); choose one as FILE:COLUMN", path,
                              table.column_names.size(), fmt::join(table.column_names, ", ")));
    }
    column = table.column_names[0];
  }
  Spectrum out = table.resampled(column, grid);
  if (note) *note = table.resampling_note(grid);
  if (!(out.max_value() > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: light \"{}\" is zero everywhere on {}", path, column, grid.to_string()));
  }
  return out;
}

}  // namespace perfuse::spectral
