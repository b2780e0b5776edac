// perfuse/spectral/absorption.h — absorption coefficients of skin's chromophores (docs/science.md §1), in
// mm^-1.
//
// Melanin and the baseline follow the closed forms of docs/science.md §1 (λ in nm); haemoglobin comes from
// Prahl's molar extinction table (carried in the library) as whole blood: μa [cm^-1] = ln(10) · ε · 150 /
// 64500, divided by 10 for mm^-1. Wavelengths outside the haemoglobin table (380–800 nm) throw
// Error(kInvalidArgument) naming the range.
#pragma once

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// μa_eu(λ) = 6.6e10 · λ^-3.33 (pure eumelanin), mm^-1.
double eumelanin_absorption_mm_inv(double wavelength_nm);
// μa_pheo(λ) = 2.9e14 · λ^-4.75 (pure pheomelanin), mm^-1.
double pheomelanin_absorption_mm_inv(double wavelength_nm);
// μa_base(λ) = 0.0244 + 8.53 · exp(-(λ - 154) / 66.2) (bloodless, melanin-free tissue), mm^-1.
double baseline_absorption_mm_inv(double wavelength_nm);

// Whole blood at full oxygenation / none, on `grid`, mm^-1.
Spectrum oxyhaemoglobin_absorption_mm_inv(const WavelengthGrid& grid);
Spectrum deoxyhaemoglobin_absorption_mm_inv(const WavelengthGrid& grid);

// μa_epi(λ) = Cm · (βm · μa_eu + (1 - βm) · μa_pheo) + (1 - Cm) · μa_base, mm^-1.
// melanin_fraction Cm and eumelanin_share βm in [0, 1].
Spectrum epidermis_absorption_mm_inv(double melanin_fraction, double eumelanin_share,
                                     const WavelengthGrid& grid);
// μa_derm(λ) = Ch · (γ · μa_oxy + (1 - γ) · μa_deoxy) + (1 - Ch) · μa_base, mm^-1.
// blood_fraction Ch and oxygen_saturation γ in [0, 1].
Spectrum dermis_absorption_mm_inv(double blood_fraction, double oxygen_saturation,
                                  const WavelengthGrid& grid);

}  // namespace perfuse::spectral
