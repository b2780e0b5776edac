#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "perfuse/base/error.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_curvature.h"
#include "perfuse/geometry/geometry_image_divergence.h"
#include "perfuse/geometry/geometry_image_scale_space.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/surface_divergence.h"
#include "test_meshes.h"

using perfuse::geometry::Mesh;
using perfuse::geometry::Vec3;
using perfuse::image::Map;
using perfuse::testing::kPi;

namespace {

// A geometry image sampled straight from a surface S(u, v) at texel centres (no mesh in between).
Map sampled_geometry_image(int size, const std::function<Vec3(double, double)>& surface) {
  Map g(size, size, {"X", "Y", "Z"});
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const Vec3 p = surface((x + 0.5) / size, 1 - (y + 0.5) / size);
      for (int k = 0; k < 3; ++k)
        g.at(x, y, k) = float(p[k]);
    }
  return g;
}

TEST(RasterizeUv, EveryTexelOfAFullSquareMapsToItsOwnUv) {
  const Mesh plane = perfuse::testing::grid_mesh(7, 5, [](double u, double v) { return Vec3{u, v, 0}; });
  const int w = 64, h = 48;
  const auto raster = perfuse::geometry::rasterize_uv(plane, w, h);
  EXPECT_EQ(raster.covered_texels, w * h);
  EXPECT_EQ(raster.overlapping_texels, 0);
  // Baking the vertex UVs back must give each texel centre's (u, v).
  std::vector<double> us, vs;
  for (const auto& uv : plane.uvs) {
    us.push_back(uv[0]);
    vs.push_back(uv[1]);
  }
  const Map baked = perfuse::geometry::bake_vertex_values(raster, {us, vs}, {"u", "v"});
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ASSERT_NEAR(baked.at(x, y, 0), (x + 0.5) / w, 1e-6);
      ASSERT_NEAR(baked.at(x, y, 1), 1 - (y + 0.5) / h, 1e-6);
    }
}

TEST(RasterizeUv, PaddingContinuesTheChartWithItsOwnBorderValues) {
  // One quad whose UVs cover [0.25, 0.75]²: 32 × 32 texels of 64²; 2 texels of padding around it.
  Mesh quad;
  quad.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  quad.uvs = {{0.25, 0.25}, {0.75, 0.25}, {0.75, 0.75}, {0.25, 0.75}};
  quad.add_face({0, 1, 2, 3}, {0, 1, 2, 3});
  const auto raster = perfuse::geometry::rasterize_uv(quad, 64, 64, {2});
  EXPECT_EQ(raster.covered_texels, 32 * 32);
  EXPECT_EQ(raster.padded_texels, 36 * 36 - 32 * 32 - 4);  // the 2-texel ring, less the far corners
  const Map x = perfuse::geometry::bake_vertex_values(raster, {{0, 1, 1, 0}}, {"x"});
  // Texel 14 is 1.5 texels left of the chart (its border at 16 − 0.5): clamped to the border, x = 0.
  EXPECT_NEAR(x.at(14, 30, 0), 0.0, 1e-6);
  EXPECT_NEAR(x.at(49, 30, 0), 1.0, 1e-6);
  EXPECT_TRUE(std::isnan(x.at(13, 30, 0)));
  EXPECT_TRUE(std::isnan(x.at(0, 0, 0)));
  // dilate_map extends it further, ring by ring.
  Map dilated = x;
  perfuse::geometry::dilate_map(dilated, 3);
  EXPECT_NEAR(dilated.at(11, 30, 0), 0.0, 1e-6);
  EXPECT_TRUE(std::isnan(dilated.at(10, 30, 0)));
}

TEST(RasterizeUv, CountsOverlappingCharts) {
  // Two UV triangles that overlap; the reference counts texel centres inside both by the sign of the
  // three edge cross products (a different test from the rasteriser's barycentrics).
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {3, 0, 0}, {2, 1, 0}};
  mesh.uvs = {{0.05, 0.1}, {0.71, 0.23}, {0.3, 0.83}, {0.27, 0.31}, {0.93, 0.42}, {0.45, 0.97}};
  mesh.add_face({0, 1, 2}, {0, 1, 2});
  mesh.add_face({3, 4, 5}, {3, 4, 5});
  const int size = 80;
  const auto raster = perfuse::geometry::rasterize_uv(mesh, size, size, {0});
  auto inside = [&](double u, double v, int first) {
    for (int e = 0; e < 3; ++e) {
      const auto& a = mesh.uvs[first + e];
      const auto& b = mesh.uvs[first + (e + 1) % 3];
      if ((b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]) <= 0.02 / size) return false;
    }
    return true;
  };
  int expected = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      expected += inside((x + 0.5) / size, 1 - (y + 0.5) / size, 0) &&
                  inside((x + 0.5) / size, 1 - (y + 0.5) / size, 3);
  EXPECT_GT(expected, 200);
  EXPECT_NEAR(double(raster.overlapping_texels), expected, 0.03 * expected);
}

