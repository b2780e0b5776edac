// Per-texel surface divergence by either method (perfuse/geometry/texel_divergence.h).
#include "perfuse/geometry/texel_divergence.h"

#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_divergence.h"

namespace perfuse::geometry {

TexelDivergence texel_divergence(const Mesh& rest, const std::vector<Vec3>& frame_positions,
                                 const std::vector<double>& vertex_divergence,
                                 const TexelDivergenceOptions& options) {
  const UvRaster raster = texel_raster(rest, options, "the rest mesh", "per-texel divergence");
  if (options.method == TexelMethod::kMesh)
    return texel_bake(raster, texel_divergence(raster, vertex_divergence));
  image::Map map = geometry_image_divergence(geometry_image(raster, rest.positions),
                                             geometry_image(raster, frame_positions), {options.sigma});
  dilate_map(map, options.padding);
  map.set_unit("1");
  return texel_bake(raster, std::move(map));
}

}  // namespace perfuse::geometry
