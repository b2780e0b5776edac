// photon_lane_probes.cpp — the AVX2 photon lanes' samplers and boundary pieces one at a time, for
// tests (photon_lanes.h); the same inline functions as the kernel (photon_lane_math.h).
#include "photon_lane_math.h"
#include "photon_lanes.h"

namespace perfuse::spectral::detail {

#if defined(PERFUSE_HAVE_LANES)

namespace lanes {
namespace {

PERFUSE_LANES_AVX2 void steps(std::uint64_t seed, std::uint64_t stream, float* out, std::size_t n) {
  LaneRandom random = lane_random(seed, stream);
  for (std::size_t i = 0; i + 8 <= n; i += 8)
    _mm256_storeu_ps(out + i, exponential(random));
}

PERFUSE_LANES_AVX2 void hg_cosines(std::uint64_t seed, std::uint64_t stream, float g, float* out,
                                   std::size_t n) {
  TransportLayer layer;
  layer.g = g;
  Geometry geometry;
  geometry.layers = {layer};
  const LaneLayers t = lane_layers(geometry);
  LaneRandom random = lane_random(seed, stream);
  for (std::size_t i = 0; i + 8 <= n; i += 8)
    _mm256_storeu_ps(out + i, hg_cosine(t, _mm256_setzero_si256(), uniform(random)));
}

PERFUSE_LANES_AVX2 void azimuths(std::uint64_t seed, std::uint64_t stream, float* c, float* s,
                                 std::size_t n) {
  LaneRandom random = lane_random(seed, stream);
  for (std::size_t i = 0; i + 8 <= n; i += 8) {
    __m256 cos_psi, sin_psi;
    azimuth(random, cos_psi, sin_psi);
    _mm256_storeu_ps(c + i, cos_psi);
    _mm256_storeu_ps(s + i, sin_psi);
  }
}

PERFUSE_LANES_AVX2 void reflectances(double n1, double n2, const float* ca1, float* r, float* ca2,
                                     std::size_t n) {
  TransportLayer layer;
  layer.n = n1;
  layer.n_above = layer.n_below = n2;
  layer.cos_critical_up = layer.cos_critical_down = n1 > n2 ? std::sqrt(1 - (n2 / n1) * (n2 / n1)) : 0.0;
  Geometry geometry;
  geometry.layers = {layer};
  const LaneLayers t = lane_layers(geometry);
  const __m256i first = _mm256_setzero_si256();
  for (std::size_t i = 0; i + 8 <= n; i += 8) {
    __m256 transmitted;
    const __m256 reflected = boundary_reflectance(
        _mm256_loadu_ps(ca1 + i), layer_value(t.index_ratio_down, first), layer_value(t.normal_r_down, first),
        layer_value(t.cos_critical_down, first), layer_value(t.matched_down, first), transmitted);
    _mm256_storeu_ps(r + i, reflected);
    _mm256_storeu_ps(ca2 + i, transmitted);
  }
}

PERFUSE_LANES_AVX2 void rotations(float* ux, float* uy, float* uz, const float* cost, const float* cos_psi,
                                  const float* sin_psi, std::size_t n) {
  const __m256 all = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
  for (std::size_t i = 0; i + 8 <= n; i += 8) {
    Lanes p;
    p.ux = _mm256_loadu_ps(ux + i);
    p.uy = _mm256_loadu_ps(uy + i);
    p.uz = _mm256_loadu_ps(uz + i);
    rotate(p, _mm256_loadu_ps(cost + i), _mm256_loadu_ps(cos_psi + i), _mm256_loadu_ps(sin_psi + i), all);
    _mm256_storeu_ps(ux + i, p.ux);
    _mm256_storeu_ps(uy + i, p.uy);
    _mm256_storeu_ps(uz + i, p.uz);
  }
}

PERFUSE_LANES_AVX2 void logs(const float* x, float* y, std::size_t n) {
  for (std::size_t i = 0; i + 8 <= n; i += 8)
    _mm256_storeu_ps(y + i, log_ps(_mm256_loadu_ps(x + i)));
}

}  // namespace
}  // namespace lanes

void sample_steps_lanes(std::uint64_t seed, std::uint64_t stream, float* out, std::size_t n) {
  lanes::steps(seed, stream, out, n);
}
void sample_hg_cosines_lanes(std::uint64_t seed, std::uint64_t stream, float g, float* out, std::size_t n) {
  lanes::hg_cosines(seed, stream, g, out, n);
}
void sample_azimuths_lanes(std::uint64_t seed, std::uint64_t stream, float* c, float* s, std::size_t n) {
  lanes::azimuths(seed, stream, c, s, n);
}
void log_lanes(const float* x, float* y, std::size_t n) {
  lanes::logs(x, y, n);
}
void boundary_reflectance_lanes(double n1, double n2, const float* ca1, float* r, float* ca2, std::size_t n) {
  lanes::reflectances(n1, n2, ca1, r, ca2, n);
}
void rotate_lanes(float* ux, float* uy, float* uz, const float* cost, const float* cos_psi,
                  const float* sin_psi, std::size_t n) {
  lanes::rotations(ux, uy, uz, cost, cos_psi, sin_psi, n);
}

#else  // no AVX2 in this build

void sample_steps_lanes(std::uint64_t, std::uint64_t, float*, std::size_t) {}
void sample_hg_cosines_lanes(std::uint64_t, std::uint64_t, float, float*, std::size_t) {}
void sample_azimuths_lanes(std::uint64_t, std::uint64_t, float*, float*, std::size_t) {}
void log_lanes(const float*, float*, std::size_t) {}
void boundary_reflectance_lanes(double, double, const float*, float*, float*, std::size_t) {}
void rotate_lanes(float*, float*, float*, const float*, const float*, const float*, std::size_t) {}

#endif

}  // namespace perfuse::spectral::detail
