// perfuse/geometry/divergence_fit.h — the geometric haemoglobin model's fit (docs/science.md §6).
//
// Per texel, with x_f the predictor change (surface divergence, or Gaussian curvature as the
// alternative) and y_f the haemoglobin change of frame f, both relative to the first frame given:
//   β = Σ_f x_f y_f / Σ_f x_f²   (a line through the origin: the relation is between differentials)
// the Pearson correlation r of (x_f, y_f) per texel, and per frame the reconstruction error of
// H_f = H_0 + β x_f (RMS over the fitted texels).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::geometry {

struct DivergenceFitOptions {
  // x_f and y_f are taken relative to frame 0 of the sequence: x_f = predictor_f − predictor_0 (0 when
  // the predictor maps were computed against frame 0, as `perfuse geo divergence` does) and
  // y_f = H_f − H_0. False: the maps are already changes and are used as given.
  bool relative_to_first_frame = true;
  // Texels whose Σ x_f² is at most this get β = 0 and r = NaN (no deformation there to learn from).
  double min_sum_x2 = 1e-12;
};

struct DivergenceFit {
  image::Map beta;                       // W × H, channel "beta"  (haemoglobin unit per unit divergence)
  image::Map pearson;                    // W × H, channel "pearson" (NaN where undefined)
  std::vector<double> frame_rms_error;   // #frames RMS of y_f − β x_f over the fitted texels
  std::vector<double> frame_rms_change;  // #frames RMS of y_f (the error of predicting no change)
  std::int64_t fitted_texels = 0;  // texels with finite data in every frame and Σ x² above the minimum
};

// Streaming form, for sequences that do not fit in memory (150 frames of 2048² are 5 GB): add the frames
// one by one (the first one added is frame 0), then finish() gives β and r; the reconstruction error of a
// frame needs a second pass over the frames with frame_rms_error(). Memory: 48 bytes per texel.
class DivergenceFitAccumulator {
 public:
  explicit DivergenceFitAccumulator(const DivergenceFitOptions& options = {}) : options_(options) {}
  // predictor, haemoglobin: single-channel W × H maps (the first frame sets W × H). Throws
  // Error(kInvalidArgument) naming the frame (by the order of adding) and the sizes that disagree.
  void add(const image::Map& predictor, const image::Map& haemoglobin, int nthreads = 0);
  int frame_count() const { return frames_; }
  // β, r and fitted_texels (frame_rms_error and frame_rms_change left empty). Needs at least 2 frames.
  DivergenceFit finish(int nthreads = 0) const;
  // The RMS of y − β x and of y over the fitted texels of `fit`, for one frame (y, x relative to frame 0
  // as in the fit).
  std::array<double, 2> frame_rms_error(const DivergenceFit& fit, const image::Map& predictor,
                                        const image::Map& haemoglobin) const;

 private:
  void check(const image::Map& predictor, const image::Map& haemoglobin, int frame) const;
  DivergenceFitOptions options_;
  int width_ = 0, height_ = 0, frames_ = 0;
  std::vector<float> x0_, y0_;               // frame 0, per texel
  std::vector<std::array<double, 5>> sums_;  // Σx, Σy, Σxx, Σyy, Σxy per texel
  std::vector<char> finite_;                 // no NaN so far
};

// Inputs: predictor, haemoglobin  #frames single-channel W × H maps each (the same size everywhere, at
// least 2 frames). NaN in any frame drops the texel (β NaN). Throws Error(kInvalidArgument) naming the
// frame and sizes that disagree.
DivergenceFit divergence_fit(const std::vector<image::Map>& predictor,
                             const std::vector<image::Map>& haemoglobin,
                             const DivergenceFitOptions& options = {}, int nthreads = 0);

}  // namespace perfuse::geometry
