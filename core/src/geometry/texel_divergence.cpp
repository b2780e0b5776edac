// Per-texel surface divergence by either method (perfuse/geometry/texel_divergence.h).
#include "perfuse/geometry/texel_divergence.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_divergence.h"

namespace perfuse::geometry {

TexelDivergenceMethod parse_texel_divergence_method(const std::string& text, const std::string& option) {
  if (text == "mesh") return TexelDivergenceMethod::kMesh;
  if (text == "image") return TexelDivergenceMethod::kImage;
  throw Error(ErrorCode::kInvalidArgument, fmt::format("{} \"{}\" is not one of mesh, image", option, text));
}

TexelDivergence texel_divergence(const Mesh& rest, const std::vector<Vec3>& frame_positions,
                                 const std::vector<double>& vertex_divergence,
                                 const TexelDivergenceOptions& options) {
  if (!rest.has_uvs()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("the rest mesh has no UVs ({} vertices, {} faces): per-texel divergence needs a "
                            "UV set",
                            rest.vertex_count(), rest.face_count()));
  }
  // The geometry-image method differentiates G: it wants the charts without padding, and the result is
  // padded afterwards.
  const bool image_method = options.method == TexelDivergenceMethod::kImage;
  const UvRaster raster =
      rasterize_uv(rest, options.width, options.height, {image_method ? 0 : options.padding});
  TexelDivergence result;
  if (image_method) {
    result.map = geometry_image_divergence(geometry_image(raster, rest.positions),
                                           geometry_image(raster, frame_positions), {options.sigma});
    dilate_map(result.map, options.padding);
    result.map.set_unit("1");
  } else {
    result.map = texel_divergence(raster, vertex_divergence);
  }
  result.covered_texels = raster.covered_texels;
  result.overlapping_texels = raster.overlapping_texels;
  result.faces_without_uvs = raster.faces_without_uvs;
  return result;
}

}  // namespace perfuse::geometry
