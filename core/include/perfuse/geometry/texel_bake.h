// perfuse/geometry/texel_bake.h — what the per-texel bakes of a mesh share (texel_divergence.h,
// texel_curvature.h; `perfuse geo divergence|curvature --per texel`): their methods, their options, the
// UV raster they start from and the raster's counts they report.
//
//   kMesh   per-vertex values interpolated over the raster (bake_vertex_values.h): the raster has
//           `padding` texels of gutter around each chart, NaN beyond.
//   kImage  the geometry-image method (geometry_image.h): the raster has no gutter (NaN outside the
//           charts, so the derivatives go one-sided at chart borders); the bake pads its result after.
// Errors: perfuse::Error(kInvalidArgument) for an unknown method name or a mesh without UVs.
#pragma once

#include <cstdint>
#include <string>

#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/image/map.h"

namespace perfuse::geometry {

enum class TexelMethod { kMesh, kImage };

// "mesh" or "image"; else Error(kInvalidArgument) naming `option`.
TexelMethod parse_texel_method(const std::string& text, const std::string& option = "--method");

struct TexelBakeOptions {
  int width = 2048, height = 2048;  // texels
  TexelMethod method = TexelMethod::kMesh;
  int padding = 2;     // gutter around each chart, texels
  double sigma = 1.0;  // kImage: the derivatives' scale, texels
};

struct TexelBake {
  image::Map map;  // width × height, the bake's channels
  // Of the mesh's UV raster (rasterize_uv.h): texels inside a chart, texels covered by more than one
  // chart, faces without UVs (left out).
  std::int64_t covered_texels = 0, overlapping_texels = 0;
  int faces_without_uvs = 0;
};

// The raster of `mesh`'s UV layout (#V vertices, with UVs), options.width × options.height texels, for a
// bake by options.method (see the top of this file). Without UVs: Error(kInvalidArgument) "<mesh_name>
// has no UVs (V vertices, F faces): <bake> needs a UV set", e.g. "the rest mesh", "per-texel divergence".
UvRaster texel_raster(const Mesh& mesh, const TexelBakeOptions& options, const std::string& mesh_name,
                      const std::string& bake);

// A bake's result: `map` and the raster's counts.
TexelBake texel_bake(const UvRaster& raster, image::Map map);

}  // namespace perfuse::geometry
