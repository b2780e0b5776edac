// photon_lanes.cpp — the AVX2 photon lanes' loop; the contract is in photon_lanes.h, the vector pieces in
// photon_lane_math.h.
//
// Every function that uses AVX2 carries PERFUSE_LANES_AVX2 (target "avx2,fma") and is reached only after
// cpu_has_avx2_fma(): the rest of the library stays baseline x86-64 (perfuse/base/simd.h).
#include "photon_lanes.h"

#include <algorithm>

#include "perfuse/base/simd.h"
#include "photon_lane_math.h"

namespace perfuse::spectral::detail {

#if defined(PERFUSE_HAVE_LANES)

namespace lanes {
namespace {

// Groups of eight lanes traced side by side (see trace). Two or three groups measured 2–6 % faster than
// one (docs/spectral.md), within the noise of a loaded machine: one, the simplest. Rebuild with
// -DPERFUSE_LANE_GROUPS=2 to measure again (the groups change which random numbers a seed draws).
#ifndef PERFUSE_LANE_GROUPS
#define PERFUSE_LANE_GROUPS 1
#endif
constexpr int kLaneGroups = PERFUSE_LANE_GROUPS;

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
}  // namespace lanes

bool photon_lanes_available(const Geometry& geometry) {
  return cpu_has_avx2_fma() && !geometry.layers.empty() &&
         static_cast<int>(geometry.layers.size()) <= kMaxLaneLayers;
}

void trace_chunk_lanes(const Geometry& geometry, std::uint64_t seed, std::uint64_t chunk, std::int64_t count,
                       SlabTally& tally) {
  const lanes::LaneLayers layers = lanes::lane_layers(geometry);
  lanes::trace<lanes::kLaneGroups>(layers, seed, chunk, count, tally);
}

#else  // no AVX2 in this build: the scalar kernel always

bool photon_lanes_available(const Geometry&) {
  return false;
}
void trace_chunk_lanes(const Geometry&, std::uint64_t, std::uint64_t, std::int64_t, SlabTally&) {}

#endif

}  // namespace perfuse::spectral::detail
