// perfuse/geometry/rasterize_uv.h — which surface point every texel of a texture shows.
//
// Texel (x, y) of a width × height texture is centred at u = (x + 0.5) / width, v = 1 − (y + 0.5) / height
// (row 0 at the top, v up, as OBJ and every renderer have it). A texel whose centre lies inside a UV
// triangle (of the fan triangulation of each polygon) maps to that triangle and its barycentric
// coordinates. Seam-aware padding: a texel outside every triangle but within `padding` texels of one
// maps to the nearest triangle at the closest point on it (barycentrics clamped to the triangle), so
// values baked through the raster continue each chart past its own border with that chart's own
// surface values — bilinear and mip-mapped lookups near a seam then never blend in the background or
// the chart across the seam.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

struct UvRasterOptions {
  int padding = 2;  // gutter width in texels (0: covered texels only)
};

struct UvRaster {
  int width = 0, height = 0;
  std::vector<int> texel_triangle;                      // #texels (row-major, y down): triangle or -1
  std::vector<std::array<float, 3>> texel_barycentric;  // #texels barycentric coordinates in that triangle
  std::vector<std::uint8_t> texel_inside;               // #texels 1 inside a triangle, 0 padding or empty
  std::vector<std::array<int, 3>> triangle_vertices;    // #T by 3 vertex indices
  std::vector<int> triangle_face;                       // #T polygon of each triangle
  std::int64_t covered_texels = 0, padded_texels = 0;
  // Texels strictly inside more than one triangle (overlapping UV charts), counted once per extra
  // triangle; the texel goes to the triangle it is deepest inside (largest smallest barycentric).
  std::int64_t overlapping_texels = 0;
  int faces_without_uvs = 0;        // skipped
  int degenerate_uv_triangles = 0;  // zero UV area, skipped
};

// Inputs: mesh with UVs (Error(kInvalidArgument) naming the mesh when it has none at all), texture
// width and height (positive). Output: the raster.
UvRaster rasterize_uv(const Mesh& mesh, int width, int height, const UvRasterOptions& options = {});

}  // namespace perfuse::geometry
