#include "perfuse/geometry/texel_divergence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "perfuse/base/error.h"
#include "perfuse/geometry/surface_divergence.h"
#include "test_meshes.h"

using perfuse::geometry::DivergenceFrame;
using perfuse::geometry::DivergenceOperator;
using perfuse::geometry::Mesh;
using perfuse::geometry::texel_divergence;
using perfuse::geometry::TexelDivergenceMethod;
using perfuse::geometry::TexelDivergenceOptions;
using perfuse::geometry::Vec3;

namespace {

// A gently curved sheet over the unit UV square.
Mesh curved_sheet() {
  return perfuse::testing::grid_mesh(16, 16, [](double u, double v) {
    return Vec3{u, v, 0.1 * std::sin(2 * u) * std::cos(v)};
  });
}

std::vector<Vec3> scaled(const Mesh& mesh, double s) {
  std::vector<Vec3> out;
  for (const Vec3& p : mesh.positions)
    out.push_back({s * p[0], s * p[1], s * p[2]});
  return out;
}

// Texels with a value, and their mean.
std::pair<int, double> finite_mean(const perfuse::image::Map& map) {
  int count = 0;
  double sum = 0;
  for (std::size_t i = 0; i < map.pixel_count(); ++i)
    if (std::isfinite(map.data()[i])) ++count, sum += map.data()[i];
  return {count, count ? sum / count : NAN};
}

TEST(TexelDivergence, UniformScalingGivesTwiceTheScaleChangeByBothMethods) {
  const Mesh rest = curved_sheet();
  // A small scale: the geometry-image method is linear in the displacement, so 2(s − 1) holds to first
  // order for it (and at any s for the mesh method).
  const double s = 1.01;
  const std::vector<Vec3> frame = scaled(rest, s);
  DivergenceFrame vertex;
  DivergenceOperator(rest).apply(frame, vertex);
  for (TexelDivergenceMethod method : {TexelDivergenceMethod::kMesh, TexelDivergenceMethod::kImage}) {
    TexelDivergenceOptions options;
    options.width = options.height = 64;
    options.method = method;
    const auto baked = texel_divergence(rest, frame, vertex.vertex, options);
    ASSERT_EQ(baked.map.width(), 64);
    ASSERT_EQ(baked.map.channels(), 1);
    EXPECT_EQ(baked.map.channel_names().front(), "divergence");
    EXPECT_EQ(baked.map.unit(), "1");
    // The sheet covers the whole UV square: every texel is inside a chart.
    EXPECT_EQ(baked.covered_texels, 64 * 64);
    EXPECT_EQ(baked.faces_without_uvs, 0);
    const auto [count, mean] = finite_mean(baked.map);
    EXPECT_EQ(count, 64 * 64);
    // 2(s − 1) everywhere (surface_divergence.h): exact for the mesh method, to the geometry image's
    // finite differences for the image method.
    const bool mesh = method == TexelDivergenceMethod::kMesh;
    EXPECT_NEAR(mean, 2 * (s - 1), mesh ? 1e-6 : 1e-3);
    for (std::size_t i = 0; i < baked.map.pixel_count(); ++i)
      ASSERT_NEAR(baked.map.data()[i], 2 * (s - 1), mesh ? 1e-6 : 2e-3) << "texel " << i;
  }
}

TEST(TexelDivergence, MeshMethodEqualsTheRasterOverloadTheCApiUses) {
  const Mesh rest = curved_sheet();
  std::vector<Vec3> frame = rest.positions;
  for (Vec3& p : frame)
    p[0] *= 1 + 0.2 * p[1];  // a stretch that varies over the sheet
  DivergenceFrame vertex;
  DivergenceOperator(rest).apply(frame, vertex);
  TexelDivergenceOptions options;
  options.width = 48, options.height = 32, options.padding = 3;
  const auto baked = texel_divergence(rest, frame, vertex.vertex, options);
  const auto raster = perfuse::geometry::rasterize_uv(rest, 48, 32, {3});
  const perfuse::image::Map direct = texel_divergence(raster, vertex.vertex);
  ASSERT_EQ(direct.pixel_count(), baked.map.pixel_count());
  for (std::size_t i = 0; i < direct.pixel_count(); ++i) {
    const float a = direct.data()[i], b = baked.map.data()[i];
    ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << i;
  }
}

TEST(TexelDivergence, RestWithoutUvsAndUnknownMethodAreErrors) {
  Mesh rest = curved_sheet();
  const std::vector<Vec3> frame = rest.positions;
  const std::vector<double> zero(rest.vertex_count(), 0.0);
  rest.uvs.clear(), rest.face_uvs.clear();
  try {
    texel_divergence(rest, frame, zero, {});
    FAIL() << "no error";
  } catch (const perfuse::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no UVs"), std::string::npos) << e.what();
  }
  try {
    perfuse::geometry::parse_texel_divergence_method("cotan");
    FAIL() << "no error";
  } catch (const perfuse::Error& e) {
    EXPECT_EQ(std::string(e.what()), "--method \"cotan\" is not one of mesh, image");
  }
}

}  // namespace
