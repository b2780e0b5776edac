// perfuse/spectral/monte_carlo_reflectance.h — the skin model of docs/science.md §1 run through
// monte_carlo(): epidermis (thickness from the parameters) over a semi-infinite dermis, both of index n, air
// above; μs = μs' / (1 − g) in each layer.
#pragma once

#include <vector>

#include "perfuse/spectral/monte_carlo.h"
#include "perfuse/spectral/skin_parameters.h"
#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// One slab per grid wavelength. Validates `skin`.
std::vector<LayeredSlab> skin_slabs(const SkinParameters& skin, const WavelengthGrid& grid);

// Diffuse reflectance Rd (specular excluded) per wavelength, with `options.photons` photons each; the
// seed of wavelength i is options.seed + i. `stderr_out`, when given, gets the standard errors.
// options.progress advances by one unit per chunk over all wavelengths.
Spectrum monte_carlo_reflectance(const SkinParameters& skin, const WavelengthGrid& grid,
                                 const MonteCarloOptions& options, Spectrum* stderr_out = nullptr);

}  // namespace perfuse::spectral
