#include "perfuse/geometry/surface_divergence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/geometry/boundary_vertices.h"
#include "test_meshes.h"

using perfuse::geometry::DivergenceFrame;
using perfuse::geometry::DivergenceOperator;
using perfuse::geometry::Mesh;
using perfuse::geometry::MeshElement;
using perfuse::geometry::Vec3;

namespace {

// A wavy surface with quads and triangles mixed in, so every code path is used.
Mesh wavy_surface() {
  Mesh mesh = perfuse::testing::grid_mesh(24, 18, [](double u, double v) {
    return Vec3{2 * u, 1.5 * v, 0.2 * std::sin(3 * u) * std::cos(2 * v)};
  });
  const Mesh triangles = perfuse::testing::grid_mesh(
      6, 6,
      [](double u, double v) {
        return Vec3{2 * u, 1.5 * v + 2, 0.1 * u * v};
      },
      true);
  const int offset = mesh.vertex_count();
  for (const Vec3& p : triangles.positions)
    mesh.positions.push_back(p);
  for (int f = 0; f < triangles.face_count(); ++f)
    mesh.add_face(
        {triangles.vertex(f, 0) + offset, triangles.vertex(f, 1) + offset, triangles.vertex(f, 2) + offset});
  return mesh;
}

std::vector<Vec3> transformed(const Mesh& mesh, const std::function<Vec3(const Vec3&)>& map) {
  std::vector<Vec3> out;
  for (const Vec3& p : mesh.positions)
    out.push_back(map(p));
  return out;
}

TEST(SurfaceDivergence, UniformScalingGivesTwiceTheScaleChange) {
  const Mesh rest = wavy_surface();
  const DivergenceOperator divergence(rest);
  DivergenceFrame out;
  for (double s : {1.001, 1.05, 0.8, 1.5}) {
    divergence.apply(transformed(rest,
                                 [s](const Vec3& p) {
                                   return Vec3{s * p[0] + 3, s * p[1] - 1, s * p[2]};
                                 }),
                     out);
    // 2(s − 1): first order of the area change; the stretch trace gives it exactly at any s.
    for (double d : out.vertex)
      ASSERT_NEAR(d, 2 * (s - 1), 1e-9) << "s = " << s;
    for (double d : out.face)
      ASSERT_NEAR(d, 2 * (s - 1), 1e-9) << "s = " << s;
  }
}

TEST(SurfaceDivergence, RigidMotionGivesZero) {
  const Mesh rest = wavy_surface();
  const DivergenceOperator divergence(rest);
  // A rotation by 70° about a skew axis (Rodrigues), then a translation.
  const Vec3 axis = {0.48, -0.6, 0.64};
  const double angle = 70 * perfuse::testing::kPi / 180, c = std::cos(angle), s = std::sin(angle);
  auto rotate = [&](const Vec3& p) {
    const double d = axis[0] * p[0] + axis[1] * p[1] + axis[2] * p[2];
    const Vec3 k = {axis[1] * p[2] - axis[2] * p[1], axis[2] * p[0] - axis[0] * p[2],
                    axis[0] * p[1] - axis[1] * p[0]};
    Vec3 r;
    for (int i = 0; i < 3; ++i)
      r[i] = p[i] * c + k[i] * s + axis[i] * d * (1 - c) + (i == 0 ? 5.0 : -2.0);
    return r;
  };
  DivergenceFrame out;
  divergence.apply(transformed(rest, rotate), out);
  for (double d : out.vertex)
    ASSERT_NEAR(d, 0, 1e-9);
  for (double d : out.triangle)
    ASSERT_NEAR(d, 0, 1e-9);
}

TEST(SurfaceDivergence, PlaneStretchedAlongOneAxisGivesTheStretch) {
  const Mesh plane = perfuse::testing::grid_mesh(20, 10, [](double u, double v) {
    return Vec3{u, 0.5 * v, 0};
  });
  for (double epsilon : {0.01, 0.2}) {
    const auto stretched = transformed(plane, [epsilon](const Vec3& p) {
      return Vec3{(1 + epsilon) * p[0], p[1], 0};
    });
    Mesh frame = plane;
    frame.positions = stretched;
    for (double d : perfuse::geometry::surface_divergence(plane, frame, MeshElement::kVertex))
      ASSERT_NEAR(d, epsilon, 1e-12);
    for (double d : perfuse::geometry::surface_divergence(plane, frame, MeshElement::kFace))
      ASSERT_NEAR(d, epsilon, 1e-12);
  }
}

TEST(SurfaceDivergence, SmallDeformationMatchesTheAnalyticDivergence) {
  // Plane z = 0 displaced by a·(sin x cos y, 0, 0): div = a cos x cos y to first order.
  const Mesh plane = perfuse::testing::grid_mesh(80, 80, [](double u, double v) {
    return Vec3{3 * u, 3 * v, 0};
  });
  const double a = 1e-4;
  Mesh frame = plane;
  frame.positions = transformed(plane, [a](const Vec3& p) {
    return Vec3{p[0] + a * std::sin(p[0]) * std::cos(p[1]), p[1], p[2]};
  });
  const auto div = perfuse::geometry::surface_divergence(plane, frame);
  // Interior vertices: at the border the vertex average is one-sided (first-order accurate only).
  const auto boundary = perfuse::geometry::boundary_vertices(plane);
  double worst = 0;
  for (int v = 0; v < plane.vertex_count(); ++v) {
    if (boundary[v]) continue;
    const Vec3& p = plane.positions[v];
    worst = std::max(worst, std::abs(div[v] - a * std::cos(p[0]) * std::cos(p[1])));
  }
  EXPECT_LT(worst, 0.01 * a);
}

TEST(SurfaceDivergence, FloatPositionsGiveTheSameAsDouble) {
  const Mesh rest = wavy_surface();
  const DivergenceOperator divergence(rest);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.002);
  std::vector<Vec3> frame = rest.positions;
  for (Vec3& p : frame)
    for (double& x : p)
      x = float(x + noise(rng));
  std::vector<float> xyz;
  for (const Vec3& p : frame)
    for (double x : p)
      xyz.push_back(float(x));
  DivergenceFrame a, b;
  divergence.apply(frame, a, true, 1);
  divergence.apply(xyz.data(), int(frame.size()), b, true, 2);
  for (std::size_t v = 0; v < a.vertex.size(); ++v)
    ASSERT_NEAR(a.vertex[v], b.vertex[v], 1e-12);
}

