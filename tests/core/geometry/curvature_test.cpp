#include <gtest/gtest.h>

#include <cmath>

#include "perfuse/geometry/boundary_vertices.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/principal_curvatures.h"
#include "test_meshes.h"

using perfuse::geometry::Mesh;
using perfuse::geometry::Vec3;
using perfuse::testing::kPi;

namespace {

// The largest relative error of `values` against `expected` over interior vertices at least `margin`
// grid steps from the boundary of a (columns + 1) × (rows + 1) grid.
double worst_interior(const std::vector<double>& values, double expected, int columns, int rows, int margin) {
  double worst = 0;
  for (int j = margin; j <= rows - margin; ++j)
    for (int i = margin; i <= columns - margin; ++i)
      worst = std::max(worst, std::abs(values[j * (columns + 1) + i] - expected) / std::abs(expected));
  return worst;
}

TEST(Curvature, GeodesicSphereHasKOneOverRSquaredAndHOneOverR) {
  const double r = 2.5;
  const Mesh sphere = perfuse::testing::icosphere(r, 4);  // 2562 vertices
  const auto k = perfuse::geometry::gaussian_curvature(sphere);
  const auto h = perfuse::geometry::mean_curvature(sphere);
  double worst_k = 0, worst_h = 0;
  const auto boundary = perfuse::geometry::boundary_vertices(sphere);
  for (int v = 0; v < sphere.vertex_count(); ++v) {
    EXPECT_FALSE(boundary[v]);
    worst_k = std::max(worst_k, std::abs(k[v] * r * r - 1));
    worst_h = std::max(worst_h, std::abs(h[v] * r - 1));
  }
  EXPECT_LT(worst_k, 0.02);
  EXPECT_LT(worst_h, 0.01);
}

TEST(Curvature, SphereBandGridMatchesTheAnalyticValues) {
  const double r = 1.7;
  const int columns = 96, rows = 64;
  const Mesh band = perfuse::testing::sphere_band(r, columns, rows);
  EXPECT_LT(worst_interior(perfuse::geometry::gaussian_curvature(band), 1 / (r * r), columns, rows, 1), 0.02);
  EXPECT_LT(worst_interior(perfuse::geometry::mean_curvature(band), 1 / r, columns, rows, 1), 0.02);
}

TEST(Curvature, CylinderHasZeroGaussianAndHalfInverseRadiusMean) {
  const double r = 0.8;
  const int columns = 64, rows = 40;
  const Mesh cylinder = perfuse::testing::cylinder_patch(r, 2.0, columns, rows);
  const auto k = perfuse::geometry::gaussian_curvature(cylinder);
  const auto h = perfuse::geometry::mean_curvature(cylinder);
  const auto boundary = perfuse::geometry::boundary_vertices(cylinder);
  int interior = 0;
  for (int v = 0; v < cylinder.vertex_count(); ++v) {
    if (boundary[v]) continue;
    ++interior;
    ASSERT_NEAR(k[v], 0, 1e-9);
    ASSERT_NEAR(h[v], 1 / (2 * r), 0.01 / (2 * r));
  }
  EXPECT_EQ(interior, (columns - 1) * (rows - 1));
  // Principal curvatures: 1/r around, 0 along.
  const auto kk = perfuse::geometry::principal_curvatures(k, h);
  const int centre = (rows / 2) * (columns + 1) + columns / 2;
  EXPECT_NEAR(kk[centre][0], 1 / r, 0.02 / r);
  EXPECT_NEAR(kk[centre][1], 0, 0.02 / r);
}

TEST(Curvature, FlippedWindingFlipsTheMeanCurvatureSign) {
  Mesh sphere = perfuse::testing::icosphere(1.0, 3);
  for (int f = 0; f < sphere.face_count(); ++f)
    std::swap(sphere.face_vertices[sphere.corner(f, 1)], sphere.face_vertices[sphere.corner(f, 2)]);
  const auto h = perfuse::geometry::mean_curvature(sphere);
  const auto k = perfuse::geometry::gaussian_curvature(sphere);
  EXPECT_NEAR(h[0], -1.0, 0.02);
  EXPECT_NEAR(k[0], 1.0, 0.03);
}

}  // namespace
