// monte_carlo_reflectance.cpp — the docs/science.md §1 skin through monte_carlo(); the contract is in
// perfuse/spectral/monte_carlo_reflectance.h.
#include "perfuse/spectral/monte_carlo_reflectance.h"

#include <limits>

#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/scattering.h"

namespace perfuse::spectral {

std::vector<LayeredSlab> skin_slabs(const SkinParameters& skin, const WavelengthGrid& grid) {
  skin.validate();
  const Spectrum mua_epi = epidermis_absorption_mm_inv(skin.melanin_fraction, skin.eumelanin_share, grid);
  const Spectrum mua_derm = dermis_absorption_mm_inv(skin.blood_fraction, skin.oxygen_saturation, grid);
  // docs/science.md §1: μs = μs' / (1 − g); the dermis scatters dermis_scattering_scale as much.
  const Spectrum mus_epi = scattering_mm_inv(reduced_scattering_mm_inv(grid), skin.anisotropy);
  const Spectrum mus_derm =
      scattering_mm_inv(reduced_scattering_mm_inv(grid, skin.dermis_scattering_scale), skin.anisotropy);
  std::vector<LayeredSlab> slabs(grid.size());
  for (int i = 0; i < grid.size(); ++i) {
    LayeredSlab& slab = slabs[i];
    slab.layers = {
        {skin.refractive_index, mua_epi[i], mus_epi[i], skin.anisotropy, skin.epidermis_thickness_mm},
        {skin.refractive_index, mua_derm[i], mus_derm[i], skin.anisotropy,
         std::numeric_limits<double>::infinity()}};
  }
  return slabs;
}

Spectrum monte_carlo_reflectance(const SkinParameters& skin, const WavelengthGrid& grid,
                                 const MonteCarloOptions& options, Spectrum* stderr_out) {
  const std::vector<LayeredSlab> slabs = skin_slabs(skin, grid);
  Spectrum out(grid);
  if (stderr_out) *stderr_out = Spectrum(grid);
  for (int i = 0; i < grid.size(); ++i) {
    MonteCarloOptions run = options;
    run.seed = options.seed + static_cast<std::uint64_t>(i);
    const MonteCarloResult result = monte_carlo(slabs[i], run);
    out[i] = result.diffuse_reflectance;
    if (stderr_out) (*stderr_out)[i] = result.diffuse_reflectance_stderr;
  }
  return out;
}

}  // namespace perfuse::spectral
