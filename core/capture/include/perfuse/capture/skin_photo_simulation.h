// perfuse/capture/skin_photo_simulation.h — a synthetic cross-polarised photo of skin (docs/science.md §3 run
// forwards): per pixel, the Kubelka–Munk reflectance of its melanin and haemoglobin fractions exactly
// (no lookup table), through camera × light (Eq 3.6), times a shading factor, then the noise of Eq 3.12
// and n-bit quantisation. The ground truth for the inversion's evaluation and for the bundled sample.
#pragma once

#include <cstdint>

#include "perfuse/image/map.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/skin_parameters.h"

namespace perfuse::capture {

struct SkinPhotoOptions {
  // Scale: a perfect white diffuser at shading 1 gives G = exposure (of full scale), as the skin LUT is
  // scaled to G = 1 for it (perfuse/spectral/skin_lut.h).
  double exposure = 0.8;
  int bits = 16;             // quantisation, 1…16
  double noise_photon = 0;   // σp of Eq 3.12 (relative to full scale)
  double noise_thermal = 0;  // σt of Eq 3.12
  std::uint64_t seed = 1;
};

// `melanin`, `haemoglobin` (and `shading`, if given): one channel each, one size. Pixels whose melanin
// or haemoglobin is NaN (outside the subject) are black. Values outside [0, 1] throw
// Error(kInvalidArgument) naming the map and the pixel. The result is R, G, B in [0, 1], colour space
// "Raw" (camera RGB).
image::Map simulate_skin_photo(const image::Map& melanin, const image::Map& haemoglobin,
                               const image::Map* shading, const spectral::SkinParameters& skin,
                               const spectral::CameraResponse& filters, const SkinPhotoOptions& options = {},
                               int nthreads = 0);

}  // namespace perfuse::capture
