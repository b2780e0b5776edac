// perfuse/spectral/tristimulus.h — CIE 1931 XYZ of a reflectance under a light, through the 2° observer
// (carried in the library; CIE 015:2018).
#pragma once

#include <array>

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// X, Y, Z = Σ R L x̄ / Σ L ȳ (and likewise for Y, Z) over the grid: Y = 1 for a perfect white reflector.
// `reflectance` and `light` share one grid inside 360–830 nm.
std::array<double, 3> tristimulus_xyz(const Spectrum& reflectance, const Spectrum& light);

// Chromaticity (x, y) of an XYZ triple.
std::array<double, 2> chromaticity_xy(const std::array<double, 3>& xyz);

}  // namespace perfuse::spectral
