// perfuse/geometry/geometry_image_curvature.h — curvature of a geometry image (docs/science.md §5,
// Eq 8.6–8.15).
#pragma once

#include "perfuse/geometry/geometry_image_divergence.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

// Inputs: geometry  W × H geometry image (channels X, Y, Z). Output: W × H with channels "gaussian",
// "mean", "k1", "k2": E = Gu·Gu, F = Gu·Gv, G = Gv·Gv, L = Guu·n, M = Guv·n, N = Gvv·n,
// K = (LN − M²)/(EG − F²), H = (EN + GL − 2FM)/(2(EG − F²)), k1,2 = H ± sqrt(max(H² − K, 0)).
// n = normalise(Gu × Gv) sets the sign of H. Second derivatives: Guu, Gvv by the 3-point stencil with
// orthogonal Gaussian smoothing, Guv by the 4-corner stencil. NaN where a stencil meets a NaN texel.
image::Map geometry_image_curvature(const image::Map& geometry, const GeometryImageOptions& options = {},
                                    int nthreads = 0);

}  // namespace perfuse::geometry
