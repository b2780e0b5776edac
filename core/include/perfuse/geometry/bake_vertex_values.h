// perfuse/geometry/bake_vertex_values.h — per-vertex values as a texture, through a UV raster.
#pragma once

#include <string>
#include <vector>

#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

// Inputs:
//   raster    from rasterize_uv (W × H texels)
//   values    #V by C values per vertex, channel-major: values[c][v]
//   names     C channel names
// Output: `dst` a W × H × C map (allocated when empty, else checked): each texel the barycentric
// interpolation of its triangle's vertex values; NaN where no triangle maps to the texel.
void bake_vertex_values(image::Map& dst, const UvRaster& raster,
                        const std::vector<std::vector<double>>& values, const std::vector<std::string>& names,
                        int nthreads = 0);
image::Map bake_vertex_values(const UvRaster& raster, const std::vector<std::vector<double>>& values,
                              const std::vector<std::string>& names, int nthreads = 0);

// The same for per-face values (#F, constant over each polygon): values[c][f].
image::Map bake_face_values(const UvRaster& raster, const std::vector<std::vector<double>>& values,
                            const std::vector<std::string>& names, int nthreads = 0);

}  // namespace perfuse::geometry
