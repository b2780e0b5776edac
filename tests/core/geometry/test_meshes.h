// Meshes made in the tests: parametric grids with their parameters as UVs, and a geodesic sphere.
#pragma once

#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::testing {

using geometry::Mesh;
using geometry::Vec3;

constexpr double kPi = 3.14159265358979323846;

// A (columns + 1) × (rows + 1) vertex grid of quads over (u, v) ∈ [0, 1]², positions from surface(u, v),
// UVs = (u, v), faces counter-clockwise in (u, v), so the normal is ∂S/∂u × ∂S/∂v.
inline Mesh grid_mesh(int columns, int rows, const std::function<Vec3(double, double)>& surface,
                      bool triangles = false) {
  Mesh mesh;
  for (int j = 0; j <= rows; ++j) {
    for (int i = 0; i <= columns; ++i) {
      const double u = double(i) / columns, v = double(j) / rows;
      mesh.positions.push_back(surface(u, v));
      mesh.uvs.push_back({u, v});
    }
  }
  auto index = [&](int i, int j) { return j * (columns + 1) + i; };
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < columns; ++i) {
      const int a = index(i, j), b = index(i + 1, j), c = index(i + 1, j + 1), d = index(i, j + 1);
      if (triangles) {
        mesh.add_face({a, b, c}, {a, b, c});
        mesh.add_face({a, c, d}, {a, c, d});
      } else {
        mesh.add_face({a, b, c, d}, {a, b, c, d});
      }
    }
  }
  return mesh;
}

// The band 30°..150° of polar angle of a sphere of radius r (longitude 0..π), outward normals.
inline Mesh sphere_band(double r, int columns, int rows) {
  return grid_mesh(columns, rows, [r](double u, double v) {
    const double phi = kPi * u, theta = kPi * (5.0 / 6.0 - v * 4.0 / 6.0);
    return Vec3{r * std::cos(phi) * std::sin(theta), r * std::sin(phi) * std::sin(theta),
                r * std::cos(theta)};
  });
}

// Half a cylinder of radius r and height h (longitude 0..π), outward normals.
inline Mesh cylinder_patch(double r, double h, int columns, int rows) {
  return grid_mesh(columns, rows, [r, h](double u, double v) {
    return Vec3{r * std::cos(kPi * u), r * std::sin(kPi * u), h * v};
  });
}

// A geodesic sphere of radius r: an icosahedron with every triangle split `levels` times, projected.
inline Mesh icosphere(double r, int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> p = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      p.push_back({(p[a][0] + p[b][0]) / 2, (p[a][1] + p[b][1]) / 2, (p[a][2] + p[b][2]) / 2});
      midpoints[key] = int(p.size()) - 1;
      return int(p.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& tri : f) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]), ca = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = next;
  }
  Mesh mesh;
  for (const Vec3& q : p) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    mesh.positions.push_back({r * q[0] / n, r * q[1] / n, r * q[2] / n});
  }
  for (const auto& tri : f)
    mesh.add_face({tri[0], tri[1], tri[2]});
  return mesh;
}

}  // namespace perfuse::testing
