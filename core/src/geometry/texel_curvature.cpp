// Curvatures per vertex and per texel (perfuse/geometry/texel_curvature.h).
#include "perfuse/geometry/texel_curvature.h"

#include <utility>

#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_curvature.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/principal_curvatures.h"

namespace perfuse::geometry {

std::vector<std::vector<double>> vertex_curvatures(const Mesh& mesh) {
  std::vector<std::vector<double>> columns;
  columns.push_back(gaussian_curvature(mesh));
  columns.push_back(mean_curvature(mesh));
  const auto k = principal_curvatures(columns[0], columns[1]);
  columns.emplace_back(k.size());
  columns.emplace_back(k.size());
  for (std::size_t i = 0; i < k.size(); ++i) {
    columns[2][i] = k[i][0];
    columns[3][i] = k[i][1];
  }
  return columns;
}

TexelCurvature texel_curvature(const Mesh& mesh, const TexelCurvatureOptions& options,
                               const std::vector<std::vector<double>>& vertex_curvature) {
  const UvRaster raster = texel_raster(mesh, options, "the mesh", "per-texel curvature");
  if (options.method == TexelMethod::kMesh) {
    const auto& columns = vertex_curvature.empty() ? vertex_curvatures(mesh) : vertex_curvature;
    return texel_bake(raster, bake_vertex_values(raster, columns, kCurvatureNames));
  }
  image::Map map = geometry_image_curvature(geometry_image(raster, mesh.positions), {options.sigma});
  dilate_map(map, options.padding + 1);  // second differences leave the border texels empty
  return texel_bake(raster, std::move(map));
}

}  // namespace perfuse::geometry
