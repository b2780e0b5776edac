// perfuse/spectral/kubelka_munk.h — the Kubelka–Munk two-flux skin model, exactly as docs/science.md §1.1.
//
// One layer of thickness d (mm) with absorption μa and two-flux scattering μs (mm^-1):
//   K = sqrt(2μa (2μa + 4μs)),  β = sqrt(2μa / (2μa + 4μs)),
//   D = (1 + β)² e^{Kd} − (1 − β)² e^{−Kd},  R = (1 − β²)(e^{Kd} − e^{−Kd}) / D,  T = 4β / D,
//   semi-infinite: R∞ = (1 − β) / (1 + β).
// Two layers (top 1, bottom 2): R12 = R1 + T1² R2 / (1 − R1 R2), T12 = T1 T2 / (1 − R1 R2).
// Skin: epidermis over a semi-infinite dermis, μs = km_scattering_factor · μs' (docs/science.md §1.1, Choice:
// 3/8).
#pragma once

#include "perfuse/spectral/skin_parameters.h"
#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

struct LayerReflectance {
  double reflectance = 0;    // R, diffuse reflectance of the layer, [0, 1]
  double transmittance = 0;  // T, diffuse transmittance, [0, 1]
};

// One layer. absorption_mm_inv >= 0 and scattering_mm_inv >= 0 (finite), thickness_mm > 0 (infinity
// gives the semi-infinite layer, T = 0). Evaluated in a form that neither overflows for thick layers nor
// divides 0 by 0 without absorption (then R = 2μs d / (1 + 2μs d), T = 1 − R). Throws
// Error(kInvalidArgument) naming the parameter otherwise.
LayerReflectance kubelka_munk_layer(double absorption_mm_inv, double scattering_mm_inv, double thickness_mm);
// R∞ of a semi-infinite layer (with μa = 0 it is 1).
double kubelka_munk_semi_infinite(double absorption_mm_inv, double scattering_mm_inv);
// Two layers, inter-reflections summed as a geometric series (Eq 2.24–2.27).
LayerReflectance kubelka_munk_two_layer(const LayerReflectance& top, const LayerReflectance& bottom);

// Skin diffuse reflectance K(m, h, λ) on `grid` (dimensionless). Validates `skin`.
Spectrum kubelka_munk_reflectance(const SkinParameters& skin, const WavelengthGrid& grid);

}  // namespace perfuse::spectral
