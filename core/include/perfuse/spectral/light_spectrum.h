// perfuse/spectral/light_spectrum.h — relative spectral power of a light on a wavelength grid.
#pragma once

#include <string>
#include <string_view>

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// Planck's law at `kelvin` (> 0, finite), relative: 1 at 560 nm.
Spectrum blackbody_spectrum(double kelvin, const WavelengthGrid& grid);

// A light given as the CLI's --light: "A" or "D65" (CIE, carried in the library), "blackbody:T" (T in
// K), or a CSV file `wavelength_nm,VALUE` ('#' comments; a file with several value columns takes
// "FILE:COLUMN"). Files on other grids are resampled linearly and `note` (when given) says so. Throws
// Error(kInvalidArgument) naming the light when it is unknown, does not cover the grid, or holds
// negative / NaN values.
Spectrum light_spectrum(std::string_view light, const WavelengthGrid& grid, std::string* note = nullptr);

}  // namespace perfuse::spectral
