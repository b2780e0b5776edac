// perfuse/geometry/texel_curvature.h — Gaussian, mean and principal curvatures of a mesh (docs/science.md
// §5), per vertex and per texel of its UV layout: the bake behind `perfuse geo curvature`.
//
// Per vertex: the angle defect (gaussian_curvature.h), the cotangent Laplacian (mean_curvature.h) and
// k1, k2 from both (principal_curvatures.h). Per texel, two methods on the mesh's raster (texel_bake.h):
//   kMesh   the four per-vertex curvatures interpolated over the UV raster (bake_vertex_values.h): NaN
//           outside the charts and their gutter.
//   kImage  the geometry-image method (geometry_image_curvature.h): the positions rasterised without a
//           gutter, differentiated twice at scale sigma texels, then padded by padding + 1 texels
//           (dilate_map.h: the second differences leave the charts' border texels empty).
// Errors: a mesh without UVs (per texel): perfuse::Error naming the mesh.
#pragma once

#include <string>
#include <vector>

#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/texel_bake.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

// The curvatures' names, in the order of the columns and channels below.
inline const std::vector<std::string> kCurvatureNames = {"gaussian", "mean", "k1", "k2"};

// Input: `mesh` (#V vertices). Output: 4 columns of #V values (kCurvatureNames), per unit length
// (Gaussian: per unit area).
std::vector<std::vector<double>> vertex_curvatures(const Mesh& mesh);

// The bake's options and result (texel_bake.h); the map is width × height × 4: "gaussian", "mean", "k1",
// "k2".
using TexelCurvatureOptions = TexelBakeOptions;
using TexelCurvature = TexelBake;

// Input: `mesh` (#V vertices, with UVs). Output: the map and the raster's counts (see the top of this
// file). `vertex_curvature`: vertex_curvatures(mesh) when the caller has it already (kMesh); empty: made
// here.
TexelCurvature texel_curvature(const Mesh& mesh, const TexelCurvatureOptions& options,
                               const std::vector<std::vector<double>>& vertex_curvature = {});

}  // namespace perfuse::geometry
