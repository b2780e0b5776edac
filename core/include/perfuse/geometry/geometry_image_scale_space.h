// perfuse/geometry/geometry_image_scale_space.h — scale space of a geometry image (thesis §8.3.1).
//
// One level smooths G with a Gaussian of `sigma` in the geometry's own units (cm for the ICT face),
// measured on the tangent plane: texel q contributes to texel p with weight exp(−|P_p (G(q) − G(p))|² /
// (2 sigma²)), P_p the projection on p's tangent plane (normal from central differences of G). So the
// kernel is isotropic on the surface and anisotropic in the image wherever the UV map stretches. Texels
// within `max_radius` texels are visited (the kernel is cut at 3 sigma, or at max_radius where the texels
// are coarser than sigma / max_radius · 3). NaN texels neither receive nor give. Repeating a level of
// sigma acts as one of √2 sigma (checked in the tests on a height field).
#pragma once

#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::geometry {

struct ScaleSpaceOptions {
  double sigma = 0.1;   // per level, in the units of the geometry image (> 0)
  int max_radius = 12;  // texels (1..64)
};

// Inputs: geometry  W × H geometry image (channels X, Y, Z). Output: the smoothed W × H image.
image::Map smooth_geometry_image(const image::Map& geometry, const ScaleSpaceOptions& options = {},
                                 int nthreads = 0);

// Output: `levels` + 1 images: the input, then each level smoothed once more. Metrics per level come
// from geometry_image_curvature / geometry_image_divergence on each.
std::vector<image::Map> geometry_image_scale_space(const image::Map& geometry, int levels,
                                                   const ScaleSpaceOptions& options = {}, int nthreads = 0);

}  // namespace perfuse::geometry