TEST(RasterizeUv, MissingUvsAreAnErrorForTexelOutputs) {
  Mesh mesh = perfuse::testing::icosphere(1, 1);
  try {
    perfuse::geometry::rasterize_uv(mesh, 16, 16);
    FAIL() << "no error";
  } catch (const perfuse::Error& error) {
    EXPECT_NE(std::string(error.what()).find("no UVs"), std::string::npos) << error.what();
  }
  // Some faces without UVs are skipped and counted.
  Mesh plane = perfuse::testing::grid_mesh(2, 2, [](double u, double v) { return Vec3{u, v, 0}; });
  plane.face_uvs[0] = -1;
  const auto raster = perfuse::geometry::rasterize_uv(plane, 16, 16, {0});
  EXPECT_EQ(raster.faces_without_uvs, 1);
  EXPECT_EQ(raster.covered_texels, 16 * 16 - 8 * 8);
}

TEST(GeometryImage, CurvatureOfASampledSphereAndCylinder) {
  const double r = 1.3;
  const int size = 128;
  const Map sphere = sampled_geometry_image(size, [r](double u, double v) {
    const double phi = kPi * u, theta = kPi * (5.0 / 6.0 - v * 4.0 / 6.0);
    return Vec3{r * std::cos(phi) * std::sin(theta), r * std::sin(phi) * std::sin(theta),
                r * std::cos(theta)};
  });
  const Map cylinder = sampled_geometry_image(size, [r](double u, double v) {
    return Vec3{r * std::cos(kPi * u), r * std::sin(kPi * u), 2 * v};
  });
  const Map ks = perfuse::geometry::geometry_image_curvature(sphere, {1.0});
  const Map kc = perfuse::geometry::geometry_image_curvature(cylinder, {1.0});
  // Away from the border (the stencils stop at the image edge).
  for (int y = 4; y < size - 4; y += 3)
    for (int x = 4; x < size - 4; x += 3) {
      ASSERT_NEAR(ks.at(x, y, 0) * r * r, 1.0, 0.01) << x << ", " << y;
      ASSERT_NEAR(ks.at(x, y, 1) * r, 1.0, 0.01) << x << ", " << y;
      ASSERT_NEAR(kc.at(x, y, 0) * r * r, 0.0, 0.01) << x << ", " << y;
      ASSERT_NEAR(kc.at(x, y, 1) * 2 * r, 1.0, 0.01) << x << ", " << y;
      ASSERT_NEAR(kc.at(x, y, 2) * r, 1.0, 0.01) << x << ", " << y;
      ASSERT_NEAR(kc.at(x, y, 3) * r, 0.0, 0.01) << x << ", " << y;
    }
  // At the border the stencils are incomplete: no value rather than a wrong one.
  EXPECT_TRUE(std::isnan(ks.at(0, 10, 0)));
}

TEST(GeometryImage, UniformScalingOfASphereGivesTwiceTheScaleChange) {
  // The displacement is purely normal here: it counts through the curvature (see the header).
  const double r = 1.0, s = 1.001;
  auto sphere = [](double radius) {
    return [radius](double u, double v) {
      const double phi = kPi * u, theta = kPi * (5.0 / 6.0 - v * 4.0 / 6.0);
      return Vec3{radius * std::cos(phi) * std::sin(theta), radius * std::sin(phi) * std::sin(theta),
                  radius * std::cos(theta)};
    };
  };
  const Map rest = sampled_geometry_image(96, sphere(r)), frame = sampled_geometry_image(96, sphere(s * r));
  const Map div = perfuse::geometry::geometry_image_divergence(rest, frame, {1.0});
  for (int y = 3; y < 93; y += 5)
    for (int x = 3; x < 93; x += 5)
      ASSERT_NEAR(div.at(x, y, 0), 2 * (s - 1), 0.01 * 2 * (s - 1));
}

