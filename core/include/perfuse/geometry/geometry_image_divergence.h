// perfuse/geometry/geometry_image_divergence.h — the thesis' geometry-image method (docs/science.md §5,
// thesis §8.3.2).
//
// Derivatives of a geometry image G are central differences in x (u) and y (v), each smoothed by a
// 1-D Gaussian of `sigma` texels in the orthogonal direction (sigma 0: no smoothing); first derivatives
// fall back to one-sided differences at a chart border (a NaN neighbour). Geometry images for this
// method are best made from a raster without padding (padding continues a chart with constant values).
// Derivatives are per UV unit: ∂/∂u = width · ∂/∂x, ∂/∂v = −height · ∂/∂y (rows run down, v up). The normal
// is n = normalise(Gu × Gv), the frame (t, b) is tangent_frame(n), and J = (Gu, Gv)⁺ (t, b) holds (∂u/∂t,
// ∂v/∂t; ∂u/∂b, ∂v/∂b).
#pragma once

#include "perfuse/image/map.h"

namespace perfuse::geometry {

struct GeometryImageOptions {
  double sigma = 1.0;  // orthogonal Gaussian smoothing of each derivative, in texels
};

// Inputs: rest, frame  W × H geometry images (channels X, Y, Z, as geometry_image makes them).
// Output: W × H, one channel "divergence": t · ∂ΔG/∂t + b · ∂ΔG/∂b with ΔG = frame − rest, the
// tangential divergence of the displacement (Eq 8.16–8.24). NaN where a stencil meets a NaN texel.
// The derivative is projected after differentiating, so the normal part of ΔG counts through the
// curvature (uniform scaling of a sphere gives 2(s − 1), not 0). Linear in ΔG: frames must be aligned
// (rigid motion removed) first, as the thesis does.
image::Map geometry_image_divergence(const image::Map& rest, const image::Map& frame,
                                     const GeometryImageOptions& options = {}, int nthreads = 0);

}  // namespace perfuse::geometry
