// perfuse/blend/gaussian_match.h — local histogram matching under the Gaussian approximation (docs/science.md
// §4, Eq 4.12, with several targets as Eq 4.2 makes of Gaussians: F⁻¹ = Σ wj Fj⁻¹ is the Gaussian of mean Σ
// wj μj and standard deviation Σ wj σj).
//
//   H(p) = Σ wj μj(p) + (Σ wj σj(p)) / σn(p) · (Hn(p) − μn(p))
//
// with μ, σ the disc statistics (perfuse/blend/disc_statistics.h) of radius r. This is Eq 4.15 at full
// resolution: the appearance rig (perfuse/rig) evaluates the same expression from stored scale and bias.
#pragma once

#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::blend {

struct MatchOptions {
  int radius = 16;  // disc radius r in pixels
  // σn guard: where the source's local standard deviation is at or below this (flat regions), the
  // ratio σ/σn divides by the floor instead; a floor of 0 makes the ratio 1 where σn is exactly 0
  // (there Hn − μn is 0 too, so H is the targets' local mean). Must be >= 0.
  double sigma_floor = 0.0;
  // Optional W × H × 1 mask (nullptr: none); pixels where it is <= 0 (and non-finite values) are
  // excluded from every local statistic, and are NaN in the result.
  const image::Map* mask = nullptr;
};

// σ_target / σ_source with the guard of MatchOptions::sigma_floor.
inline double local_scale(double sigma_target, double sigma_source, double sigma_floor) {
  const double denominator = sigma_source > sigma_floor ? sigma_source : sigma_floor;
  return denominator > 0 ? sigma_target / denominator : 1.0;
}

// source: W × H × C (the neutral Hn); targets: k maps, each W × H × C (the expressions, aligned to the
// source); weights: k weights (used as given: Eq 4.2 expects Σ wj = 1). Returns W × H × C, tagged like
// the source. Throws Error(kInvalidArgument) naming the target whose size or channel count differs,
// for k = 0, for a weight count other than k, or for a non-finite weight.
image::Map gaussian_match(const image::Map& source, const std::vector<const image::Map*>& targets,
                          const std::vector<double>& weights, const MatchOptions& options, int nthreads = 0);

}  // namespace perfuse::blend
