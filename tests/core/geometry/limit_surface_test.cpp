#include "perfuse/geometry/limit_surface.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "test_meshes.h"

using perfuse::geometry::LimitSurface;
using perfuse::geometry::Mesh;
using perfuse::geometry::Vec3;

namespace {

Mesh cube() {
  Mesh mesh;
  mesh.positions = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                    {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  mesh.add_face({0, 3, 2, 1});
  mesh.add_face({4, 5, 6, 7});
  mesh.add_face({0, 1, 5, 4});
  mesh.add_face({1, 2, 6, 5});
  mesh.add_face({2, 3, 7, 6});
  mesh.add_face({3, 0, 4, 7});
  return mesh;
}

TEST(LimitSurface, RegularPlanarGridReproducesTheLinearFunction) {
  // Uniform cubic B-splines have linear precision: a planar cage with uniform spacing has itself as limit.
  const double spacing = 0.5;
  const Mesh cage = perfuse::testing::grid_mesh(8, 8, [&](double u, double v) {
    return Vec3{8 * spacing * u, 8 * spacing * v, 0.0};
  });
  const LimitSurface limit(cage);
  const int face = 3 * 8 + 4;  // row 3, column 4: regular, away from the boundary
  for (double u : {0.0, 0.3, 0.8}) {
    for (double v : {0.1, 0.5, 1.0}) {
      const auto p = limit.evaluate(face, u, v);
      EXPECT_NEAR(p.position[0], spacing * (4 + u), 1e-12);
      EXPECT_NEAR(p.position[1], spacing * (3 + v), 1e-12);
      EXPECT_NEAR(p.position[2], 0, 1e-12);
      EXPECT_NEAR(p.du[0], spacing, 1e-12);
      EXPECT_NEAR(p.du[1], 0, 1e-12);
      EXPECT_NEAR(p.dv[1], spacing, 1e-12);
    }
  }
}

TEST(LimitSurface, DerivativesMatchFiniteDifferences) {
  // A cube (every vertex extraordinary, valence 3) and a bumpy grid with a pentagon and a triangle.
  Mesh bumpy = perfuse::testing::grid_mesh(5, 5, [](double u, double v) {
    return Vec3{u, v, 0.2 * std::sin(5 * u + 1) * std::cos(4 * v)};
  });
  bumpy.positions.push_back({0.5, 1.3, 0.1});
  bumpy.add_face({30, 31, 32, 33, 36});  // top-row vertices 30..33 and a new one: a pentagon
  bumpy.add_face({33, 34, 36});          // and a triangle beside it
  for (const Mesh& cage : {cube(), bumpy}) {
    LimitSurface limit(cage);
    const double h = 1e-6;
    for (int face = 0; face < cage.face_count(); ++face) {
      const int sub_faces = cage.face_size(face) == 4 ? 1 : cage.face_size(face);
      for (int sub = 0; sub < sub_faces; ++sub) {
        for (const auto& [u, v] : {std::pair{0.3, 0.55}, std::pair{0.71, 0.13}, std::pair{0.52, 0.9}}) {
          const auto p = limit.evaluate(face, u, v, sub);
          const auto pu = limit.evaluate(face, u + h, v, sub), mu = limit.evaluate(face, u - h, v, sub);
          const auto pv = limit.evaluate(face, u, v + h, sub), mv = limit.evaluate(face, u, v - h, sub);
          for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(p.du[k], (pu.position[k] - mu.position[k]) / (2 * h), 1e-5)
                << "face " << face << " sub " << sub << " u " << u << " v " << v;
            EXPECT_NEAR(p.dv[k], (pv.position[k] - mv.position[k]) / (2 * h), 1e-5)
                << "face " << face << " sub " << sub << " u " << u << " v " << v;
          }
        }
      }
    }
  }
}

TEST(LimitSurface, SubFacesOfANonQuadFaceMeetAtItsCentre) {
  // A pentagon's five sub-faces share the face centre at (u, v) = (1, 1) and their inner edges with each
  // other: sub-face k at (t, 1) is sub-face k − 1 at (1, t).
  Mesh cage;
  for (int k = 0; k < 5; ++k) {
    const double a = 2 * perfuse::testing::kPi * k / 5;
    cage.positions.push_back({std::cos(a), std::sin(a), 0.3 * (k % 2)});
  }
  cage.add_face({0, 1, 2, 3, 4});
  const LimitSurface limit(cage);
  const auto centre = limit.evaluate(0, 1, 1, 0);
  for (int sub = 1; sub < 5; ++sub) {
    const auto other = limit.evaluate(0, 1, 1, sub);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(other.position[k], centre.position[k], 1e-12) << "sub-face " << sub;
    const auto edge = limit.evaluate(0, 0.4, 1, sub), previous = limit.evaluate(0, 1, 0.4, sub - 1);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(edge.position[k], previous.position[k], 1e-12) << "sub-face " << sub;
  }
}

TEST(LimitSurface, CubeLimitIsInsideTheCageAndSymmetric) {
  LimitSurface limit(cube());
  // The centre of a face of a cube cage has a known limit: by symmetry on the face's axis; the
  // Catmull–Clark limit of a unit cube's face centre lies strictly inside (|z| < 1).
  const auto centre = limit.evaluate(1, 0.5, 0.5);
  EXPECT_NEAR(centre.position[0], 0, 1e-12);
  EXPECT_NEAR(centre.position[1], 0, 1e-12);
  EXPECT_GT(centre.position[2], 0.5);
  EXPECT_LT(centre.position[2], 1.0);
  // Re-posing: scaling the cage scales the limit.
  std::vector<Vec3> scaled = cube().positions;
  for (Vec3& p : scaled)
    for (double& x : p)
      x *= 3;
  limit.set_positions(scaled);
  EXPECT_NEAR(limit.evaluate(1, 0.5, 0.5).position[2], 3 * centre.position[2], 1e-12);
}

TEST(LimitSurface, CubeCornersAreTheCatmullClarkLimitPositions) {
  // Every cube vertex has valence 3, so its patches are Gregory end caps built from local points. The
  // limit position of a valence-n vertex v of a quad mesh (Halstead, Kass & DeRose 1993) is
  //   (n² v + 4 Σ edge neighbours + Σ face-diagonal neighbours) / (n (n + 5)),
  // for the corner (1, 1, 1) of this cube (9 + 4 − 1) / 24 = 1/2 on each axis; every corner likewise.
  // (Regression: the local points were once computed from their double stencils read as float.)
  const Mesh cage = cube();
  LimitSurface limit(cage);
  const double corner_uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int f = 0; f < cage.face_count(); ++f) {
    for (int corner = 0; corner < 4; ++corner) {
      const Vec3& v = cage.positions[cage.vertex(f, corner)];
      const auto p = limit.evaluate(f, corner_uv[corner][0], corner_uv[corner][1]);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(p.position[k], 0.5 * v[k], 1e-12) << "face " << f << " corner " << corner;
    }
  }
}

TEST(LimitSurface, BadArgumentsAreErrors) {
  LimitSurface limit(cube());
  EXPECT_THROW(limit.evaluate(6, 0.5, 0.5), perfuse::Error);
  EXPECT_THROW(limit.evaluate(0, 1.5, 0.5), perfuse::Error);
  EXPECT_THROW(limit.evaluate(0, 0.5, 0.5, 1), perfuse::Error);
  EXPECT_THROW(limit.set_positions({{0, 0, 0}}), perfuse::Error);
  Mesh bad = cube();
  bad.positions[2][0] = std::nan("");
  EXPECT_THROW(LimitSurface{bad}, perfuse::Error);
}

}  // namespace
