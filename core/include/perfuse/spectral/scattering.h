// perfuse/spectral/scattering.h — reduced scattering of skin (docs/science.md §1: Mie + Rayleigh, collagen),
// mm^-1.
#pragma once

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// μs'(λ) = 2e4 · λ^-1.5 + 2e11 · λ^-4 (epidermis), λ in nm, mm^-1.
double reduced_scattering_mm_inv(double wavelength_nm);
// μs' on a grid, multiplied by `scale` (docs/science.md §1: 1 for the epidermis, 0.5 for the dermis), mm^-1.
Spectrum reduced_scattering_mm_inv(const WavelengthGrid& grid, double scale = 1.0);
// Full scattering coefficient for a Henyey–Greenstein phase function of anisotropy g:
// μs = μs' / (1 - g), mm^-1. g in [0, 1).
Spectrum scattering_mm_inv(const Spectrum& reduced_scattering_mm_inv, double anisotropy);

}  // namespace perfuse::spectral
