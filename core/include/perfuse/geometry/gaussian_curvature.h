// perfuse/geometry/gaussian_curvature.h — Gaussian curvature of a mesh by the angle defect (docs/science.md
// §5).
#pragma once

#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Inputs: mesh  #V vertices, #F polygons (fan-triangulated).
// Output: #V pointwise Gaussian curvature K = (2π − Σ angles) / A_mixed, with A_mixed the mixed Voronoi
// area of Meyer et al. (2003); at boundary vertices (see boundary_vertices.h) 2π becomes π, a
// one-sided estimate. Units: 1 / length². A vertex with no area gets NaN.
std::vector<double> gaussian_curvature(const Mesh& mesh);

}  // namespace perfuse::geometry
