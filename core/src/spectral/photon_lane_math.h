// photon_lane_math.h — the vector pieces of the AVX2 photon lanes (photon_lanes.h): a layer table one
// float per layer, xoshiro128++ lanes, the logarithm, the azimuth, Henyey–Greenstein, MCML's Spin and
// Fresnel, eight lanes at a time. Private to core/src/spectral; included by photon_lanes.cpp (the
// kernel) and photon_lane_probes.cpp (the test hooks) only, both of which reach it after
// cpu_has_avx2_fma(). Every function carries PERFUSE_LANES_AVX2 (target "avx2,fma").
#pragma once

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "photon_lanes.h"

#define PERFUSE_HAVE_LANES 1
#define PERFUSE_LANES_AVX2 __attribute__((target("avx2,fma")))

namespace perfuse::spectral::detail::lanes {

// One layer's parameters per float, indexed by a lane's layer with a permute (a one-register gather).
struct LaneLayers {
  alignas(32) float z_top[8], z_bottom[8];  // mm
  alignas(32) float mut[8], inv_mut[8];     // μt, 1/μt (infinity in a clear layer)
  alignas(32) float albedo[8];              // μs/μt: the weight kept at an interaction
  alignas(32) float hg_one_minus_g2[8], hg_one_plus_g2[8], hg_one_minus_g[8], hg_two_g[8], hg_inv_2g[8];
  alignas(32) float isotropic[8];                              // all bits set where g = 0
  alignas(32) float index_ratio_up[8], index_ratio_down[8];    // n / n_above, n / n_below (Snell)
  alignas(32) float normal_r_up[8], normal_r_down[8];          // Fresnel reflectance at normal incidence
  alignas(32) float cos_critical_up[8], cos_critical_down[8];  // total internal reflection at |uz| <= these
  alignas(32) float matched_up[8], matched_down[8];            // all bits set where the indices are equal
  int last_layer = 0;
  float launch_weight = 1;
};

inline LaneLayers lane_layers(const Geometry& geometry) {
  LaneLayers t{};
  float all_bits;
  const std::uint32_t ones = ~0u;
  std::memcpy(&all_bits, &ones, sizeof all_bits);
  const int count = static_cast<int>(geometry.layers.size());
  for (int i = 0; i < kMaxLaneLayers; ++i) {
    const TransportLayer& L = geometry.layers[i < count ? i : count - 1];
    t.z_top[i] = static_cast<float>(L.z_top);
    t.z_bottom[i] = static_cast<float>(L.z_bottom);
    t.mut[i] = static_cast<float>(L.mut);
    t.inv_mut[i] = static_cast<float>(L.inv_mut);
    t.albedo[i] = static_cast<float>(L.mut > 0 ? L.mus / L.mut : 1.0);
    t.hg_one_minus_g2[i] = static_cast<float>(1 - L.g * L.g);
    t.hg_one_plus_g2[i] = static_cast<float>(1 + L.g * L.g);
    t.hg_one_minus_g[i] = static_cast<float>(1 - L.g);
    t.hg_two_g[i] = static_cast<float>(2 * L.g);
    t.hg_inv_2g[i] = static_cast<float>(L.g != 0 ? 1 / (2 * L.g) : 0.0);
    t.isotropic[i] = L.g == 0 ? all_bits : 0.0f;
    t.index_ratio_up[i] = static_cast<float>(L.n / L.n_above);
    t.index_ratio_down[i] = static_cast<float>(L.n / L.n_below);
    const auto normal_r = [&](double n_out) {
      const double r = (n_out - L.n) / (n_out + L.n);
      return static_cast<float>(r * r);
    };
    t.normal_r_up[i] = normal_r(L.n_above);
    t.normal_r_down[i] = normal_r(L.n_below);
    t.cos_critical_up[i] = static_cast<float>(L.cos_critical_up);
    t.cos_critical_down[i] = static_cast<float>(L.cos_critical_down);
    t.matched_up[i] = L.n == L.n_above ? all_bits : 0.0f;
    t.matched_down[i] = L.n == L.n_below ? all_bits : 0.0f;
  }
  t.last_layer = count - 1;
  t.launch_weight = static_cast<float>(1 - geometry.specular_reflectance);
  return t;
}

inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// xoshiro128++ (Blackman & Vigna), one 32-bit stream per lane.
struct LaneRandom {
  __m256i s0, s1, s2, s3;
};

PERFUSE_LANES_AVX2 inline LaneRandom lane_random(std::uint64_t seed, std::uint64_t stream) {
  alignas(32) std::uint32_t state[4][8];
  for (int lane = 0; lane < kPhotonLanes; ++lane) {
    // A different mixing constant from the scalar kernel's streams: the two never share a state.
    std::uint64_t x =
        seed * 0xD1342543DE82EF95ull ^ (stream + lane + 0x2545F4914F6CDD1Dull) * 0x9E3779B97F4A7C15ull;
    const std::uint64_t a = splitmix64(x), b = splitmix64(x);
    state[0][lane] = static_cast<std::uint32_t>(a);
    state[1][lane] = static_cast<std::uint32_t>(a >> 32);
    state[2][lane] = static_cast<std::uint32_t>(b);
    state[3][lane] = static_cast<std::uint32_t>(b >> 32) | 1u;  // never the all-zero state
  }
  return {_mm256_load_si256(reinterpret_cast<const __m256i*>(state[0])),
          _mm256_load_si256(reinterpret_cast<const __m256i*>(state[1])),
          _mm256_load_si256(reinterpret_cast<const __m256i*>(state[2])),
          _mm256_load_si256(reinterpret_cast<const __m256i*>(state[3]))};
}

PERFUSE_LANES_AVX2 inline __m256i rotl(__m256i x, int k) {
  return _mm256_or_si256(_mm256_slli_epi32(x, k), _mm256_srli_epi32(x, 32 - k));
}

PERFUSE_LANES_AVX2 inline __m256i next_bits(LaneRandom& r) {
  const __m256i result = _mm256_add_epi32(rotl(_mm256_add_epi32(r.s0, r.s3), 7), r.s0);
  const __m256i t = _mm256_slli_epi32(r.s1, 9);
  r.s2 = _mm256_xor_si256(r.s2, r.s0);
  r.s3 = _mm256_xor_si256(r.s3, r.s1);
  r.s1 = _mm256_xor_si256(r.s1, r.s2);
  r.s0 = _mm256_xor_si256(r.s0, r.s3);
  r.s2 = _mm256_xor_si256(r.s2, t);
  r.s3 = rotl(r.s3, 11);
  return result;
}

// Uniform in [0, 1) on a 2^-24 grid.
PERFUSE_LANES_AVX2 inline __m256 uniform(LaneRandom& r) {
  return _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_srli_epi32(next_bits(r), 8)), _mm256_set1_ps(0x1.0p-24f));
}

