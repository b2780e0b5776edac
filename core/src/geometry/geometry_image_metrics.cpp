// The geometry-image method (docs/science.md §5, thesis §8.3.2): image derivatives of G with orthogonal
// Gaussian smoothing, the tangent frame per texel, surface divergence (Eq 8.16–8.24) and curvature
// (Eq 8.6–8.15).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/geometry/geometry_image_curvature.h"
#include "perfuse/geometry/geometry_image_divergence.h"
#include "perfuse/geometry/tangent_frame.h"
#include "triangles.h"

namespace perfuse::geometry {

using namespace detail;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Reads a 3-channel geometry image as Vec3 per texel (NaN outside the image).
class GeometryImage {
 public:
  GeometryImage(const image::Map& map, const char* what) : map_(map) {
    if (map.empty() || map.channels() < 3) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("{}: a geometry image needs 3 channels (X, Y, Z), got {}", what, map.channels()));
    }
    x_ = map.find_channel("X") >= 0 ? map.find_channel("X") : 0;
    y_ = map.find_channel("Y") >= 0 ? map.find_channel("Y") : 1;
    z_ = map.find_channel("Z") >= 0 ? map.find_channel("Z") : 2;
  }
  int width() const { return map_.width(); }
  int height() const { return map_.height(); }
  Vec3 at(int x, int y) const {
    if (x < 0 || y < 0 || x >= map_.width() || y >= map_.height()) return {kNaN, kNaN, kNaN};
    return {map_.at(x, y, x_), map_.at(x, y, y_), map_.at(x, y, z_)};
  }

 private:
  const image::Map& map_;
  int x_ = 0, y_ = 1, z_ = 2;
};

std::vector<double> gaussian_weights(double sigma) {
  if (!(sigma >= 0) || !std::isfinite(sigma)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("geometry image: sigma must be >= 0, got {}", sigma));
  }
  if (sigma == 0) return {1.0};
  const int radius = int(std::ceil(3 * sigma));
  std::vector<double> w(2 * radius + 1);
  for (int k = -radius; k <= radius; ++k)
    w[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
  return w;
}

// A derivative image: 3 planes of W × H floats, NaN where the stencil had no value.
struct DerivativeImage {
  int width = 0, height = 0;
  std::vector<float> planes[3];
  Vec3 at(int x, int y) const {
    const std::size_t i = std::size_t(y) * width + x;
    return {planes[0][i], planes[1][i], planes[2][i]};
  }
  void allocate(int w, int h) {
    width = w;
    height = h;
    for (auto& plane : planes)
      plane.assign(std::size_t(w) * h, std::numeric_limits<float>::quiet_NaN());
  }
  void set(std::size_t i, const Vec3& value) {
    for (int c = 0; c < 3; ++c)
      planes[c][i] = float(value[c]);
  }
};

// Differences along one axis, smoothed along the other: `along_x` true gives ∂/∂x, times `scale`.
// order 1: (G(+1) − G(−1)) / 2, one-sided on the centre line where a neighbour is NaN (a chart border);
// order 2: G(+1) − 2 G(0) + G(−1). Two separable passes: the raw differences, then the orthogonal
// Gaussian, leaving out samples with a NaN (weights renormalised); the centre sample must be finite,
// else the result is NaN.
DerivativeImage derivative_image(const GeometryImage& g, bool along_x, int order,
                                 const std::vector<double>& w, double scale, int nthreads) {
  const int width = g.width(), height = g.height(), radius = int(w.size() / 2);
  DerivativeImage raw, centre, out;
  raw.allocate(width, height);
  centre.allocate(width, height);
  out.allocate(width, height);
  const int ax = along_x ? 1 : 0, ay = along_x ? 0 : 1;
  parallel_ranges(height, nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < width; ++x) {
        const Vec3 plus = g.at(x + ax, y + ay), minus = g.at(x - ax, y - ay), here = g.at(x, y);
        Vec3 d, d_centre;
        if (order == 1) {
          d = 0.5 * (plus - minus);
          d_centre = d;
          if (!finite(d_centre)) d_centre = finite(plus) ? plus - here : here - minus;
        } else {
          d = plus + minus - 2.0 * here;
          d_centre = d;
        }
        const std::size_t i = std::size_t(y) * width + x;
        raw.set(i, d);
        centre.set(i, d_centre);
      }
    }
  });
  parallel_ranges(height, nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < width; ++x) {
        const Vec3 c0 = centre.at(x, y);
        if (!finite(c0)) continue;
        Vec3 sum = w[radius] * c0;
        double weight = w[radius];
        for (int k = -radius; k <= radius; ++k) {
          const int sx = along_x ? x : x + k, sy = along_x ? y + k : y;
          if (k == 0 || sx < 0 || sy < 0 || sx >= width || sy >= height) continue;
          const Vec3 d = raw.at(sx, sy);
          if (!finite(d)) continue;
          sum = sum + w[k + radius] * d;
          weight += w[k + radius];
        }
        out.set(std::size_t(y) * width + x, (scale / weight) * sum);
      }
    }
  });
  return out;
}

