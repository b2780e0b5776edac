// perfuse/geometry/geometry_image.h — the geometry image G of thesis §8.2.2: XYZ positions per texel.
#pragma once

#include <vector>

#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

// Inputs: raster (W × H, from the mesh's UVs), positions #V by 3 (the mesh's, or a deformed frame's).
// Output: a W × H map with channels X, Y, Z (unit: the mesh's), NaN where no triangle maps to a texel.
image::Map geometry_image(const UvRaster& raster, const std::vector<Vec3>& positions, int nthreads = 0);

}  // namespace perfuse::geometry
