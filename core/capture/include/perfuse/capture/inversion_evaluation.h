// perfuse/capture/inversion_evaluation.h — the thesis' evaluation of chromophore inversion (docs/science.md
// §3, thesis §3.4.2 and §3.5): a synthetic photo that samples (melanin, haemoglobin) between the LUT's cells,
// camera effects applied to it (docs/science.md §2.2), and relative errors against the truth, over (m, h) and
// as median / 95th percentile outside flagged pixels.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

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

// Where a skin table folds (docs/inversion.md "Where it folds"): `supersample`² points inside each of the
// table's cells (uniform in table indices, so in log melanin × log haemoglobin for log axes), each one's
// colour the table's RGB there (bilinear), normalised spherically, inverted through the table mesh.
struct FoldSurvey {
  double fold_fraction = 0;    // points whose colour has more than one distinct (m, h) in the table
  double folded_fraction = 0;  // points where the map's orientation is reversed (the rarer orientation)
  double melanin_onset = NAN;  // the lowest melanin of a fold point (NaN: none)
  double folded_onset = NAN;   // the lowest melanin of a folded point
  // Fold fraction per melanin column of the table (melanin_count − 1 cells), and the cells' melanin.
  std::vector<double> column_fraction, column_melanin;
  std::int64_t points = 0;
};
FoldSurvey survey_folds(const image::Map& lut, std::string_view source, int supersample = 2,
                        int nthreads = 0);

// The real-skin domain the fold survey covers by default: the range of the 50 NIST subjects fitted with
// the default preset (docs/skin_fit.md: melanin 0.045–0.219, haemoglobin 0.0054–0.0453), widened by a
// factor kRealSkinMargin at both ends.
inline constexpr double kRealSkinMargin = 1.5;
inline constexpr double kRealSkinMelanin[2] = {0.045 / kRealSkinMargin, 0.219 * kRealSkinMargin};
inline constexpr double kRealSkinHaemoglobin[2] = {0.0054 / kRealSkinMargin, 0.0453 * kRealSkinMargin};

// Truth maps for the fold study (`perfuse evaluate folds`): melanin rising log-linearly from
// melanin_range[0] to [1] along x and haemoglobin along y, with a smooth wobble, and where `structure`
// fine texture (±8 % over a few pixels) and marks (freckles: discs of radius 1.5–3 px at 1.8× the melanin
// around them; moles: radius 4–6 px at 3×, capped at the range's top) — real discontinuities. `marks`
// (optional) receives 1 inside a mark, 0 elsewhere.
struct FoldTruth {
  image::Map melanin, haemoglobin, shading, marks;
};
FoldTruth fold_truth_maps(int width, int height, const double melanin_range[2],
                          const double haemoglobin_range[2], bool structure, std::uint64_t seed = 7);

// Relative errors over every pixel with a truth (folds included): median and 95th percentile per
// chromophore, and the same over the `region` pixels (> 0.5) when given.
struct AllPixelErrors {
  image::Map melanin, haemoglobin;  // |x − truth| / truth (NaN where no truth or no value)
  double melanin_median = NAN, melanin_p95 = NAN, haemoglobin_median = NAN, haemoglobin_p95 = NAN;
  double region_melanin_median = NAN, region_melanin_p95 = NAN, region_haemoglobin_median = NAN,
         region_haemoglobin_p95 = NAN;
};
AllPixelErrors all_pixel_errors(const InversionMaps& maps, const image::Map& melanin_truth,
                                const image::Map& haemoglobin_truth, const image::Map* region = nullptr);

}  // namespace perfuse::capture