TEST(SurfaceDivergence, DifferentTopologyIsAnErrorNamingTheCounts) {
  const Mesh rest = wavy_surface();
  Mesh frame = perfuse::testing::grid_mesh(5, 5, [](double u, double v) { return Vec3{u, v, 0}; });
  try {
    perfuse::geometry::surface_divergence(rest, frame);
    FAIL() << "no error";
  } catch (const perfuse::Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(std::to_string(rest.vertex_count()) + " vertices"), std::string::npos) << message;
    EXPECT_NE(message.find(std::to_string(rest.face_count()) + " faces"), std::string::npos) << message;
    EXPECT_NE(message.find("36 vertices and 25 faces"), std::string::npos) << message;
  }
  // Same counts, one face rewired.
  frame = rest;
  std::swap(frame.face_vertices[0], frame.face_vertices[1]);
  EXPECT_THROW(perfuse::geometry::surface_divergence(rest, frame), perfuse::Error);
}

TEST(SurfaceDivergence, NanPositionsAreErrorsNamingTheVertex) {
  Mesh rest = wavy_surface();
  const DivergenceOperator divergence(rest);
  std::vector<Vec3> frame = rest.positions;
  frame[17][2] = std::nan("");
  try {
    DivergenceFrame out;
    divergence.apply(frame, out);
    FAIL() << "no error";
  } catch (const perfuse::Error& error) {
    EXPECT_NE(std::string(error.what()).find("vertex 17"), std::string::npos) << error.what();
  }
  rest.positions[3][0] = INFINITY;
  try {
    DivergenceOperator bad(rest);
    FAIL() << "no error";
  } catch (const perfuse::Error& error) {
    EXPECT_NE(std::string(error.what()).find("vertex 3"), std::string::npos) << error.what();
  }
}

TEST(SurfaceDivergence, DegenerateRestFacesAreSkippedAndCounted) {
  Mesh rest = perfuse::testing::grid_mesh(4, 4, [](double u, double v) { return Vec3{u, v, 0}; });
  // Collapse face 5's corner 2 onto corner 1: its fan triangles lose their area except one.
  const int extra = rest.vertex_count();
  rest.positions.push_back(rest.positions[rest.vertex(0, 0)]);
  rest.add_face({rest.vertex(0, 0), extra, rest.vertex(0, 1)});  // zero area: repeated position
  const DivergenceOperator divergence(rest);
  EXPECT_EQ(divergence.degenerate_triangle_count(), 1);
  EXPECT_EQ(divergence.degenerate_face_count(), 1);
  DivergenceFrame out;
  std::vector<Vec3> frame = rest.positions;
  for (Vec3& p : frame)
    p = {1.1 * p[0], 1.1 * p[1], 0};
  divergence.apply(frame, out);
  EXPECT_EQ(out.face.back(), 0.0);
  for (int v = 0; v < extra; ++v)
    EXPECT_NEAR(out.vertex[v], 0.2, 1e-9);
  EXPECT_EQ(out.vertex[extra], 0.0);  // only the degenerate face uses it
}

}  // namespace
