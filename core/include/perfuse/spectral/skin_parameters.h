// perfuse/spectral/skin_parameters.h — the structural and chromophore parameters of the two-layer skin
// model (docs/science.md §1), with units in their names and the defaults of docs/science.md §1.
#pragma once

#include <string>

namespace perfuse::spectral {

struct SkinParameters {
  double melanin_fraction = 0.05;        // Cm, epidermal melanin volume fraction, [0, 1]
  double eumelanin_share = 0.7;          // βm, eumelanin share of the melanin, [0, 1] (a Choice)
  double blood_fraction = 0.02;          // Ch, dermal blood (haemoglobin) volume fraction, [0, 1]
  double oxygen_saturation = 0.75;       // γ, [0, 1] (a Choice)
  double epidermis_thickness_mm = 0.25;  // > 0; the dermis below is semi-infinite
  double refractive_index = 1.4;         // tissue (both layers); outside is 1.0, >= 1
  double anisotropy = 0.8;               // Henyey–Greenstein g in both layers, [0, 1) (a Choice)
  double dermis_scattering_scale = 0.5;  // μs'_derm = scale · μs' (0.5: halved), > 0
  // Kubelka–Munk only: the two-flux scattering μs = factor · μs' (docs/science.md §1.1 Choice: 3/8), > 0.
  double km_scattering_factor = 0.375;

  // The thesis' values (the defaults above).
  static SkinParameters thesis() { return {}; }
  // Throws Error(kInvalidArgument) naming the first bad parameter, e.g.
  // "melanin fraction must be in [0, 1], got 1.3". NaN is always rejected.
  void validate() const;
  // "melanin_fraction=0.05 eumelanin_share=0.7 ..." for file metadata; without the two chromophore
  // fractions when `with_chromophores` is false (a lookup table's axes give them).
  std::string to_string(bool with_chromophores = true) const;
};

}  // namespace perfuse::spectral