// ln x for positive normal x (Cephes' logf: x = m 2^e with m in [√½, √2), a degree-9 polynomial in
// m − 1; relative error about 1e-7).
PERFUSE_LANES_AVX2 inline __m256 log_ps(__m256 x) {
  const __m256i bits = _mm256_castps_si256(x);
  __m256 e = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(126)));
  __m256 m = _mm256_castsi256_ps(_mm256_or_si256(_mm256_and_si256(bits, _mm256_set1_epi32(0x007FFFFF)),
                                                 _mm256_set1_epi32(0x3F000000)));  // [0.5, 1)
  const __m256 small = _mm256_cmp_ps(m, _mm256_set1_ps(0.707106781186547524f), _CMP_LT_OQ);
  e = _mm256_sub_ps(e, _mm256_and_ps(small, _mm256_set1_ps(1.0f)));
  m = _mm256_sub_ps(_mm256_add_ps(m, _mm256_and_ps(small, m)), _mm256_set1_ps(1.0f));
  const __m256 z = _mm256_mul_ps(m, m);
  __m256 y = _mm256_set1_ps(7.0376836292e-2f);
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(-1.1514610310e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(1.1676998740e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(-1.2420140846e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(1.4249322787e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(-1.6668057665e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(2.0000714765e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(-2.4999993993e-1f));
  y = _mm256_fmadd_ps(y, m, _mm256_set1_ps(3.3333331174e-1f));
  y = _mm256_mul_ps(_mm256_mul_ps(y, m), z);
  y = _mm256_fmadd_ps(e, _mm256_set1_ps(-2.12194440e-4f), y);
  y = _mm256_fnmadd_ps(_mm256_set1_ps(0.5f), z, y);
  return _mm256_fmadd_ps(e, _mm256_set1_ps(0.693359375f), _mm256_add_ps(m, y));
}

// A step in mean free paths, −ln ξ with ξ in [2^-31, 1 − 2^-24] (31 random bits: the exponential is
// cut only beyond 21.5 mean free paths, a probability of 5e-10).
PERFUSE_LANES_AVX2 inline __m256 exponential(LaneRandom& r) {
  const __m256i odd = _mm256_or_si256(_mm256_srli_epi32(next_bits(r), 1), _mm256_set1_epi32(1));
  __m256 xi = _mm256_mul_ps(_mm256_cvtepi32_ps(odd), _mm256_set1_ps(0x1.0p-31f));
  xi = _mm256_min_ps(xi, _mm256_set1_ps(0x1.fffffep-1f));
  return _mm256_sub_ps(_mm256_setzero_ps(), log_ps(xi));
}

// cos ψ and sin ψ of a uniform azimuth, without trigonometry: two random bits pick the quadrant q, the
// other thirty an angle a uniform in [−π/4, π/4) whose sine and cosine are Taylor polynomials (error
// below 2e-9 there); ψ = a + q π/2 is uniform on the circle.
PERFUSE_LANES_AVX2 inline void azimuth(LaneRandom& r, __m256& cos_psi, __m256& sin_psi) {
  const __m256i bits = next_bits(r);
  const __m256 f = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(bits, _mm256_set1_epi32(0x3FFFFFFF))),
                                 _mm256_set1_ps(0x1.0p-30f));
  const __m256 a = _mm256_mul_ps(_mm256_sub_ps(f, _mm256_set1_ps(0.5f)), _mm256_set1_ps(1.57079632679f));
  const __m256 a2 = _mm256_mul_ps(a, a);
  __m256 s = _mm256_set1_ps(1.0f / 362880);
  s = _mm256_fmadd_ps(s, a2, _mm256_set1_ps(-1.0f / 5040));
  s = _mm256_fmadd_ps(s, a2, _mm256_set1_ps(1.0f / 120));
  s = _mm256_fmadd_ps(s, a2, _mm256_set1_ps(-1.0f / 6));
  s = _mm256_fmadd_ps(_mm256_mul_ps(s, a2), a, a);
  __m256 c = _mm256_set1_ps(-1.0f / 3628800);
  c = _mm256_fmadd_ps(c, a2, _mm256_set1_ps(1.0f / 40320));
  c = _mm256_fmadd_ps(c, a2, _mm256_set1_ps(-1.0f / 720));
  c = _mm256_fmadd_ps(c, a2, _mm256_set1_ps(1.0f / 24));
  c = _mm256_fmadd_ps(c, a2, _mm256_set1_ps(-0.5f));
  c = _mm256_fmadd_ps(c, a2, _mm256_set1_ps(1.0f));
  // Quarter turns: q = 1 → (−s, c), 2 → (−c, −s), 3 → (s, −c).
  const __m256i q0 = _mm256_slli_epi32(bits, 1);  // bit 30 of bits, at the sign
  const __m256i q1 = bits;                        // bit 31, at the sign
  const __m256 swap = _mm256_castsi256_ps(_mm256_srai_epi32(q0, 31));
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256 cos_sign = _mm256_and_ps(_mm256_castsi256_ps(_mm256_xor_si256(q0, q1)), sign);
  const __m256 sin_sign = _mm256_and_ps(_mm256_castsi256_ps(q1), sign);
  cos_psi = _mm256_xor_ps(_mm256_blendv_ps(c, s, swap), cos_sign);
  sin_psi = _mm256_xor_ps(_mm256_blendv_ps(s, c, swap), sin_sign);
}

PERFUSE_LANES_AVX2 inline __m256 layer_value(const float* table, __m256i layer) {
  return _mm256_permutevar8x32_ps(_mm256_load_ps(table), layer);
}

// Henyey–Greenstein cos θ (docs/science.md Eq 2.15) for the lanes' layers, from ξ in [0, 1).
PERFUSE_LANES_AVX2 inline __m256 hg_cosine(const LaneLayers& t, __m256i layer, __m256 xi) {
  const __m256 denominator =
      _mm256_fmadd_ps(layer_value(t.hg_two_g, layer), xi, layer_value(t.hg_one_minus_g, layer));
  const __m256 temp = _mm256_div_ps(layer_value(t.hg_one_minus_g2, layer), denominator);
  __m256 cost = _mm256_mul_ps(_mm256_fnmadd_ps(temp, temp, layer_value(t.hg_one_plus_g2, layer)),
                              layer_value(t.hg_inv_2g, layer));
  const __m256 isotropic = _mm256_fmsub_ps(_mm256_set1_ps(2.0f), xi, _mm256_set1_ps(1.0f));
  cost = _mm256_blendv_ps(cost, isotropic, layer_value(t.isotropic, layer));
  return _mm256_min_ps(_mm256_max_ps(cost, _mm256_set1_ps(-1.0f)), _mm256_set1_ps(1.0f));
}

PERFUSE_LANES_AVX2 inline __m256 abs_ps(__m256 x) {
  return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), x);
}

