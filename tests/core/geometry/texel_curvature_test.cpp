// geometry::vertex_curvatures and geometry::texel_curvature (perfuse/geometry/texel_curvature.h): on a
// sphere band (K = 1/r², H = k1 = k2 = 1/r), the per-vertex columns against the per-vertex functions and
// the analytic values, the mesh method's texels against the per-vertex values baked over the same raster
// (bit for bit) and the analytic values, the geometry-image method against the analytic values and the
// mesh method, and the errors.
#include "perfuse/geometry/texel_curvature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "perfuse/base/error.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "test_meshes.h"

using perfuse::geometry::Mesh;
using perfuse::geometry::TexelCurvatureOptions;
using perfuse::geometry::TexelMethod;
using perfuse::image::Map;

namespace {

constexpr double kR = 1.7;
constexpr int kColumns = 96, kRows = 64, kSize = 96;

Mesh band() {
  return perfuse::testing::sphere_band(kR, kColumns, kRows);
}

// The analytic curvatures of the sphere, in kCurvatureNames' order.
const double kExpected[4] = {1 / (kR * kR), 1 / kR, 1 / kR, 1 / kR};

// The largest relative error of the map's channel against `expected` over texels `margin` texels or more
// from the image's edge (the sheet's boundary, where neither method has interior values).
double worst_interior(const Map& map, int channel, double expected, int margin) {
  double worst = 0;
  for (int y = margin; y < map.height() - margin; ++y)
    for (int x = margin; x < map.width() - margin; ++x)
      worst = std::max(worst, std::abs(map.at(x, y, channel) - expected) / expected);
  return worst;
}

TEST(TexelCurvature, VertexColumnsAreThePerVertexCurvatures) {
  const Mesh mesh = band();
  const auto columns = perfuse::geometry::vertex_curvatures(mesh);
  ASSERT_EQ(columns.size(), 4u);
  EXPECT_EQ(columns[0], perfuse::geometry::gaussian_curvature(mesh));
  EXPECT_EQ(columns[1], perfuse::geometry::mean_curvature(mesh));
  const int centre = (kRows / 2) * (kColumns + 1) + kColumns / 2;
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(columns[c][centre], kExpected[c], 0.03 * kExpected[c])
        << perfuse::geometry::kCurvatureNames[c];
}

TEST(TexelCurvature, MeshMethodIsThePerVertexCurvatureBakedOverTheRaster) {
  const Mesh mesh = band();
  TexelCurvatureOptions options;
  options.width = options.height = kSize;
  options.padding = 3;
  const auto baked = perfuse::geometry::texel_curvature(mesh, options);
  ASSERT_EQ(baked.map.width(), kSize);
  EXPECT_EQ(baked.map.channel_names(), perfuse::geometry::kCurvatureNames);
  EXPECT_EQ(baked.covered_texels, kSize * kSize);  // the band's UVs cover the square
  EXPECT_EQ(baked.faces_without_uvs, 0);
  const auto raster = perfuse::geometry::rasterize_uv(mesh, kSize, kSize, {3});
  const Map direct = perfuse::geometry::bake_vertex_values(raster, perfuse::geometry::vertex_curvatures(mesh),
                                                           perfuse::geometry::kCurvatureNames);
  ASSERT_EQ(direct.pixel_count() * direct.channels(), baked.map.pixel_count() * baked.map.channels());
  for (std::size_t i = 0; i < direct.pixel_count() * direct.channels(); ++i) {
    const float a = direct.data()[i], b = baked.map.data()[i];
    ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << i;
  }
  // Given the vertex columns, the same map.
  const auto given =
      perfuse::geometry::texel_curvature(mesh, options, perfuse::geometry::vertex_curvatures(mesh));
  EXPECT_EQ(std::vector<float>(given.map.data(), given.map.data() + given.map.pixel_count() * 4),
            std::vector<float>(baked.map.data(), baked.map.data() + baked.map.pixel_count() * 4));
  for (int c = 0; c < 4; ++c)
    EXPECT_LT(worst_interior(baked.map, c, kExpected[c], 3), 0.03) << perfuse::geometry::kCurvatureNames[c];
}

// The mean of the map's channel over texels `margin` texels or more from the image's edge.
double interior_mean(const Map& map, int channel, int margin) {
  double sum = 0;
  int count = 0;
  for (int y = margin; y < map.height() - margin; ++y)
    for (int x = margin; x < map.width() - margin; ++x)
      sum += map.at(x, y, channel), ++count;
  return sum / count;
}

TEST(TexelCurvature, ImageMethodMatchesTheSphereAndTheMeshMethod) {
  const Mesh mesh = band();
  TexelCurvatureOptions options;
  options.width = options.height = kSize;
  const auto mesh_method = perfuse::geometry::texel_curvature(mesh, options);
  options.method = TexelMethod::kImage;
  const auto image_method = perfuse::geometry::texel_curvature(mesh, options);
  const Map& map = image_method.map;
  EXPECT_EQ(map.channel_names(), perfuse::geometry::kCurvatureNames);
  // K and H: the sphere's on average (the rasterised triangles are flat, so single texels wobble), and
  // the mesh method's.
  for (int c : {0, 1}) {
    const double mean = interior_mean(map, c, 4);
    EXPECT_NEAR(mean, kExpected[c], 0.02 * kExpected[c]) << perfuse::geometry::kCurvatureNames[c];
    EXPECT_NEAR(mean, interior_mean(mesh_method.map, c, 4), 0.02 * kExpected[c]);
  }
  // k1, k2 = H ± sqrt(max(H² − K, 0)) per texel.
  for (int y = 4; y < kSize - 4; ++y)
    for (int x = 4; x < kSize - 4; ++x) {
      const double k = map.at(x, y, 0), h = map.at(x, y, 1), k1 = map.at(x, y, 2), k2 = map.at(x, y, 3);
      ASSERT_NEAR(k1, h + std::sqrt(std::max(h * h - k, 0.0)), 1e-4) << x << ", " << y;
      ASSERT_NEAR(k2, h - std::sqrt(std::max(h * h - k, 0.0)), 1e-4) << x << ", " << y;
    }
  // The border texels the second differences leave empty are filled by the padding + 1 dilation.
  EXPECT_TRUE(std::isfinite(map.at(0, kSize / 2, 0)));
  EXPECT_TRUE(std::isfinite(map.at(kSize - 1, kSize - 1, 1)));
}

TEST(TexelCurvature, MeshWithoutUvsAndUnknownMethodAreErrors) {
  Mesh mesh = band();
  mesh.uvs.clear(), mesh.face_uvs.clear();
  try {
    perfuse::geometry::texel_curvature(mesh, {});
    FAIL() << "no error";
  } catch (const perfuse::Error& e) {
    EXPECT_NE(std::string(e.what()).find("the mesh has no UVs"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("per-texel curvature needs a UV set"), std::string::npos)
        << e.what();
  }
  try {
    perfuse::geometry::parse_texel_method("cotan", "--method");
    FAIL() << "no error";
  } catch (const perfuse::Error& e) {
    EXPECT_EQ(std::string(e.what()), "--method \"cotan\" is not one of mesh, image");
  }
}

}  // namespace
