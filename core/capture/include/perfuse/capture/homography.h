// perfuse/capture/homography.h — the projective transform between two planes, from four point pairs
// (docs/science.md §2.1, patch localisation: chart grid coordinates → image pixels).
#pragma once

#include <array>

namespace perfuse::capture {

struct Point2 {
  double x = 0, y = 0;
};

// x' = (h0 x + h1 y + h2) / (h6 x + h7 y + h8), y' = (h3 x + h4 y + h5) / (h6 x + h7 y + h8).
struct Homography {
  std::array<double, 9> h{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Point2 apply(Point2 point) const;
  Homography inverse() const;
};

// The homography taking from[i] to to[i] (i = 0..3), with h8 = 1 (direct linear transform, 8 × 8 solve).
// Throws Error(kInvalidArgument) when three of the points are collinear (no unique transform).
Homography homography(const std::array<Point2, 4>& from, const std::array<Point2, 4>& to);

}  // namespace perfuse::capture
