#include "perfuse/geometry/geometry_image_scale_space.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

using namespace detail;

namespace {

Vec3 texel(const image::Map& g, int x, int y) {
  if (x < 0 || y < 0 || x >= g.width() || y >= g.height()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan, nan};
  }
  return {g.at(x, y, 0), g.at(x, y, 1), g.at(x, y, 2)};
}

// The unit normal from central differences (one-sided where a neighbour is missing), or NaN.
Vec3 texel_normal(const image::Map& g, int x, int y) {
  auto difference = [&](int dx, int dy) {
    const Vec3 plus = texel(g, x + dx, y + dy), minus = texel(g, x - dx, y - dy), here = texel(g, x, y);
    if (finite(plus) && finite(minus)) return plus - minus;
    return finite(plus) ? plus - here : here - minus;
  };
  const Vec3 n = normalized(cross(difference(1, 0), difference(0, 1)));
  return norm(n) > 0 ? n : Vec3{NAN, NAN, NAN};
}

}  // namespace

image::Map smooth_geometry_image(const image::Map& geometry, const ScaleSpaceOptions& options, int nthreads) {
  if (geometry.empty() || geometry.channels() != 3) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("smooth_geometry_image: a geometry image needs 3 channels (X, Y, Z), got {}",
                            geometry.channels()));
  }
  if (!(options.sigma > 0) || !std::isfinite(options.sigma)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("smooth_geometry_image: sigma must be positive, got {}", options.sigma));
  }
  if (options.max_radius < 1 || options.max_radius > 64) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("smooth_geometry_image: max_radius must be 1..64 texels, got {}", options.max_radius));
  }
  image::Map out = geometry;
  const double inv_two_sigma2 = 1 / (2 * options.sigma * options.sigma),
               cut2 = 9 * options.sigma * options.sigma;
  const int w = geometry.width(), h = geometry.height();
  parallel_ranges(h, nthreads, 2, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < w; ++x) {
        const Vec3 p = texel(geometry, x, y);
        const Vec3 n = texel_normal(geometry, x, y);
        if (!finite(p) || !finite(n)) continue;
        // The kernel radius in texels: 3 sigma over the smallest texel spacing here, capped.
        const Vec3 right = texel(geometry, x + 1, y), down = texel(geometry, x, y + 1);
        double spacing = INFINITY;
        if (finite(right)) spacing = std::min(spacing, norm(right - p));
        if (finite(down)) spacing = std::min(spacing, norm(down - p));
        const int radius = spacing > 0 && std::isfinite(spacing)
                               ? std::min(options.max_radius, int(std::ceil(3 * options.sigma / spacing)))
                               : options.max_radius;
        Vec3 sum{0, 0, 0};
        double weight = 0;
        for (int dy = -radius; dy <= radius; ++dy) {
          for (int dx = -radius; dx <= radius; ++dx) {
            const Vec3 q = texel(geometry, x + dx, y + dy);
            if (!finite(q)) continue;
            const Vec3 d = q - p;
            const double along_normal = dot(d, n);
            const double tangential2 = dot(d, d) - along_normal * along_normal;
            if (tangential2 > cut2) continue;
            const double wq = std::exp(-tangential2 * inv_two_sigma2);
            sum = sum + wq * q;
            weight += wq;
          }
        }
        const Vec3 smoothed = (1 / weight) * sum;
        for (int c = 0; c < 3; ++c)
          out.at(x, y, c) = float(smoothed[c]);
      }
    }
  });
  return out;
}

std::vector<image::Map> geometry_image_scale_space(const image::Map& geometry, int levels,
                                                   const ScaleSpaceOptions& options, int nthreads) {
  if (levels < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("geometry_image_scale_space: levels must be >= 0, got {}", levels));
  }
  std::vector<image::Map> space{geometry};
  for (int level = 0; level < levels; ++level)
    space.push_back(smooth_geometry_image(space.back(), options, nthreads));
  return space;
}

}  // namespace perfuse::geometry
