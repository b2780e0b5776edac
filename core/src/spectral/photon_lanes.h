// photon_lanes.h — the AVX2 photon-lane kernel of monte_carlo.cpp (MCML's scheme, eight packets per
// vector): the loop in photon_lanes.cpp, its vector pieces in photon_lane_math.h, test hooks in
// photon_lane_probes.cpp. Private to core/src/spectral; photon_transport.h's scalar Packet is the
// reference it is tested against (tests/core/spectral/photon_lanes_test.cpp).
//
// Eight packets travel side by side in single-precision lanes: each iteration moves every lane by one
// event (an interaction, or a boundary it reflects from or crosses), masked by what the lane is doing; a
// lane whose packet leaves the slab or loses the roulette is refilled with the chunk's next photon, so
// lanes stay busy until the chunk runs out. Each lane draws from its own xoshiro128++ stream seeded from
// (seed, 8 · chunk + lane), so a chunk's result depends on (seed, chunk, count) only, never on threads.
#pragma once

#include <cstddef>
#include <cstdint>

#include "photon_transport.h"

namespace perfuse::spectral::detail {

// Sums over one chunk's packets (weights of packets launched with 1 − Rsp).
struct SlabTally {
  double reflected = 0, reflected_squared = 0, absorbed = 0, transmitted = 0;
  // The scalar Packet's Tally interface.
  void absorb(double w) { absorbed += w; }
  void reflect(double w, const double*) {
    reflected += w;
    reflected_squared += w * w;
  }
  void transmit(double w) { transmitted += w; }
};

// Layers one vector of lanes can index (one layer's parameters per float of a 256-bit register).
constexpr int kMaxLaneLayers = 8;
constexpr int kPhotonLanes = 8;

// True when the lanes can trace `geometry` (at most kMaxLaneLayers layers) on this CPU (AVX2 and FMA,
// and PERFUSE_SIMD is not "sse").
bool photon_lanes_available(const Geometry& geometry);

// Traces `count` packets of chunk `chunk` into `tally`, as trace_chunk<false> does with the scalar kernel
// (MCML's roulette at kRouletteThreshold). Requires photon_lanes_available(geometry).
void trace_chunk_lanes(const Geometry& geometry, std::uint64_t seed, std::uint64_t chunk, std::int64_t count,
                       SlabTally& tally);

// The kernel's samplers, for tests (require cpu_has_avx2_fma()). `n` is a multiple of 8; lane l of
// draw k is element 8 k + l, from the stream of (seed, stream + l) as trace_chunk_lanes seeds lane l.
// Step lengths in mean free paths, −ln ξ with ξ in (0, 1).
void sample_steps_lanes(std::uint64_t seed, std::uint64_t stream, float* steps, std::size_t n);
// Henyey–Greenstein deflection cosines for anisotropy g.
void sample_hg_cosines_lanes(std::uint64_t seed, std::uint64_t stream, float g, float* cosines,
                             std::size_t n);
// cos ψ, sin ψ of a uniform azimuth.
void sample_azimuths_lanes(std::uint64_t seed, std::uint64_t stream, float* cos_psi, float* sin_psi,
                           std::size_t n);
// ln x of the kernel's vector logarithm for positive normal floats x.
void log_lanes(const float* x, float* y, std::size_t n);
// The reflectance a packet meets going from index n1 into n2 at incidence cosines ca1 (0 when n1 = n2,
// 1 under total internal reflection, else Fresnel's), and the transmitted cosines ca2.
void boundary_reflectance_lanes(double n1, double n2, const float* ca1, float* r, float* ca2, std::size_t n);
// Directions (ux, uy, uz) deflected in place by cos θ = cost and azimuth (cos ψ, sin ψ) (MCML's Spin).
void rotate_lanes(float* ux, float* uy, float* uz, const float* cost, const float* cos_psi,
                  const float* sin_psi, std::size_t n);

}  // namespace perfuse::spectral::detail