TEST(GeometryImage, MeshAndGeometryImageMethodsAgreeOnASmoothSurface) {
  // A smooth height field deformed by a small smooth displacement; the mesh is much finer than the
  // texture so both methods see the same smooth surface.
  auto rest_surface = [](double u, double v) {
    return Vec3{u, v, 0.15 * std::sin(2 * kPi * u) * std::sin(kPi * v)};
  };
  const double a = 2e-3;
  auto displaced = [&](const Vec3& p) {
    return Vec3{p[0] + a * std::sin(kPi * p[0]) * std::cos(kPi * p[1]),
                p[1] + a * 0.5 * std::sin(2 * kPi * p[1]) * p[0], p[2] + a * 0.3 * std::cos(kPi * p[0])};
  };
  Mesh rest = perfuse::testing::grid_mesh(160, 160, rest_surface);
  std::vector<Vec3> frame;
  for (const Vec3& p : rest.positions)
    frame.push_back(displaced(p));
  const int size = 96;
  const auto raster = perfuse::geometry::rasterize_uv(rest, size, size);

  // Mesh method: per-vertex divergence, baked.
  const perfuse::geometry::DivergenceOperator op(rest);
  perfuse::geometry::DivergenceFrame out;
  op.apply(frame, out);
  const Map mesh_div = perfuse::geometry::bake_vertex_values(raster, {out.vertex}, {"divergence"});
  // Geometry-image method.
  const Map image_div =
      perfuse::geometry::geometry_image_divergence(perfuse::geometry::geometry_image(raster, rest.positions),
                                                   perfuse::geometry::geometry_image(raster, frame), {1.0});

  double sum2 = 0, diff2 = 0;
  int count = 0;
  for (int y = 3; y < size - 3; ++y)
    for (int x = 3; x < size - 3; ++x) {
      const double m = mesh_div.at(x, y, 0), g = image_div.at(x, y, 0);
      ASSERT_TRUE(std::isfinite(m) && std::isfinite(g)) << x << ", " << y;
      sum2 += m * m;
      diff2 += (m - g) * (m - g);
      ++count;
    }
  const double rms = std::sqrt(sum2 / count), rms_difference = std::sqrt(diff2 / count);
  EXPECT_GT(rms, 1e-3);  // the deformation is not trivially zero
  EXPECT_LT(rms_difference, 0.02 * rms) << "rms " << rms << " difference " << rms_difference;
}

TEST(GeometryImageScaleSpace, ASmoothingLevelDampsASinusoidAsAGaussianDoes) {
  // z = A sin(kx) over a plane: a Gaussian of σ multiplies the amplitude by exp(−k²σ²/2); two levels by
  // exp(−k²σ²), as one of √2 σ would (thesis §8.3.1). Texel i sits at x = i / 128, so peaks fall on texels.
  const int size = 128;
  const double a = 0.002, k = 4 * kPi, sigma = 0.03;
  Map g(size, size, {"X", "Y", "Z"});
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      g.at(x, y, 0) = float(double(x) / size);
      g.at(x, y, 1) = float(double(y) / size);
      g.at(x, y, 2) = float(a * std::sin(k * x / size));
    }
  g.at(3, 3, 0) = NAN;  // a hole: stays a hole, and its neighbours are still smoothed
  const auto levels = perfuse::geometry::geometry_image_scale_space(g, 2, {sigma, 16});
  ASSERT_EQ(levels.size(), 3u);
  const int peak = 80;  // x = 80 / 128: kx = 5π/2
  for (int level = 1; level <= 2; ++level) {
    const double expected = a * std::exp(-level * k * k * sigma * sigma / 2);
    EXPECT_NEAR(levels[level].at(peak, 64, 2), expected, 0.015 * expected) << "level " << level;
    EXPECT_NEAR(levels[level].at(peak, 64, 0), double(peak) / size, 1e-6);  // a peak does not move sideways
  }
  EXPECT_TRUE(std::isnan(levels[2].at(3, 3, 0)));
  EXPECT_TRUE(std::isfinite(levels[2].at(4, 3, 2)));
}

TEST(GeometryImageScaleSpace, AStretchedPlaneStaysAPlane) {
  // A plane with a non-uniform UV map (x = u²): texels move within the plane, never off it.
  const Map g = sampled_geometry_image(64, [](double u, double v) { return Vec3{u * u, v, 0.25}; });
  const Map smoothed = perfuse::geometry::smooth_geometry_image(g, {0.05, 12});
  for (int y = 0; y < 64; y += 7)
    for (int x = 0; x < 64; x += 7)
      ASSERT_NEAR(smoothed.at(x, y, 2), 0.25, 1e-6);
  EXPECT_THROW(perfuse::geometry::smooth_geometry_image(g, {0.0, 12}), perfuse::Error);
}

TEST(GeometryImage, SizeMismatchIsAnError) {
  EXPECT_THROW(
      perfuse::geometry::geometry_image_divergence(Map(8, 8, {"X", "Y", "Z"}), Map(8, 9, {"X", "Y", "Z"})),
      perfuse::Error);
  EXPECT_THROW(perfuse::geometry::geometry_image_curvature(Map(8, 8, {"Y"})), perfuse::Error);
}

}  // namespace
