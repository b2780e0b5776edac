// perfuse/geometry/principal_curvatures.h — principal curvatures from Gaussian and mean curvature.
#pragma once

#include <array>
#include <vector>

namespace perfuse::geometry {

// Inputs: gaussian, mean  #N values each (the same elements). Output: #N by 2 (k1, k2) = H ± sqrt(H² − K)
// (docs/science.md §5, Eq 8.15), k1 ≥ k2; where H² < K by discretisation error the root is taken as 0.
std::vector<std::array<double, 2>> principal_curvatures(const std::vector<double>& gaussian,
                                                        const std::vector<double>& mean);

}  // namespace perfuse::geometry
