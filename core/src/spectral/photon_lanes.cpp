// photon_lanes.cpp — the AVX2 photon lanes; the contract is in photon_lanes.h.
//
// Every function that uses AVX2 carries PERFUSE_LANES_AVX2 (target "avx2,fma") and is reached only after
// cpu_has_avx2_fma(): the rest of the library stays baseline x86-64 (perfuse/base/simd.h).
#include "photon_lanes.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "perfuse/base/simd.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define PERFUSE_HAVE_LANES 1
#define PERFUSE_LANES_AVX2 __attribute__((target("avx2,fma")))
#endif

namespace perfuse::spectral::detail {

#if defined(PERFUSE_HAVE_LANES)

namespace {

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

// Groups of eight lanes traced side by side (see trace). Two or three groups measured 2–6 % faster than
// one (docs/spectral.md), within the noise of a loaded machine: one, the simplest. Rebuild with
// -DPERFUSE_LANE_GROUPS=2 to measure again (the groups change which random numbers a seed draws).
#ifndef PERFUSE_LANE_GROUPS
#define PERFUSE_LANE_GROUPS 1
#endif
constexpr int kLaneGroups = PERFUSE_LANE_GROUPS;

LaneLayers lane_layers(const Geometry& geometry) {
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

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// xoshiro128++ (Blackman & Vigna), one 32-bit stream per lane.
struct LaneRandom {
  __m256i s0, s1, s2, s3;
};

PERFUSE_LANES_AVX2 LaneRandom lane_random(std::uint64_t seed, std::uint64_t stream) {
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

// What one iteration did to a group's lanes: which left by the top or the bottom, which finished
// (left, or lost the roulette).
struct LaneEvents {
  __m256 escaped_top, escaped_bottom;
  int done_bits = 0;
};

// A group of eight lanes: their packets, their random streams, which of them trace a photon of the chunk
// (active_bits) and the weight they have deposited (in double).
struct LaneGroup {
  Lanes p;
  LaneRandom random;
  int active_bits = 0;
  __m256d absorbed_low, absorbed_high;
};

PERFUSE_LANES_AVX2 inline __m256 lane_mask(int bits) {
  const __m256i lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  return _mm256_castsi256_ps(
      _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(bits), lane_bit), lane_bit));
}

PERFUSE_LANES_AVX2 inline void launch(const LaneLayers& t, Lanes& p, __m256 restart) {
  const __m256 zero = _mm256_setzero_ps();
  p.z = _mm256_blendv_ps(p.z, zero, restart);
  p.ux = _mm256_blendv_ps(p.ux, zero, restart);
  p.uy = _mm256_blendv_ps(p.uy, zero, restart);
  p.uz = _mm256_blendv_ps(p.uz, _mm256_set1_ps(1.0f), restart);
  p.w = _mm256_blendv_ps(p.w, _mm256_set1_ps(t.launch_weight), restart);
  p.step = _mm256_blendv_ps(p.step, zero, restart);
  p.layer = _mm256_andnot_si256(_mm256_castps_si256(restart), p.layer);
}

// One event for every lane of `g`: to the next interaction (deposit, scatter) or to the layer's
// boundary (reflect, refract, leave), then the roulette.
PERFUSE_LANES_AVX2 inline LaneEvents advance(const LaneLayers& t, LaneGroup& g) {
  Lanes& p = g.p;
  const __m256 zero = _mm256_setzero_ps();
  const __m256 active = lane_mask(g.active_bits);
  // A new step where the last one is used up.
  p.step = _mm256_blendv_ps(p.step, exponential(g.random), _mm256_cmp_ps(p.step, zero, _CMP_EQ_OQ));
  // To the next interaction, or to the layer's boundary if that comes first.
  const __m256 s = _mm256_mul_ps(p.step, layer_value(t.inv_mut, p.layer));  // mm; infinity when clear
  const __m256 down = _mm256_cmp_ps(p.uz, zero, _CMP_GT_OQ);
  const __m256 up = _mm256_cmp_ps(p.uz, zero, _CMP_LT_OQ);
  const __m256 z_top = layer_value(t.z_top, p.layer), z_bottom = layer_value(t.z_bottom, p.layer);
  const __m256 boundary = _mm256_blendv_ps(z_top, z_bottom, down);
  const __m256 distance = _mm256_sub_ps(boundary, p.z);
  const __m256 dz = _mm256_mul_ps(s, p.uz);
  const __m256 crosses = _mm256_or_ps(_mm256_and_ps(down, _mm256_cmp_ps(dz, distance, _CMP_GT_OQ)),
                                      _mm256_and_ps(up, _mm256_cmp_ps(dz, distance, _CMP_LT_OQ)));
  const __m256 cross = _mm256_and_ps(crosses, active);
  const __m256 interact = _mm256_andnot_ps(crosses, active);
  // Crossing lanes keep the rest of their step (unchanged in a clear layer, where μt = 0).
  const __m256 to_boundary = _mm256_div_ps(distance, p.uz);
  const __m256 left = _mm256_max_ps(_mm256_fnmadd_ps(to_boundary, layer_value(t.mut, p.layer), p.step), zero);
  p.step = _mm256_and_ps(left, crosses);
  p.z = _mm256_blendv_ps(_mm256_min_ps(_mm256_max_ps(_mm256_add_ps(p.z, dz), z_top), z_bottom), boundary,
                         crosses);
  // One draw serves two exclusive uses: Henyey–Greenstein for interacting lanes, Fresnel for crossing.
  const __m256 xi = uniform(g.random);
  // Interaction: deposit μa/μt of the weight, scatter.
  const __m256 kept = _mm256_mul_ps(p.w, layer_value(t.albedo, p.layer));
  const __m256 deposit = _mm256_and_ps(_mm256_sub_ps(p.w, kept), interact);
  g.absorbed_low = _mm256_add_pd(g.absorbed_low, _mm256_cvtps_pd(_mm256_castps256_ps128(deposit)));
  g.absorbed_high = _mm256_add_pd(g.absorbed_high, _mm256_cvtps_pd(_mm256_extractf128_ps(deposit, 1)));
  p.w = _mm256_blendv_ps(p.w, kept, interact);
  __m256 cos_psi, sin_psi;
  azimuth(g.random, cos_psi, sin_psi);
  rotate(p, hg_cosine(t, p.layer, xi), cos_psi, sin_psi, interact);
  // Boundary: reflect, refract into the next layer, or leave the slab.
  LaneEvents events{zero, zero, 0};
  if (_mm256_movemask_ps(cross))
    events.done_bits = cross_boundary(t, p, cross, xi, events.escaped_top, events.escaped_bottom);
  // Russian roulette below MCML's 1e-4 (survive 1 in 10 with 10× the weight); a weight of 0 (a pure
  // absorber) ends the packet.
  const __m256 low = _mm256_andnot_ps(
      _mm256_or_ps(events.escaped_top, events.escaped_bottom),
      _mm256_and_ps(active, _mm256_cmp_ps(p.w, _mm256_set1_ps(float(kRouletteThreshold)), _CMP_LT_OQ)));
  if (_mm256_movemask_ps(low)) {
    const __m256 survive =
        _mm256_and_ps(_mm256_cmp_ps(uniform(g.random), _mm256_set1_ps(float(kRouletteSurvival)), _CMP_LT_OQ),
                      _mm256_cmp_ps(p.w, zero, _CMP_GT_OQ));
    p.w = _mm256_blendv_ps(p.w, _mm256_mul_ps(p.w, _mm256_set1_ps(float(1 / kRouletteSurvival))),
                           _mm256_and_ps(low, survive));
    events.done_bits |= _mm256_movemask_ps(_mm256_andnot_ps(survive, low));
  }
  return events;
}

// Tallies the packets that left, and gives every finished lane the chunk's next photon (in lane
// order); once the chunk has none left, the lane retires and traces a photon nobody counts.
PERFUSE_LANES_AVX2 inline void finish(const LaneLayers& t, LaneGroup& g, const LaneEvents& events,
                                      std::int64_t& launched, std::int64_t count, SlabTally& tally) {
  alignas(32) float weights[8];
  _mm256_store_ps(weights, g.p.w);
  const int top_bits = _mm256_movemask_ps(events.escaped_top);
  const int bottom_bits = _mm256_movemask_ps(events.escaped_bottom);
  for (int lane = 0; lane < kPhotonLanes; ++lane) {
    const int bit = 1 << lane;
    if (!(events.done_bits & bit)) continue;
    const double weight = weights[lane];
    if (top_bits & bit) {
      tally.reflected += weight;
      tally.reflected_squared += weight * weight;
    } else if (bottom_bits & bit) {
      tally.transmitted += weight;
    }
    if (launched < count) {
      ++launched;
    } else {
      g.active_bits &= ~bit;
    }
  }
  launch(t, g.p, lane_mask(events.done_bits));
}

// kGroups groups of eight lanes side by side: each iteration's chain of dependent operations (the
// logarithm, the boundary test, the rotation's square root and division) is independent between
// groups, so the processor overlaps them.
template <int kGroups>
PERFUSE_LANES_AVX2 void trace(const LaneLayers& t, std::uint64_t seed, std::uint64_t chunk,
                              std::int64_t count, SlabTally& tally) {
  LaneGroup groups[kGroups];
  std::int64_t launched = 0;
  for (int k = 0; k < kGroups; ++k) {
    LaneGroup& g = groups[k];
    g.random = lane_random(seed, kGroups * kPhotonLanes * chunk + kPhotonLanes * k);
    g.absorbed_low = g.absorbed_high = _mm256_setzero_pd();
    g.p.z = g.p.ux = g.p.uy = g.p.w = g.p.step = _mm256_setzero_ps();
    g.p.uz = _mm256_set1_ps(1.0f);
    g.p.layer = _mm256_setzero_si256();
    launch(t, g.p, lane_mask(0xFF));
    // Lanes beyond the chunk's photons start retired.
    const std::int64_t here = std::min<std::int64_t>(count - launched, kPhotonLanes);
    g.active_bits = here > 0 ? (1 << here) - 1 : 0;
    launched += here > 0 ? here : 0;
  }
  for (;;) {
    int busy = 0;
    for (int k = 0; k < kGroups; ++k)
      busy |= groups[k].active_bits;
    if (!busy) break;
    LaneEvents events[kGroups];
    for (int k = 0; k < kGroups; ++k)
      events[k] = advance(t, groups[k]);
    for (int k = 0; k < kGroups; ++k)
      if (events[k].done_bits) finish(t, groups[k], events[k], launched, count, tally);
  }
  for (const LaneGroup& g : groups) {
    alignas(32) double absorbed[8];
    _mm256_store_pd(absorbed, g.absorbed_low);
    _mm256_store_pd(absorbed + 4, g.absorbed_high);
    for (double a : absorbed)
      tally.absorbed += a;
  }
}

}  // namespace

bool photon_lanes_available(const Geometry& geometry) {
  return cpu_has_avx2_fma() && !geometry.layers.empty() &&
         static_cast<int>(geometry.layers.size()) <= kMaxLaneLayers;
}

void trace_chunk_lanes(const Geometry& geometry, std::uint64_t seed, std::uint64_t chunk, std::int64_t count,
                       SlabTally& tally) {
  const LaneLayers layers = lane_layers(geometry);
  trace<kLaneGroups>(layers, seed, chunk, count, tally);
}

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

void sample_steps_lanes(std::uint64_t seed, std::uint64_t stream, float* out, std::size_t n) {
  steps(seed, stream, out, n);
}
void sample_hg_cosines_lanes(std::uint64_t seed, std::uint64_t stream, float g, float* out, std::size_t n) {
  hg_cosines(seed, stream, g, out, n);
}
void sample_azimuths_lanes(std::uint64_t seed, std::uint64_t stream, float* c, float* s, std::size_t n) {
  azimuths(seed, stream, c, s, n);
}
void log_lanes(const float* x, float* y, std::size_t n) {
  logs(x, y, n);
}
void boundary_reflectance_lanes(double n1, double n2, const float* ca1, float* r, float* ca2, std::size_t n) {
  reflectances(n1, n2, ca1, r, ca2, n);
}
void rotate_lanes(float* ux, float* uy, float* uz, const float* cost, const float* cos_psi,
                  const float* sin_psi, std::size_t n) {
  rotations(ux, uy, uz, cost, cos_psi, sin_psi, n);
}

#else  // no AVX2 in this build: the scalar kernel always

bool photon_lanes_available(const Geometry&) {
  return false;
}
void trace_chunk_lanes(const Geometry&, std::uint64_t, std::uint64_t, std::int64_t, SlabTally&) {}
void sample_steps_lanes(std::uint64_t, std::uint64_t, float*, std::size_t) {}
void sample_hg_cosines_lanes(std::uint64_t, std::uint64_t, float, float*, std::size_t) {}
void sample_azimuths_lanes(std::uint64_t, std::uint64_t, float*, float*, std::size_t) {}
void log_lanes(const float*, float*, std::size_t) {}
void boundary_reflectance_lanes(double, double, const float*, float*, float*, std::size_t) {}
void rotate_lanes(float*, float*, float*, const float*, const float*, const float*, std::size_t) {}

#endif

}  // namespace perfuse::spectral::detail