struct Lanes {
  __m256 z, ux, uy, uz, w, step;  // step: what is left of the current step, in mean free paths (0: draw)
  __m256i layer;
};

// MCML's Spin: deflect (ux, uy, uz) by cos θ = cost and azimuth (cos ψ, sin ψ).
PERFUSE_LANES_AVX2 inline void rotate(Lanes& p, __m256 cost, __m256 cos_psi, __m256 sin_psi, __m256 mask) {
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 sint = _mm256_sqrt_ps(_mm256_max_ps(_mm256_fnmadd_ps(cost, cost, one), _mm256_setzero_ps()));
  const __m256 a = _mm256_mul_ps(sint, cos_psi), b = _mm256_mul_ps(sint, sin_psi);
  // sin of the polar angle from ux² + uy², not from 1 − uz²: near the poles, where forward scattering
  // often puts a packet, uz is 1 to within a few float steps and 1 − uz² would have no digits left.
  const __m256 t2 = _mm256_fmadd_ps(p.ux, p.ux, _mm256_mul_ps(p.uy, p.uy));
  const __m256 normal = _mm256_cmp_ps(t2, _mm256_set1_ps(1e-12f), _CMP_LT_OQ);
  const __m256 temp = _mm256_sqrt_ps(_mm256_max_ps(t2, _mm256_set1_ps(1e-12f)));
  const __m256 inv_temp = _mm256_div_ps(one, temp);
  __m256 ux = _mm256_fmadd_ps(_mm256_fmsub_ps(_mm256_mul_ps(a, p.ux), p.uz, _mm256_mul_ps(b, p.uy)), inv_temp,
                              _mm256_mul_ps(p.ux, cost));
  __m256 uy = _mm256_fmadd_ps(_mm256_fmadd_ps(_mm256_mul_ps(a, p.uy), p.uz, _mm256_mul_ps(b, p.ux)), inv_temp,
                              _mm256_mul_ps(p.uy, cost));
  __m256 uz = _mm256_fnmadd_ps(a, temp, _mm256_mul_ps(p.uz, cost));
  // Along ±z: the deflection itself (MCML's COSZERO branch).
  const __m256 sign = _mm256_and_ps(p.uz, _mm256_set1_ps(-0.0f));
  ux = _mm256_blendv_ps(ux, a, normal);
  uy = _mm256_blendv_ps(uy, b, normal);
  uz = _mm256_blendv_ps(uz, _mm256_xor_ps(cost, sign), normal);
  p.ux = _mm256_blendv_ps(p.ux, ux, mask);
  p.uy = _mm256_blendv_ps(p.uy, uy, mask);
  p.uz = _mm256_blendv_ps(p.uz, uz, mask);
}

