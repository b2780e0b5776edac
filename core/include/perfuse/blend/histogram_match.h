// perfuse/blend/histogram_match.h — exact local histogram matching, the reference method (docs/science.md §4,
// Eq 4.1–4.2).
//
// For each pixel p, with S the source's and Dj the targets' valid values in the disc of radius r
// around p (mirrored borders, as perfuse/blend/disc_statistics.h):
//
//   u = F_S(p_S) = (#{s < p_S} + ½ #{s = p_S}) / |S|          (mid-rank: the empirical CDF at p_S)
//   p_D = Σ wj Fj⁻¹(u),  Fj⁻¹(u) = the sorted Dj at position u·|Dj| − ½, linearly interpolated
//                                  (clamped to the first and last)
//
// so matching a map to itself is the identity. O(r²) per pixel: the reference, not the hot path.
#pragma once

#include <vector>

#include "perfuse/blend/gaussian_match.h"
#include "perfuse/image/map.h"

namespace perfuse::blend {

// Same inputs, options, output and errors as gaussian_match (sigma_floor is unused). Pixels whose
// source value is excluded, or whose disc holds no valid value in some target, are NaN.
image::Map histogram_match(const image::Map& source, const std::vector<const image::Map*>& targets,
                           const std::vector<double>& weights, const MatchOptions& options, int nthreads = 0);

}  // namespace perfuse::blend
