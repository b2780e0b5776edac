// perfuse/capture/inversion_evaluation.h — the thesis' evaluation of chromophore inversion (docs/science.md
// §3, thesis §3.4.2 and §3.5): a synthetic photo that samples (melanin, haemoglobin) between the LUT's cells,
// camera effects applied to it (docs/science.md §2.2), and relative errors against the truth, over (m, h) and
// as median / 95th percentile outside flagged pixels.
#pragma once

#include <cstdint>
#include <string>

#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/map.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_parameters.h"

namespace perfuse::capture {

// The skin model evaluated on axes `factor` times finer than the LUT's (same ranges and spacing), through
// the same camera × light: pixel (x, y) is (melanin_axis.value(x), haemoglobin_axis.value(y)) of the fine
// axes. `photo` is scaled like the LUT (white diffuser G = 1).
struct SupersampledSkinImage {
  image::Map photo, melanin, haemoglobin;
  spectral::LutAxis melanin_axis, haemoglobin_axis;
};
SupersampledSkinImage supersampled_skin_image(const spectral::SkinLutAxes& axes, spectral::SkinModel model,
                                              const spectral::SkinParameters& skin,
                                              const spectral::CameraResponse& filters, int factor);

// Camera effects on a linear photo (docs/science.md §2.2): first × `exposure` (so the brightest channel sits
// below full scale), then the effect, then ÷ `exposure` again.
struct CameraEffect {
  std::string name = "ideal";
  int bits = 0;            // 0: float (no quantisation); else n-bit quantisation with clamping
  int jpeg_quality = 0;    // > 0: 8 bit, then JPEG through OpenImageIO at this quality
  double gamma_delta = 0;  // encoded with 1/2.2, decoded with 2.2 + δ (Eq 3.11), when `gamma`
  bool gamma = false;
  double noise_photon = 0, noise_thermal = 0;  // Eq 3.12 on the RGGB mosaic, then bilinear demosaic
  std::uint64_t seed = 1;
};
// `scratch` is a file path the JPEG round trip may use (written atomically, left in place).
image::Map apply_camera_effect(const image::Map& photo, const CameraEffect& effect, double exposure,
                               const std::string& scratch);

// Relative errors |x − truth| / truth per pixel (NaN where flagged: confidence < 1, or no truth), and their
// median and 95th percentile over the unflagged pixels.
struct InversionErrors {
  image::Map melanin, haemoglobin;  // one channel each, the photo's size
  double melanin_median = NAN, melanin_p95 = NAN, haemoglobin_median = NAN, haemoglobin_p95 = NAN;
  double flagged_fraction = 0;  // of the pixels with a truth
};
InversionErrors inversion_errors(const InversionMaps& maps, const image::Map& melanin_truth,
                                 const image::Map& haemoglobin_truth);

}  // namespace perfuse::capture