// MCML's RFresnel for lanes at a boundary with incidence cosine ca1 and index ratio n1/n2: the reflectance,
// and in `ca2` the transmitted cosine.
PERFUSE_LANES_AVX2 inline __m256 fresnel(__m256 ca1, __m256 ratio, __m256 normal_r, __m256& ca2) {
  const __m256 one = _mm256_set1_ps(1.0f), zero = _mm256_setzero_ps();
  const __m256 sa1 =
      _mm256_sqrt_ps(_mm256_max_ps(_mm256_mul_ps(_mm256_sub_ps(one, ca1), _mm256_add_ps(one, ca1)), zero));
  const __m256 sa2 = _mm256_mul_ps(ratio, sa1);
  // ca2² = 1 − ratio² (1 − ca1²): written so, it keeps more digits next to the critical angle than
  // 1 − sa2² does.
  const __m256 ratio2 = _mm256_mul_ps(ratio, ratio);
  ca2 = _mm256_sqrt_ps(
      _mm256_max_ps(_mm256_fmadd_ps(ratio2, _mm256_mul_ps(ca1, ca1), _mm256_sub_ps(one, ratio2)), zero));
  const __m256 cap = _mm256_fmsub_ps(ca1, ca2, _mm256_mul_ps(sa1, sa2));
  const __m256 cam = _mm256_fmadd_ps(ca1, ca2, _mm256_mul_ps(sa1, sa2));
  const __m256 sap = _mm256_fmadd_ps(sa1, ca2, _mm256_mul_ps(ca1, sa2));
  const __m256 sam = _mm256_fmsub_ps(sa1, ca2, _mm256_mul_ps(ca1, sa2));
  const __m256 numerator = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), _mm256_mul_ps(sam, sam)),
                                         _mm256_fmadd_ps(cam, cam, _mm256_mul_ps(cap, cap)));
  const __m256 denominator = _mm256_mul_ps(_mm256_mul_ps(sap, sap), _mm256_mul_ps(cam, cam));
  const __m256 r = _mm256_div_ps(numerator, denominator);
  // Near normal incidence (sa1 ≈ 0, where the quotient is 0/0) the normal reflectance, as MCML.
  const __m256 near_normal = _mm256_cmp_ps(sa1, _mm256_set1_ps(1e-6f), _CMP_LT_OQ);
  ca2 = _mm256_blendv_ps(ca2, ca1, near_normal);
  return _mm256_blendv_ps(r, normal_r, near_normal);
}

