// Private to core/src/geometry: fan triangulation of a polygon mesh and small vector helpers.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry::detail {

inline Vec3 operator-(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline Vec3 operator+(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
inline Vec3 operator*(double s, const Vec3& a) {
  return {s * a[0], s * a[1], s * a[2]};
}
inline double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}
inline Vec3 normalized(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? (1.0 / n) * a : Vec3{0, 0, 0};
}
inline bool finite(const Vec3& a) {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}

// Every polygon as a fan of triangles (corner 0, k, k + 1): corners index the mesh's corner arrays, so
// both vertex and UV indices follow.
struct Triangles {
  std::vector<std::array<int, 3>> corners;  // #T by 3 corner indices
  std::vector<int> face;                    // #T polygon of each triangle
  int count() const { return static_cast<int>(face.size()); }
};

inline Triangles fan_triangles(const Mesh& mesh) {
  Triangles triangles;
  triangles.corners.reserve(mesh.corner_count() - 2 * mesh.face_count());
  triangles.face.reserve(mesh.corner_count() - 2 * mesh.face_count());
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int first = mesh.face_offsets[f];
    for (int k = 1; k + 1 < mesh.face_size(f); ++k) {
      triangles.corners.push_back({first, first + k, first + k + 1});
      triangles.face.push_back(f);
    }
  }
  return triangles;
}

}  // namespace perfuse::geometry::detail

#include "perfuse/base/parallel.h"

namespace perfuse::geometry::detail {

// Runs body(begin, end) over [0, count) on nthreads threads (perfuse/base/parallel.h).
template <class Body>
void parallel_ranges(int count, int nthreads, int grain, const Body& body) {
  perfuse::parallel_chunks(count, grain, nthreads, body);
}

// The squared diagonal of the bounding box of the finite positions (1 when there are none).
inline double squared_extent(const std::vector<Vec3>& positions) {
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& p : positions) {
    if (!finite(p)) continue;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  const double d = dot(hi - lo, hi - lo);
  return std::isfinite(d) && d > 0 ? d : 1.0;
}

}  // namespace perfuse::geometry::detail
