#include "perfuse/geometry/tangent_frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using perfuse::geometry::Vec3;

double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

void expect_orthonormal(const perfuse::geometry::TangentFrame& f, const Vec3& normal) {
  const double n = std::sqrt(dot(normal, normal));
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(f.n[k], normal[k] / n, 1e-12);
  EXPECT_NEAR(dot(f.t, f.t), 1, 1e-12);
  EXPECT_NEAR(dot(f.b, f.b), 1, 1e-12);
  EXPECT_NEAR(dot(f.t, f.b), 0, 1e-12);
  EXPECT_NEAR(dot(f.t, f.n), 0, 1e-12);
  EXPECT_NEAR(dot(f.b, f.n), 0, 1e-12);
}

TEST(TangentFrame, FollowsEquation254ForAGenericNormal) {
  // n = z: t = z × x = y, b = t × n = y × z = x.
  const auto f = perfuse::geometry::tangent_frame({0, 0, 2});
  EXPECT_NEAR(f.t[1], 1, 1e-15);
  EXPECT_NEAR(f.b[0], 1, 1e-15);
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0, 1);
  for (int i = 0; i < 100; ++i) {
    const Vec3 n = {normal(rng), normal(rng), normal(rng)};
    const auto frame = perfuse::geometry::tangent_frame(n);
    expect_orthonormal(frame, n);
    EXPECT_NEAR(frame.t[0], 0, 1e-12);  // t ⟂ x by construction
  }
}

TEST(TangentFrame, FallsBackWhereTheNormalIsParallelToX) {
  for (const Vec3& n : {Vec3{1, 0, 0}, Vec3{-3, 0, 0}, Vec3{1, 1e-9, -1e-9}}) {
    const auto frame = perfuse::geometry::tangent_frame(n);
    expect_orthonormal(frame, n);
  }
  const auto bad = perfuse::geometry::tangent_frame({0, 0, 0});
  EXPECT_TRUE(std::isnan(bad.t[0]));
}

}  // namespace