// The reflectance at a boundary as the scalar Packet chooses it: 0 where the indices match (`matched`),
// 1 at or below the critical cosine and at grazing incidence (MCML's COS90D), Fresnel between; `ca2` the
// transmitted cosine (ca1 where matched).
PERFUSE_LANES_AVX2 inline __m256 boundary_reflectance(__m256 ca1, __m256 ratio, __m256 normal_r,
                                                      __m256 cos_critical, __m256 matched, __m256& ca2) {
  __m256 r = fresnel(ca1, ratio, normal_r, ca2);
  const __m256 all_reflected =
      _mm256_cmp_ps(ca1, _mm256_max_ps(cos_critical, _mm256_set1_ps(1e-6f)), _CMP_LE_OQ);
  r = _mm256_blendv_ps(r, _mm256_set1_ps(1.0f), all_reflected);
  ca2 = _mm256_blendv_ps(ca2, ca1, matched);
  return _mm256_andnot_ps(matched, r);
}

// Boundary events of the lanes in `cross` (at the boundary, z already there): Fresnel's all-or-none
// choice with ξ, escapes out of the slab tallied and returned as a lane mask.
PERFUSE_LANES_AVX2 inline int cross_boundary(const LaneLayers& t, Lanes& p, __m256 cross, __m256 xi,
                                             __m256& escaped_top, __m256& escaped_bottom) {
  const __m256 up = _mm256_cmp_ps(p.uz, _mm256_setzero_ps(), _CMP_LT_OQ);
  const __m256 matched =
      _mm256_blendv_ps(layer_value(t.matched_down, p.layer), layer_value(t.matched_up, p.layer), up);
  const __m256 ratio =
      _mm256_blendv_ps(layer_value(t.index_ratio_down, p.layer), layer_value(t.index_ratio_up, p.layer), up);
  const __m256 ca1 = abs_ps(p.uz);
  __m256 ca2 = ca1;
  __m256 transmitted = cross;
  const __m256 mismatched = _mm256_andnot_ps(matched, cross);
  if (_mm256_movemask_ps(mismatched)) {
    const __m256 normal_r =
        _mm256_blendv_ps(layer_value(t.normal_r_down, p.layer), layer_value(t.normal_r_up, p.layer), up);
    const __m256 cos_critical = _mm256_blendv_ps(layer_value(t.cos_critical_down, p.layer),
                                                 layer_value(t.cos_critical_up, p.layer), up);
    const __m256 r = boundary_reflectance(ca1, ratio, normal_r, cos_critical, matched, ca2);
    transmitted = _mm256_and_ps(cross, _mm256_cmp_ps(xi, r, _CMP_GE_OQ));
  }
  const __m256i top = _mm256_cmpeq_epi32(p.layer, _mm256_setzero_si256());
  const __m256i bottom = _mm256_cmpeq_epi32(p.layer, _mm256_set1_epi32(t.last_layer));
  escaped_top = _mm256_and_ps(_mm256_and_ps(transmitted, up), _mm256_castsi256_ps(top));
  escaped_bottom = _mm256_and_ps(_mm256_andnot_ps(up, transmitted), _mm256_castsi256_ps(bottom));
  const __m256 refracted = _mm256_andnot_ps(_mm256_or_ps(escaped_top, escaped_bottom), transmitted);
  const __m256 reflected = _mm256_andnot_ps(transmitted, cross);
  // Refracted: Snell into the next layer; reflected: uz turns over.
  p.ux = _mm256_blendv_ps(p.ux, _mm256_mul_ps(p.ux, ratio), refracted);
  p.uy = _mm256_blendv_ps(p.uy, _mm256_mul_ps(p.uy, ratio), refracted);
  const __m256 sign = _mm256_and_ps(p.uz, _mm256_set1_ps(-0.0f));
  p.uz = _mm256_blendv_ps(p.uz, _mm256_xor_ps(ca2, sign), refracted);
  p.uz = _mm256_blendv_ps(p.uz, _mm256_xor_ps(p.uz, _mm256_set1_ps(-0.0f)), reflected);
  // layer − 1 going up, + 1 going down (up is all bits, −1 as an integer).
  const __m256i step = _mm256_or_si256(_mm256_castps_si256(up), _mm256_set1_epi32(1));
  p.layer = _mm256_add_epi32(p.layer, _mm256_and_si256(step, _mm256_castps_si256(refracted)));
  return _mm256_movemask_ps(_mm256_or_ps(escaped_top, escaped_bottom));
}

}  // namespace perfuse::spectral::detail::lanes

#endif
