// perfuse/geometry/dilate_map.h — filling the gutters of a baked texture.
#pragma once

#include "perfuse/image/map.h"

namespace perfuse::geometry {

// Fills non-finite texels that have finite 8-neighbours with the mean of those neighbours, ring after
// ring, `radius` times (a texel is filled only from texels that were finite before its ring). Per
// channel. For textures baked through a raster with padding, this extends the padded gutter further.
void dilate_map(image::Map& map, int radius);

}  // namespace perfuse::geometry
