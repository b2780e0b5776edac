// Homography from four point pairs (direct linear transform with h8 = 1).
#include "perfuse/capture/homography.h"

#include <cmath>

#include <Eigen/Dense>

#include "perfuse/base/error.h"

namespace perfuse::capture {

Point2 Homography::apply(Point2 p) const {
  const double w = h[6] * p.x + h[7] * p.y + h[8];
  return {(h[0] * p.x + h[1] * p.y + h[2]) / w, (h[3] * p.x + h[4] * p.y + h[5]) / w};
}

Homography Homography::inverse() const {
  Eigen::Matrix3d m;
  m << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8];
  const Eigen::Matrix3d inv = m.inverse();
  Homography result;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      result.h[r * 3 + c] = inv(r, c) / inv(2, 2);
  return result;
}

Homography homography(const std::array<Point2, 4>& from, const std::array<Point2, 4>& to) {
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double x = from[i].x, y = from[i].y, u = to[i].x, v = to[i].y;
    A.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    A.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b[2 * i] = u;
    b[2 * i + 1] = v;
  }
  const Eigen::FullPivLU<Eigen::Matrix<double, 8, 8>> lu(A);
  if (!lu.isInvertible())
    throw Error(
        ErrorCode::kInvalidArgument,
        "homography: three of the four points are collinear (expected four corners of a quadrilateral)");
  const Eigen::Matrix<double, 8, 1> solution = lu.solve(b);
  Homography result;
  for (int k = 0; k < 8; ++k)
    result.h[k] = solution[k];
  result.h[8] = 1;
  return result;
}

}  // namespace perfuse::capture
