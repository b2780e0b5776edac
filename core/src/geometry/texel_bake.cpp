// What the per-texel bakes share (perfuse/geometry/texel_bake.h).
#include "perfuse/geometry/texel_bake.h"

#include <utility>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::geometry {

TexelMethod parse_texel_method(const std::string& text, const std::string& option) {
  if (text == "mesh") return TexelMethod::kMesh;
  if (text == "image") return TexelMethod::kImage;
  throw Error(ErrorCode::kInvalidArgument, fmt::format("{} \"{}\" is not one of mesh, image", option, text));
}

UvRaster texel_raster(const Mesh& mesh, const TexelBakeOptions& options, const std::string& mesh_name,
                      const std::string& bake) {
  if (!mesh.has_uvs()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} has no UVs ({} vertices, {} faces): {} needs a UV set", mesh_name,
                            mesh.vertex_count(), mesh.face_count(), bake));
  }
  // The geometry-image method differentiates G: it wants the charts without padding, and the result is
  // padded afterwards.
  return rasterize_uv(mesh, options.width, options.height,
                      {options.method == TexelMethod::kImage ? 0 : options.padding});
}

TexelBake texel_bake(const UvRaster& raster, image::Map map) {
  TexelBake result;
  result.map = std::move(map);
  result.covered_texels = raster.covered_texels;
  result.overlapping_texels = raster.overlapping_texels;
  result.faces_without_uvs = raster.faces_without_uvs;
  return result;
}

}  // namespace perfuse::geometry
