#include "perfuse/geometry/tangent_frame.h"

#include <cmath>
#include <limits>

#include "triangles.h"

namespace perfuse::geometry {

using namespace detail;

TangentFrame tangent_frame(const Vec3& normal) {
  const double length = norm(normal);
  if (!(length > 0) || !std::isfinite(length)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {{nan, nan, nan}, {nan, nan, nan}, {nan, nan, nan}};
  }
  const Vec3 n = (1.0 / length) * normal;
  // Eq 2.54–2.57: t = normalise(n × x); fall back to y where n is parallel to x.
  Vec3 t = cross(n, Vec3{1, 0, 0});
  if (norm(t) < 1e-6) t = cross(n, Vec3{0, 1, 0});
  t = normalized(t);
  return {t, cross(t, n), n};
}

std::vector<TangentFrame> tangent_frames(const std::vector<Vec3>& normals) {
  std::vector<TangentFrame> frames(normals.size());
  for (std::size_t i = 0; i < normals.size(); ++i)
    frames[i] = tangent_frame(normals[i]);
  return frames;
}

}  // namespace perfuse::geometry
