#include "perfuse/geometry/bake_vertex_values.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/geometry_image.h"
#include "triangles.h"

namespace perfuse::geometry {

namespace {

void prepare(image::Map& dst, const UvRaster& raster, std::size_t channels,
             const std::vector<std::string>& names, const char* op) {
  if (names.size() != channels) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} channel names for {} channels", op, names.size(), channels));
  }
  if (raster.width <= 0 || raster.height <= 0)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: empty raster", op));
  if (dst.empty()) {
    dst = image::Map(raster.width, raster.height, names, std::numeric_limits<float>::quiet_NaN());
  } else if (dst.width() != raster.width || dst.height() != raster.height ||
             dst.channels() != int(channels)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: destination is {} x {} x {}, expected {} x {} x {}", op, dst.width(),
                            dst.height(), dst.channels(), raster.width, raster.height, channels));
  }
}

}  // namespace

void bake_vertex_values(image::Map& dst, const UvRaster& raster,
                        const std::vector<std::vector<double>>& values, const std::vector<std::string>& names,
                        int nthreads) {
  prepare(dst, raster, values.size(), names, "bake_vertex_values");
  int vertex_count = 0;
  for (const auto& t : raster.triangle_vertices)
    vertex_count = std::max({vertex_count, t[0] + 1, t[1] + 1, t[2] + 1});
  for (std::size_t c = 0; c < values.size(); ++c) {
    if (int(values[c].size()) < vertex_count) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("bake_vertex_values: channel \"{}\" has {} values, the mesh {} vertices",
                              names[c], values[c].size(), vertex_count));
    }
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int width = raster.width;
  const int* texel_triangle = raster.texel_triangle.data();
  const auto* texel_barycentric = raster.texel_barycentric.data();
  const auto* triangle_vertices = raster.triangle_vertices.data();
  for (std::size_t c = 0; c < values.size(); ++c) {
    const double* field = values[c].data();
    float* plane = dst.plane(int(c));
    detail::parallel_ranges(raster.height, nthreads, 16, [&](int y_begin, int y_end) {
      for (std::size_t i = std::size_t(y_begin) * width; i < std::size_t(y_end) * width; ++i) {
        const int t = texel_triangle[i];
        if (t < 0) {
          plane[i] = nan;
          continue;
        }
        const auto& v = triangle_vertices[t];
        const auto& w = texel_barycentric[i];
        plane[i] = float(w[0] * field[v[0]] + w[1] * field[v[1]] + w[2] * field[v[2]]);
      }
    });
  }
}

image::Map bake_vertex_values(const UvRaster& raster, const std::vector<std::vector<double>>& values,
                              const std::vector<std::string>& names, int nthreads) {
  image::Map dst;
  bake_vertex_values(dst, raster, values, names, nthreads);
  return dst;
}

image::Map bake_face_values(const UvRaster& raster, const std::vector<std::vector<double>>& values,
                            const std::vector<std::string>& names, int nthreads) {
  image::Map dst;
  prepare(dst, raster, values.size(), names, "bake_face_values");
  int face_count = 0;
  for (int f : raster.triangle_face)
    face_count = std::max(face_count, f + 1);
  for (std::size_t c = 0; c < values.size(); ++c) {
    if (int(values[c].size()) < face_count) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("bake_face_values: channel \"{}\" has {} values, the mesh {} faces", names[c],
                              values[c].size(), face_count));
    }
  }
  detail::parallel_ranges(raster.height, nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < raster.width; ++x) {
        const int t = raster.texel_triangle[std::size_t(y) * raster.width + x];
        if (t < 0) continue;
        for (std::size_t c = 0; c < values.size(); ++c)
          dst.at(x, y, int(c)) = float(values[c][raster.triangle_face[t]]);
      }
    }
  });
  return dst;
}

image::Map geometry_image(const UvRaster& raster, const std::vector<Vec3>& positions, int nthreads) {
  std::vector<std::vector<double>> xyz(3, std::vector<double>(positions.size()));
  for (std::size_t v = 0; v < positions.size(); ++v)
    for (int k = 0; k < 3; ++k)
      xyz[k][v] = positions[v][k];
  return bake_vertex_values(raster, xyz, {"X", "Y", "Z"}, nthreads);
}

void dilate_map(image::Map& map, int radius) {
  if (radius < 0)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("dilate_map: radius must be >= 0, got {}", radius));
  const int w = map.width(), h = map.height();
  std::vector<float> plane;
  for (int c = 0; c < map.channels(); ++c) {
    float* values = map.plane(c);
    for (int ring = 0; ring < radius; ++ring) {
      plane.assign(values, values + map.pixel_count());
      bool changed = false;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          if (std::isfinite(plane[std::size_t(y) * w + x])) continue;
          double sum = 0;
          int count = 0;
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const int xx = x + dx, yy = y + dy;
              if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
              const float v = plane[std::size_t(yy) * w + xx];
              if (std::isfinite(v)) {
                sum += v;
                ++count;
              }
            }
          }
          if (count > 0) {
            values[std::size_t(y) * w + x] = float(sum / count);
            changed = true;
          }
        }
      }
      if (!changed) break;
    }
  }
}

}  // namespace perfuse::geometry
