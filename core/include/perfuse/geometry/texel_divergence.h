// perfuse/geometry/texel_divergence.h — the surface divergence of a deformed frame relative to its rest
// mesh (docs/science.md §5, §6), per texel of the rest mesh's UV layout: the bake behind `perfuse geo
// divergence --per texel` and the C API's perfuse_divergence_per_texel.
//
// Two methods:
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
#include "perfuse/image/map.h"

namespace perfuse::geometry {

enum class TexelDivergenceMethod { kMesh, kImage };

// "mesh" or "image"; else Error(kInvalidArgument) naming `option`.
TexelDivergenceMethod parse_texel_divergence_method(const std::string& text,
                                                    const std::string& option = "--method");

struct TexelDivergenceOptions {
  int width = 2048, height = 2048;  // texels
  TexelDivergenceMethod method = TexelDivergenceMethod::kMesh;
  int padding = 2;     // gutter around each chart, texels
  double sigma = 1.0;  // kImage: the derivative's scale, texels
};

struct TexelDivergence {
  image::Map map;  // width × height × 1 "divergence", unit "1"
  // Of the rest mesh's UV raster (rasterize_uv.h): texels inside a chart, texels covered by more than one
  // chart, faces without UVs (left out).
  std::int64_t covered_texels = 0, overlapping_texels = 0;
  int faces_without_uvs = 0;
};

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
