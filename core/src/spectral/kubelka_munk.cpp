// kubelka_munk.cpp — the two-flux skin model of docs/science.md §1.1; the contract is in
// perfuse/spectral/kubelka_munk.h.
#include "perfuse/spectral/kubelka_munk.h"

#include <fmt/format.h>

#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/scattering.h"

namespace perfuse::spectral {

namespace {

void require_coefficients(double absorption_mm_inv, double scattering_mm_inv) {
  if (!(absorption_mm_inv >= 0) || !std::isfinite(absorption_mm_inv)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("absorption coefficient must be >= 0 mm^-1, got {}", absorption_mm_inv));
  }
  if (!(scattering_mm_inv >= 0) || !std::isfinite(scattering_mm_inv)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("scattering coefficient must be >= 0 mm^-1, got {}", scattering_mm_inv));
  }
}

}  // namespace

LayerReflectance kubelka_munk_layer(double absorption_mm_inv, double scattering_mm_inv, double thickness_mm) {
  require_coefficients(absorption_mm_inv, scattering_mm_inv);
  if (!(thickness_mm > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("layer thickness must be > 0 mm, got {}", thickness_mm));
  }
  const double mua = absorption_mm_inv, mus = scattering_mm_inv, d = thickness_mm;
  if (mua == 0) {
    // The limit μa → 0 of the formulas below: R = 2μs d / (1 + 2μs d), T = 1 − R.
    if (std::isinf(d)) return {mus > 0 ? 1.0 : 0.0, mus > 0 ? 0.0 : 1.0};
    const double sd = 2 * mus * d;
    return {sd / (1 + sd), 1 / (1 + sd)};
  }
  const double K = std::sqrt(2 * mua * (2 * mua + 4 * mus));
  const double beta = std::sqrt(2 * mua / (2 * mua + 4 * mus));
  if (std::isinf(d)) return {(1 - beta) / (1 + beta), 0.0};
  // docs/science.md §1.1 divided through by e^{Kd} so that thick layers do not overflow:
  // R = (1 − β²)(1 − e^{−2Kd}) / ((1 + β)² − (1 − β)² e^{−2Kd}), T = 4β e^{−Kd} / (same).
  const double one_minus_e2 = -std::expm1(-2 * K * d);
  const double denominator = 4 * beta + (1 - beta) * (1 - beta) * one_minus_e2;
  return {(1 - beta * beta) * one_minus_e2 / denominator, 4 * beta * std::exp(-K * d) / denominator};
}

double kubelka_munk_semi_infinite(double absorption_mm_inv, double scattering_mm_inv) {
  require_coefficients(absorption_mm_inv, scattering_mm_inv);
  if (absorption_mm_inv == 0) return scattering_mm_inv > 0 ? 1.0 : 0.0;
  const double beta = std::sqrt(2 * absorption_mm_inv / (2 * absorption_mm_inv + 4 * scattering_mm_inv));
  return (1 - beta) / (1 + beta);
}

LayerReflectance kubelka_munk_two_layer(const LayerReflectance& top, const LayerReflectance& bottom) {
  // Eq 2.24–2.27: inter-reflections between the layers summed as a geometric series.
  const double inter = 1 - top.reflectance * bottom.reflectance;
  if (inter <= 0) return {1.0, 0.0};  // two lossless, non-transmitting mirrors
  return {top.reflectance + top.transmittance * top.transmittance * bottom.reflectance / inter,
          top.transmittance * bottom.transmittance / inter};
}

Spectrum kubelka_munk_reflectance(const SkinParameters& skin, const WavelengthGrid& grid) {
  skin.validate();
  const Spectrum mua_epi = epidermis_absorption_mm_inv(skin.melanin_fraction, skin.eumelanin_share, grid);
  const Spectrum mua_derm = dermis_absorption_mm_inv(skin.blood_fraction, skin.oxygen_saturation, grid);
  // docs/science.md §1.1 Choice: the two-flux μs is 3/8 of μs' (km_scattering_factor).
  const Spectrum mus_epi = reduced_scattering_mm_inv(grid, skin.km_scattering_factor);
  const Spectrum mus_derm =
      reduced_scattering_mm_inv(grid, skin.km_scattering_factor * skin.dermis_scattering_scale);
  Spectrum out(grid);
  for (int i = 0; i < grid.size(); ++i) {
    const LayerReflectance epidermis =
        kubelka_munk_layer(mua_epi[i], mus_epi[i], skin.epidermis_thickness_mm);
    const LayerReflectance dermis{kubelka_munk_semi_infinite(mua_derm[i], mus_derm[i]), 0.0};
    out[i] = kubelka_munk_two_layer(epidermis, dermis).reflectance;
  }
  return out;
}

}  // namespace perfuse::spectral
