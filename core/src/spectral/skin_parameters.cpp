// skin_parameters.cpp — validation of the skin model's parameters; the contract is in
// perfuse/spectral/skin_parameters.h.
#include "perfuse/spectral/skin_parameters.h"

#include <fmt/format.h>

#include <cmath>

#include "perfuse/base/error.h"

namespace perfuse::spectral {

namespace {

void require_fraction(double value, const char* name) {
  if (!(value >= 0 && value <= 1)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{} must be in [0, 1], got {}", name, value));
  }
}

void require_positive(double value, const char* name, const char* unit) {
  if (!(value > 0) || !std::isfinite(value)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{} must be > 0{}, got {}", name, unit, value));
  }
}

}  // namespace

void SkinParameters::validate() const {
  require_fraction(melanin_fraction, "melanin fraction");
  require_fraction(eumelanin_share, "eumelanin share");
  require_fraction(blood_fraction, "blood (haemoglobin) fraction");
  require_fraction(oxygen_saturation, "oxygen saturation");
  require_positive(epidermis_thickness_mm, "epidermis thickness", " mm");
  if (!(refractive_index >= 1) || !std::isfinite(refractive_index)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("refractive index must be >= 1, got {}", refractive_index));
  }
  if (!(anisotropy >= 0 && anisotropy < 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("anisotropy g must be in [0, 1), got {}", anisotropy));
  }
  require_positive(dermis_scattering_scale, "dermis scattering scale", "");
  require_positive(km_scattering_factor, "Kubelka-Munk scattering factor", "");
}

std::string SkinParameters::to_string(bool with_chromophores) const {
  const std::string structure = fmt::format(
      "eumelanin_share={} oxygen_saturation={} epidermis_thickness_mm={} refractive_index={} anisotropy={} "
      "dermis_scattering_scale={} km_scattering_factor={}",
      eumelanin_share, oxygen_saturation, epidermis_thickness_mm, refractive_index, anisotropy,
      dermis_scattering_scale, km_scattering_factor);
  if (!with_chromophores) return structure;
  return fmt::format("melanin_fraction={} blood_fraction={} {}", melanin_fraction, blood_fraction, structure);
}

}  // namespace perfuse::spectral
