// perfuse/geometry/texel_divergence.h — the surface divergence of a deformed frame relative to its rest
// mesh (docs/science.md §5, §6), per texel of the rest mesh's UV layout: the bake behind `perfuse geo
// divergence --per texel` and the C API's perfuse_divergence_per_texel.
//
// Two methods, on the rest mesh's raster (texel_bake.h):
//   kMesh   the per-vertex divergence (surface_divergence.h) interpolated over the UV raster
//           (bake_vertex_values.h): NaN outside the charts and their gutter.
//   kImage  the geometry-image method (geometry_image_divergence.h): the rest and frame positions
//           rasterised without a gutter (NaN outside, so the derivatives go one-sided at chart borders),
//           differentiated at scale sigma texels, then padded by `padding` texels (dilate_map.h).
// Errors: a rest mesh without UVs, a frame of another topology: perfuse::Error naming the mesh.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/texel_bake.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

using TexelDivergenceMethod = TexelMethod;  // the bake's methods (texel_bake.h)

// "mesh" or "image"; else Error(kInvalidArgument) naming `option` (parse_texel_method).
inline TexelDivergenceMethod parse_texel_divergence_method(const std::string& text,
                                                           const std::string& option = "--method") {
  return parse_texel_method(text, option);
}

// The bake's options and result (texel_bake.h); the map is width × height × 1 "divergence", unit "1".
using TexelDivergenceOptions = TexelBakeOptions;
using TexelDivergence = TexelBake;

// Inputs: `rest` (#V vertices, with UVs), `frame_positions` (#V by 3, the rest's topology) and
// `vertex_divergence` (#V, DivergenceOperator::apply of the frame; used by kMesh). Output: the map and the
// raster's counts.
TexelDivergence texel_divergence(const Mesh& rest, const std::vector<Vec3>& frame_positions,
                                 const std::vector<double>& vertex_divergence,
                                 const TexelDivergenceOptions& options);

// The kMesh bake over a raster made once (rasterize_uv of the rest mesh): `vertex_divergence` (#V) →
// raster.width × raster.height × 1 "divergence", unit "1".
inline image::Map texel_divergence(const UvRaster& raster, const std::vector<double>& vertex_divergence) {
  image::Map map = bake_vertex_values(raster, {vertex_divergence}, {"divergence"});
  map.set_unit("1");
  return map;
}

}  // namespace perfuse::geometry
