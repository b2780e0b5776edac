// scattering.cpp — reduced scattering of skin (docs/science.md §1); the contract is in
// perfuse/spectral/scattering.h.
#include "perfuse/spectral/scattering.h"

#include <fmt/format.h>

#include <cmath>

#include "perfuse/base/error.h"

namespace perfuse::spectral {

double reduced_scattering_mm_inv(double wavelength_nm) {
  if (!(wavelength_nm > 0) || !std::isfinite(wavelength_nm)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("wavelength must be > 0 nm, got {}", wavelength_nm));
  }
  // Mie (λ^-1.5) + Rayleigh (λ^-4).
  return 2e4 * std::pow(wavelength_nm, -1.5) + 2e11 * std::pow(wavelength_nm, -4.0);
}

Spectrum reduced_scattering_mm_inv(const WavelengthGrid& grid, double scale) {
  if (!(scale > 0) || !std::isfinite(scale)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("scattering scale must be > 0, got {}", scale));
  }
  Spectrum out(grid);
  for (int i = 0; i < grid.size(); ++i)
    out[i] = scale * reduced_scattering_mm_inv(grid.nm(i));
  return out;
}

Spectrum scattering_mm_inv(const Spectrum& reduced_scattering_mm_inv, double anisotropy) {
  if (!(anisotropy >= 0 && anisotropy < 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("anisotropy g must be in [0, 1), got {}", anisotropy));
  }
  return reduced_scattering_mm_inv * (1.0 / (1.0 - anisotropy));
}

}  // namespace perfuse::spectral
