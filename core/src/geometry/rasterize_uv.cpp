#include "perfuse/geometry/rasterize_uv.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

namespace {

struct Point {
  double x, y;
};

// Barycentric coordinates of p in triangle (a, b, c), with twice its signed area `area2`.
std::array<double, 3> barycentric(const Point& p, const Point& a, const Point& b, const Point& c,
                                  double area2) {
  const double w0 = ((b.x - p.x) * (c.y - p.y) - (c.x - p.x) * (b.y - p.y)) / area2;
  const double w1 = ((c.x - p.x) * (a.y - p.y) - (a.x - p.x) * (c.y - p.y)) / area2;
  return {w0, w1, 1 - w0 - w1};
}

// The closest point to p on segment (a, b), as the parameter along it.
double segment_parameter(const Point& p, const Point& a, const Point& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, length2 = dx * dx + dy * dy;
  if (length2 <= 0) return 0;
  return std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / length2, 0.0, 1.0);
}

// The texture size (positive, at most 2^30 texels), the padding (>= 0) and the mesh's UVs.
void check_raster_inputs(const Mesh& mesh, int width, int height, const UvRasterOptions& options) {
  check_mesh(mesh, "mesh");
  if (width <= 0 || height <= 0 || std::int64_t(width) * height > (std::int64_t(1) << 30)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("rasterize_uv: texture size {} x {} must be positive and at most 2^30 texels",
                            width, height));
  }
  if (options.padding < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("rasterize_uv: padding must be >= 0, got {}", options.padding));
  }
  if (!mesh.has_uvs()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("rasterize_uv: the mesh ({} vertices, {} faces) has no UVs: texel outputs need a UV set",
                    mesh.vertex_count(), mesh.face_count()));
  }
}

// The squared distance from p to triangle q (outside it): the nearest of the closest points on its three
// edges, whose barycentric coordinates go to `w`.
double squared_distance_outside(const Point& p, const Point (&q)[3], std::array<double, 3>& w) {
  double best = std::numeric_limits<double>::infinity();
  for (int e = 0; e < 3; ++e) {
    const Point& a = q[e];
    const Point& b = q[(e + 1) % 3];
    const double s = segment_parameter(p, a, b);
    const Point on{a.x + s * (b.x - a.x), a.y + s * (b.y - a.y)};
    const double d2 = (on.x - p.x) * (on.x - p.x) + (on.y - p.y) * (on.y - p.y);
    if (d2 < best) {
      best = d2;
      w = {0, 0, 0};
      w[e] = 1 - s;
      w[(e + 1) % 3] = s;
    }
  }
  return best;
}

// Triangle t, corners q in texel-centre coordinates with twice its signed area area2, over the texels
// of its bounding box grown by `pad`: a texel goes to the triangle of the best score (score, #texels:
// −(smallest barycentric) inside, ≤ 0; the distance within `pad` outside).
void rasterize_triangle(UvRaster& raster, std::vector<float>& score, int t, const Point (&q)[3], double area2,
                        double pad) {
  const int width = raster.width, height = raster.height;
  const double x_lo = std::min({q[0].x, q[1].x, q[2].x}) - pad,
               x_hi = std::max({q[0].x, q[1].x, q[2].x}) + pad;
  const double y_lo = std::min({q[0].y, q[1].y, q[2].y}) - pad,
               y_hi = std::max({q[0].y, q[1].y, q[2].y}) + pad;
  const int x0 = std::max(0, int(std::ceil(x_lo))), x1 = std::min(width - 1, int(std::floor(x_hi)));
  const int y0 = std::max(0, int(std::ceil(y_lo))), y1 = std::min(height - 1, int(std::floor(y_hi)));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Point p{double(x), double(y)};
      std::array<double, 3> w = barycentric(p, q[0], q[1], q[2], area2);
      const double smallest = std::min({w[0], w[1], w[2]});
      const std::size_t i = std::size_t(y) * width + x;
      float texel_score;
      if (smallest >= 0) {
        texel_score = float(-smallest);
        if (raster.texel_inside[i] && smallest > 1e-3 && score[i] < -1e-3f) ++raster.overlapping_texels;
      } else {
        if (pad <= 0) continue;
        const double distance = std::sqrt(squared_distance_outside(p, q, w));
        if (distance > pad) continue;
        texel_score = float(distance);
      }
      if (texel_score < score[i]) {
        score[i] = texel_score;
        raster.texel_triangle[i] = t;
        raster.texel_barycentric[i] = {float(w[0]), float(w[1]), float(w[2])};
        raster.texel_inside[i] = texel_score <= 0;
      }
    }
  }
}

}  // namespace

// Checks, then every fan triangle with UVs rasterised in turn (rasterize_triangle), then the counts.
UvRaster rasterize_uv(const Mesh& mesh, int width, int height, const UvRasterOptions& options) {
  check_raster_inputs(mesh, width, height, options);
  UvRaster raster;
  raster.width = width;
  raster.height = height;
  const std::size_t texels = std::size_t(width) * height;
  raster.texel_triangle.assign(texels, -1);
  raster.texel_barycentric.assign(texels, {0, 0, 0});
  raster.texel_inside.assign(texels, 0);
  // Per texel the owner's score: −(smallest barycentric) inside a triangle (≤ 0), distance outside.
  std::vector<float> score(texels, std::numeric_limits<float>::infinity());
  const detail::Triangles triangles = detail::fan_triangles(mesh);

  for (int t = 0; t < triangles.count(); ++t) {
    const auto& c = triangles.corners[t];
    raster.triangle_vertices.push_back(
        {mesh.face_vertices[c[0]], mesh.face_vertices[c[1]], mesh.face_vertices[c[2]]});
    raster.triangle_face.push_back(triangles.face[t]);
    const int f = triangles.face[t];
    if (!mesh.face_has_uvs(f)) {
      if (mesh.face_offsets[f] == c[0] && c[1] == c[0] + 1) ++raster.faces_without_uvs;  // once per face
      continue;
    }
    Point q[3];
    for (int k = 0; k < 3; ++k) {
      const Vec2& uv = mesh.uvs[mesh.face_uvs[c[k]]];
      q[k] = {uv[0] * width - 0.5, (1 - uv[1]) * height - 0.5};  // texel-centre coordinates
    }
    const double area2 = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[2].x - q[0].x) * (q[1].y - q[0].y);
    if (!(std::abs(area2) > 1e-12) || !std::isfinite(area2)) {
      ++raster.degenerate_uv_triangles;
      continue;
    }
    rasterize_triangle(raster, score, t, q, area2, options.padding);
  }
  for (std::size_t i = 0; i < texels; ++i) {
    if (raster.texel_inside[i]) {
      ++raster.covered_texels;
    } else if (raster.texel_triangle[i] >= 0) {
      ++raster.padded_texels;
    }
  }
  return raster;
}

}  // namespace perfuse::geometry
