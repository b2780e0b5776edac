// Homography from four points: exact on points of a known projective transform.
#include "perfuse/capture/homography.h"

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

TEST(Homography, RecoversAKnownTransform) {
  Homography truth;
  truth.h = {1.2, 0.1, 30, -0.05, 0.9, 12, 1e-3, -5e-4, 1};
  const std::array<Point2, 4> from = {Point2{0, 0}, Point2{6, 0}, Point2{6, 4}, Point2{0, 4}};
  std::array<Point2, 4> to;
  for (int i = 0; i < 4; ++i)
    to[i] = truth.apply(from[i]);
  const Homography recovered = homography(from, to);
  for (int k = 0; k < 9; ++k)
    EXPECT_NEAR(recovered.h[k], truth.h[k], 1e-10) << k;
  // Points that were not used to fit: mapped exactly, and back by the inverse.
  for (const Point2 p : {Point2{2.5, 1.5}, Point2{-1, 7}, Point2{5.5, 0.5}}) {
    const Point2 q = recovered.apply(p), expected = truth.apply(p);
    EXPECT_NEAR(q.x, expected.x, 1e-9);
    EXPECT_NEAR(q.y, expected.y, 1e-9);
    const Point2 back = recovered.inverse().apply(q);
    EXPECT_NEAR(back.x, p.x, 1e-9);
    EXPECT_NEAR(back.y, p.y, 1e-9);
  }
}

TEST(Homography, RejectsCollinearPoints) {
  const std::array<Point2, 4> from = {Point2{0, 0}, Point2{1, 0}, Point2{2, 0}, Point2{0, 1}};
  EXPECT_THROW(homography(from, from), perfuse::Error);
}

}  // namespace
}  // namespace perfuse::capture