// J = (Gu, Gv)⁺ (t, b) for a full-rank (Gu, Gv): (AᵀA)⁻¹ Aᵀ (t, b). Returns false where it is singular.
bool frame_jacobian(const Vec3& gu, const Vec3& gv, const TangentFrame& frame, double j[2][2]) {
  const double e = dot(gu, gu), f = dot(gu, gv), g = dot(gv, gv), det = e * g - f * f;
  if (!(det > 0)) return false;
  const double ut = dot(gu, frame.t), ub = dot(gu, frame.b), vt = dot(gv, frame.t), vb = dot(gv, frame.b);
  // Rows: ∂u/∂(t, b), ∂v/∂(t, b).
  j[0][0] = (g * ut - f * vt) / det;
  j[0][1] = (g * ub - f * vb) / det;
  j[1][0] = (-f * ut + e * vt) / det;
  j[1][1] = (-f * ub + e * vb) / det;
  return true;
}

void check_same_size(const image::Map& a, const image::Map& b) {
  if (a.width() != b.width() || a.height() != b.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("geometry_image_divergence: the rest image is {} x {}, the frame {} x {}",
                            a.width(), a.height(), b.width(), b.height()));
  }
}

}  // namespace

image::Map geometry_image_divergence(const image::Map& rest, const image::Map& frame,
                                     const GeometryImageOptions& options, int nthreads) {
  const GeometryImage g_rest(rest, "rest geometry image");
  const GeometryImage g_frame(frame, "frame geometry image");
  check_same_size(rest, frame);
  const std::vector<double> w = gaussian_weights(options.sigma);
  // ΔG as its own geometry image (derivatives are linear in G).
  image::Map displacement(rest.width(), rest.height(), {"X", "Y", "Z"});
  parallel_ranges(rest.height(), nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y)
      for (int x = 0; x < rest.width(); ++x) {
        const Vec3 d = g_frame.at(x, y) - g_rest.at(x, y);
        for (int k = 0; k < 3; ++k)
          displacement.at(x, y, k) = float(d[k]);
      }
  });
  const GeometryImage g_delta(displacement, "displacement");
  // Per UV unit: ∂/∂u = W ∂/∂x, ∂/∂v = −H ∂/∂y.
  const double su = rest.width(), sv = -double(rest.height());
  const DerivativeImage gu = derivative_image(g_rest, true, 1, w, su, nthreads);
  const DerivativeImage gv = derivative_image(g_rest, false, 1, w, sv, nthreads);
  const DerivativeImage du = derivative_image(g_delta, true, 1, w, su, nthreads);
  const DerivativeImage dv = derivative_image(g_delta, false, 1, w, sv, nthreads);
  image::Map out(rest.width(), rest.height(), {"divergence"}, std::numeric_limits<float>::quiet_NaN());
  parallel_ranges(rest.height(), nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < rest.width(); ++x) {
        const Vec3 a = gu.at(x, y), b = gv.at(x, y), da = du.at(x, y), db = dv.at(x, y);
        if (!finite(a) || !finite(b) || !finite(da) || !finite(db)) continue;
        const TangentFrame frame = tangent_frame(cross(a, b));
        double j[2][2];
        if (!finite(frame.n) || !frame_jacobian(a, b, frame, j)) continue;
        // ∂ΔG/∂t = ΔGu ∂u/∂t + ΔGv ∂v/∂t, the same for b; the divergence is the tangential trace.
        const Vec3 d_t = j[0][0] * da + j[1][0] * db;
        const Vec3 d_b = j[0][1] * da + j[1][1] * db;
        out.at(x, y, 0) = float(dot(frame.t, d_t) + dot(frame.b, d_b));
      }
    }
  });
  return out;
}

image::Map geometry_image_curvature(const image::Map& geometry, const GeometryImageOptions& options,
                                    int nthreads) {
  const GeometryImage g(geometry, "geometry image");
  const std::vector<double> w = gaussian_weights(options.sigma);
  const double width = g.width(), height = g.height();
  const DerivativeImage gu = derivative_image(g, true, 1, w, width, nthreads);
  const DerivativeImage gv = derivative_image(g, false, 1, w, -height, nthreads);
  const DerivativeImage guu = derivative_image(g, true, 2, w, width * width, nthreads);
  const DerivativeImage gvv = derivative_image(g, false, 2, w, height * height, nthreads);
  image::Map out(g.width(), g.height(), {"gaussian", "mean", "k1", "k2"},
                 std::numeric_limits<float>::quiet_NaN());
  parallel_ranges(g.height(), nthreads, 8, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      for (int x = 0; x < g.width(); ++x) {
        const Vec3 corners =
            g.at(x + 1, y + 1) - g.at(x + 1, y - 1) - g.at(x - 1, y + 1) + g.at(x - 1, y - 1);
        const Vec3 a = gu.at(x, y), b = gv.at(x, y), aa = guu.at(x, y), bb = gvv.at(x, y);
        const Vec3 ab = (-width * height / 4) * corners;
        if (!finite(a) || !finite(b) || !finite(aa) || !finite(bb) || !finite(ab)) continue;
        const Vec3 n = normalized(cross(a, b));
        const double e = dot(a, a), f = dot(a, b), gg = dot(b, b), det = e * gg - f * f;
        if (!(det > 0)) continue;
        const double l = dot(aa, n), m = dot(ab, n), nn = dot(bb, n);
        const double k = (l * nn - m * m) / det;
        // Sign: H > 0 where the surface bends away from n (a sphere with outward n: +1/R), as on meshes.
        const double h = -(e * nn + gg * l - 2 * f * m) / (2 * det);
        const double root = std::sqrt(std::max(h * h - k, 0.0));
        out.at(x, y, 0) = float(k);
        out.at(x, y, 1) = float(h);
        out.at(x, y, 2) = float(h + root);
        out.at(x, y, 3) = float(h - root);
      }
    }
  });
  return out;
}

}  // namespace perfuse::geometry
