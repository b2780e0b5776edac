// perfuse/geometry/mean_curvature.h — mean curvature of a mesh by the cotangent Laplacian (docs/science.md
// §5).
#pragma once

#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Inputs: mesh  #V vertices, #F polygons (fan-triangulated).
// Output: #V signed mean curvature H = (Δx · n) / 2 with Δx the cotangent Laplace–Beltrami operator on
// positions (mixed Voronoi areas) and n the area-weighted vertex normal, with the sign chosen so that a
// sphere whose faces wind counter-clockwise seen from outside has H = +1/R. At boundary vertices the
// value is a one-sided estimate. Units: 1 / length. A vertex with no area gets NaN.
std::vector<double> mean_curvature(const Mesh& mesh);

}  // namespace perfuse::geometry
