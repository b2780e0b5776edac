// absorption.cpp — chromophore absorption (docs/science.md §1); the contract is in
// perfuse/spectral/absorption.h.
#include "perfuse/spectral/absorption.h"

#include <fmt/format.h>

#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::spectral {

namespace {

// Haemoglobin in whole blood: 150 g/L over 64 500 g/mol (docs/science.md §1).
constexpr double kHaemoglobinMolar = 150.0 / 64500.0;

void require_fraction(double value, const char* name) {
  if (!(value >= 0 && value <= 1)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{} must be in [0, 1], got {}", name, value));
  }
}

void require_wavelength(double wavelength_nm) {
  if (!(wavelength_nm > 0) || !std::isfinite(wavelength_nm)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("wavelength must be > 0 nm, got {}", wavelength_nm));
  }
}

Spectrum blood_absorption_mm_inv(const char* column, const WavelengthGrid& grid) {
  Spectrum epsilon = builtin_spectral_table("haemoglobin_molar_extinction").resampled(column, grid);
  // μa [cm^-1] = ln(10) · ε [cm^-1/M] · c [M]; / 10 for mm^-1.
  return epsilon * (std::log(10.0) * kHaemoglobinMolar / 10.0);
}

}  // namespace

double eumelanin_absorption_mm_inv(double wavelength_nm) {
  require_wavelength(wavelength_nm);
  return 6.6e10 * std::pow(wavelength_nm, -3.33);
}

double pheomelanin_absorption_mm_inv(double wavelength_nm) {
  require_wavelength(wavelength_nm);
  return 2.9e14 * std::pow(wavelength_nm, -4.75);
}

double baseline_absorption_mm_inv(double wavelength_nm) {
  require_wavelength(wavelength_nm);
  return 0.0244 + 8.53 * std::exp(-(wavelength_nm - 154.0) / 66.2);
}

Spectrum oxyhaemoglobin_absorption_mm_inv(const WavelengthGrid& grid) {
  return blood_absorption_mm_inv("oxy", grid);
}

Spectrum deoxyhaemoglobin_absorption_mm_inv(const WavelengthGrid& grid) {
  return blood_absorption_mm_inv("deoxy", grid);
}

Spectrum epidermis_absorption_mm_inv(double melanin_fraction, double eumelanin_share,
                                     const WavelengthGrid& grid) {
  require_fraction(melanin_fraction, "melanin fraction");
  require_fraction(eumelanin_share, "eumelanin share");
  Spectrum out(grid);
  for (int i = 0; i < grid.size(); ++i) {
    const double nm = grid.nm(i);
    const double melanin = eumelanin_share * eumelanin_absorption_mm_inv(nm) +
                           (1 - eumelanin_share) * pheomelanin_absorption_mm_inv(nm);
    out[i] = melanin_fraction * melanin + (1 - melanin_fraction) * baseline_absorption_mm_inv(nm);
  }
  return out;
}

Spectrum dermis_absorption_mm_inv(double blood_fraction, double oxygen_saturation,
                                  const WavelengthGrid& grid) {
  require_fraction(blood_fraction, "blood (haemoglobin) fraction");
  require_fraction(oxygen_saturation, "oxygen saturation");
  const Spectrum oxy = oxyhaemoglobin_absorption_mm_inv(grid);
  const Spectrum deoxy = deoxyhaemoglobin_absorption_mm_inv(grid);
  Spectrum out(grid);
  for (int i = 0; i < grid.size(); ++i) {
    const double blood = oxygen_saturation * oxy[i] + (1 - oxygen_saturation) * deoxy[i];
    out[i] = blood_fraction * blood + (1 - blood_fraction) * baseline_absorption_mm_inv(grid.nm(i));
  }
  return out;
}

}  // namespace perfuse::spectral
