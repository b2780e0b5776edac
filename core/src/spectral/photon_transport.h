// photon_transport.h — the packet-tracing kernel shared by monte_carlo.cpp (MCML's scheme) and
// path_length_histogram.cpp (white Monte Carlo). Private to core/src/spectral.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "perfuse/spectral/monte_carlo.h"

namespace perfuse::spectral::detail {

// xoshiro256** (Blackman & Vigna), seeded through splitmix64: one independent stream per chunk.
class Random {
 public:
  Random(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t x = seed * 0x9E3779B97F4A7C15ull ^ (stream + 0x632BE59BD9B4E019ull) * 0xD1B54A32D192ED03ull;
    for (auto& s : state_)
      s = splitmix64(x);
  }
  std::uint64_t next() {
    const std::uint64_t r = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return r;
  }
  // Uniform in (0, 1): never 0 (log stays finite) and never 1.
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }
  // Exponential with mean 1 (a step length in mean free paths): Marsaglia and Tsang's ziggurat (2000),
  // exact in distribution; about 99 % of draws cost one 64-bit number, a table look-up and a compare,
  // instead of a logarithm.
  inline double exponential();

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::uint64_t state_[4];
};

// The 256-layer ziggurat for exp(−x) (Marsaglia & Tsang, "The ziggurat method for generating random
// variables", J. Stat. Softw. 5(8), 2000): layer i is [0, x[i]] × [f[i], f[i+1]] (x[1] = r, the tail's
// start; layer 0 is the base strip with the tail), all of area v; x[256] = 0, f = exp(−x).
struct ExponentialZiggurat {
  static constexpr double kR = 7.69711747013104972;
  static constexpr double kV = 0.0039496598225815571993;
  double x[257], f[257], ratio[256];  // ratio[i] = x[i+1] / x[i]: below it, a draw is inside
  ExponentialZiggurat() {
    x[0] = kV * std::exp(kR);
    x[1] = kR;
    for (int i = 2; i < 256; ++i)
      x[i] = -std::log(std::exp(-x[i - 1]) + kV / x[i - 1]);
    x[256] = 0;
    for (int i = 0; i <= 256; ++i)
      f[i] = std::exp(-x[i]);
    for (int i = 0; i < 256; ++i)
      ratio[i] = x[i + 1] / x[i];
  }
};
inline const ExponentialZiggurat kExponentialZiggurat;

inline double Random::exponential() {
  const ExponentialZiggurat& z = kExponentialZiggurat;
  for (;;) {
    const std::uint64_t bits = next();
    const int i = static_cast<int>(bits & 0xFF);
    const double u = static_cast<double>(bits >> 11) * 0x1.0p-53;  // [0, 1), independent of i's bits
    if (u < z.ratio[i]) return u * z.x[i];
    if (i == 0) return ExponentialZiggurat::kR - std::log(uniform());  // the tail: memoryless
    const double x = u * z.x[i];
    if (z.f[i] + (z.f[i + 1] - z.f[i]) * uniform() < std::exp(-x)) return x;
  }
}

struct TransportLayer {
  double z_top = 0, z_bottom = 0;  // mm
  double mua = 0, mus = 0, mut = 0, g = 0, n = 1;
  double hg_one_minus_g2 = 1, hg_one_plus_g2 = 1, hg_inv_2g = 0;  // 1 − g², 1 + g², 1/(2g) (0 when g = 0)
  double inv_mut = 0, inv_mus = 0;                                // 1/μt, 1/μs (infinity when 0)
  double absorbed_fraction = 0;                       // μa/μt (MCML's weight drop per interaction)
  double n_above = 1, n_below = 1;                    // indices of what lies above / below this layer
  double cos_critical_up = 0, cos_critical_down = 0;  // total internal reflection below these |uz|
};

struct Geometry {
  std::vector<TransportLayer> layers;
  double specular_reflectance = 0;
};

Geometry make_geometry(const LayeredSlab& slab);

// MCML's RFresnel: reflectance of unpolarised light from index n1 into n2 at incidence cosine ca1 (> 0);
// sets `ca2` to the transmitted cosine.
inline double fresnel_reflectance(double n1, double n2, double ca1, double& ca2) {
  if (n1 == n2) {
    ca2 = ca1;
    return 0.0;
  }
  if (ca1 > 1.0 - 1e-12) {
    ca2 = ca1;
    const double r = (n2 - n1) / (n2 + n1);
    return r * r;
  }
  if (ca1 < 1e-6) {
    ca2 = 0.0;
    return 1.0;
  }
  const double sa1 = std::sqrt(1 - ca1 * ca1);
  const double sa2 = n1 * sa1 / n2;
  if (sa2 >= 1.0) {
    ca2 = 0.0;
    return 1.0;
  }
  ca2 = std::sqrt(1 - sa2 * sa2);
  const double cap = ca1 * ca2 - sa1 * sa2, cam = ca1 * ca2 + sa1 * sa2;
  const double sap = sa1 * ca2 + ca1 * sa2, sam = sa1 * ca2 - ca1 * sa2;
  return 0.5 * sam * sam * (cam * cam + cap * cap) / (sap * sap * cam * cam);
}

struct Direction {
  double ux = 0, uy = 0, uz = 1;
};

// Henyey–Greenstein deflection (docs/science.md Eq 2.15) and a uniform azimuth, as MCML's Spin, with g and
// its constants from `layer`.
inline void scatter(Direction& u, const TransportLayer& layer, Random& random) {
  double cost;
  if (layer.g == 0) {
    cost = 2 * random.uniform() - 1;
  } else {
    const double temp = layer.hg_one_minus_g2 / (1 - layer.g + 2 * layer.g * random.uniform());
    cost = (layer.hg_one_plus_g2 - temp * temp) * layer.hg_inv_2g;
    cost = cost < -1 ? -1 : (cost > 1 ? 1 : cost);
  }
  const double sin2 = 1 - cost * cost;
  // A uniform azimuth as a uniform point (cx, cy) in the unit disc, by rejection from the square (no
  // trig): sinθ cosψ = cx · s and sinθ sinψ = cy · s with s = sqrt(sin²θ / (cx² + cy²)).
  double cx, cy, r2;
  do {
    cx = 2 * random.uniform() - 1;
    cy = 2 * random.uniform() - 1;
    r2 = cx * cx + cy * cy;
  } while (r2 > 1 || r2 < 1e-20);
  if (std::abs(u.uz) > 1 - 1e-12) {
    const double s = std::sqrt(sin2 / r2);
    u.ux = cx * s;
    u.uy = cy * s;
    u.uz = u.uz >= 0 ? cost : -cost;
    return;
  }
  // MCML's rotation, ux' = (a ux uz − b uy) / t + ux cosθ etc. with t = sqrt(1 − uz²), a = cx s and
  // b = cy s, written with q = s / t so that it costs one square root and one division.
  const double one_minus_uz2 = 1 - u.uz * u.uz;
  const double q = std::sqrt(sin2 / (r2 * one_minus_uz2));
  const double ux = q * (cx * u.ux * u.uz - cy * u.uy) + u.ux * cost;
  const double uy = q * (cx * u.uy * u.uz + cy * u.ux) + u.uy * cost;
  const double uz = u.uz * cost - q * cx * one_minus_uz2;
  u.ux = ux;
  u.uy = uy;
  u.uz = uz;
}

constexpr double kRouletteThreshold = 1e-4;
constexpr double kRouletteSurvival = 0.1;

// One packet in flight. kWhite = false: MCML's scheme (steps from μt, weight × μs/μt per interaction).
// kWhite = true: steps from μs, continuous Beer–Lambert loss exp(−μa ℓ) along each step (the scheme
// whose path lengths can be reweighted); the weight is kept as exp(−τ) times a roulette factor, with
// τ the absorption optical depth so far, so a step costs no exponential. Tally provides absorb(dw)
// (MCML scheme only), reflect(w, paths) and transmit(w); `paths` holds the path length in each of the
// first two layers (white only). Roulette (survive 1 in 10 with 10× the weight) starts below
// `roulette_weight`: MCML's 1e-4 unless told otherwise (path_length_histogram.h says why the white run
// uses more).
template <bool kWhite>
struct Packet {
  double path_mm[2] = {0, 0};
  double w = 0;                               // MCML scheme
  double tau = 0, factor = 0, tau_limit = 0;  // white scheme: w = factor · exp(−τ), roulette at τ > tau_limit
  double z = 0;
  Direction u;
  int layer = 0;
  double step_left = 0;  // dimensionless (units of 1/μt, or 1/μs when white)
  const TransportLayer* L = nullptr;

  void launch(const Geometry& geometry, double roulette_weight) {
    path_mm[0] = path_mm[1] = 0;
    w = 1 - geometry.specular_reflectance;
    tau = 0;
    factor = w;
    tau_limit = std::log(w / roulette_weight);
    z = 0;
    u = Direction();
    layer = 0;
    step_left = 0;
    L = &geometry.layers[0];
  }

  // One step: to the next interaction, or to the next boundary (then reflected or transmitted).
  // Returns false once the packet has left the slab or lost the roulette.
  template <class Tally>
  bool advance(const Geometry& geometry, Random& random, Tally& tally, double roulette_weight) {
    const double inv_mu = kWhite ? L->inv_mus : L->inv_mut;
    if (step_left == 0) step_left = random.exponential();
    const double s = step_left * inv_mu;  // infinity in a clear layer
    // Does the step cross the layer's boundary? (Compared as s·uz against the distance, so that the
    // common case costs no division; a semi-infinite layer's bottom is at infinity.)
    const double dz = s * u.uz;
    const bool crosses = u.uz > 0 ? dz > L->z_bottom - z : (u.uz < 0 && dz < L->z_top - z);
    if (crosses) {
      // Move to the boundary, keep the rest of the step for after it.
      const double to_boundary = ((u.uz > 0 ? L->z_bottom : L->z_top) - z) / u.uz;
      if constexpr (kWhite) {
        tau += L->mua * to_boundary;
        if (layer < 2) path_mm[layer] += to_boundary;
      }
      z = u.uz > 0 ? L->z_bottom : L->z_top;
      if (inv_mu < std::numeric_limits<double>::infinity()) step_left -= to_boundary / inv_mu;
      const bool up = u.uz < 0;
      const double n_out = up ? L->n_above : L->n_below;
      const double ca1 = std::abs(u.uz);
      double ca2 = ca1;
      double r;
      if (L->n == n_out) {
        r = 0;
      } else if (ca1 <= (up ? L->cos_critical_up : L->cos_critical_down)) {
        r = 1;
      } else {
        r = fresnel_reflectance(L->n, n_out, ca1, ca2);
      }
      if (r == 0 || random.uniform() > r) {
        // Transmitted: out of the slab, or into the next layer (Snell).
        if (up && layer == 0) {
          tally.reflect(kWhite ? factor * std::exp(-tau) : w, path_mm);
          return false;
        }
        if (!up && layer == static_cast<int>(geometry.layers.size()) - 1) {
          tally.transmit(kWhite ? factor * std::exp(-tau) : w);
          return false;
        }
        const double ratio = L->n / n_out;
        u.ux *= ratio;
        u.uy *= ratio;
        u.uz = up ? -ca2 : ca2;
        layer += up ? -1 : 1;
        L = &geometry.layers[layer];
      } else {
        u.uz = -u.uz;
      }
    } else {
      z += dz;
      step_left = 0;
      if constexpr (kWhite) {
        tau += L->mua * s;
        if (layer < 2) path_mm[layer] += s;
      } else {
        const double deposit = w * L->absorbed_fraction;
        tally.absorb(deposit);
        w -= deposit;
      }
      scatter(u, *L, random);
    }
    // Russian roulette for small weights (MCML: below 1e-4, survive 1 in 10 with 10× the weight).
    if constexpr (kWhite) {
      if (tau > tau_limit) {
        if (random.uniform() > kRouletteSurvival) return false;
        factor /= kRouletteSurvival;
        tau_limit += std::log(1 / kRouletteSurvival);
      }
    } else if (w < roulette_weight) {
      if (w == 0) return false;
      if (random.uniform() > kRouletteSurvival) return false;
      w /= kRouletteSurvival;
    }
    return true;
  }
};

// Packets traced side by side per chunk, each lane with its own random stream: a step is a long chain
// of dependent divisions and square roots, and a second, independent packet in the same loop gives the
// processor other work while it waits.
constexpr int kLanes = 2;

// Traces `count` packets of chunk `chunk` (lane l draws from stream kLanes · chunk + l): the result
// depends on (seed, chunk, count) only.
template <bool kWhite, class Tally>
void trace_chunk(const Geometry& geometry, std::uint64_t seed, std::uint64_t chunk, std::int64_t count,
                 Tally& tally, double roulette_weight = kRouletteThreshold) {
  Random random[kLanes] = {Random(seed, kLanes * chunk), Random(seed, kLanes * chunk + 1)};
  Packet<kWhite> packet[kLanes];
  bool alive[kLanes];
  std::int64_t launched = 0;
  for (int lane = 0; lane < kLanes; ++lane) {
    alive[lane] = launched < count;
    if (alive[lane]) {
      packet[lane].launch(geometry, roulette_weight);
      ++launched;
    }
  }
  while (alive[0] | alive[1]) {
    for (int lane = 0; lane < kLanes; ++lane) {
      if (alive[lane] && !packet[lane].advance(geometry, random[lane], tally, roulette_weight)) {
        if (launched < count) {
          packet[lane].launch(geometry, roulette_weight);
          ++launched;
        } else {
          alive[lane] = false;
        }
      }
    }
  }
}

// Runs chunk(c) for every chunk on `nthreads` threads (0: the process default).
template <class Body>
void for_each_chunk(std::int64_t chunks, int nthreads, const Body& body) {
  const auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, chunks, 1),
                      [&](const tbb::blocked_range<std::int64_t>& r) {
                        for (std::int64_t c = r.begin(); c < r.end(); ++c)
                          body(c);
                      });
  };
  if (nthreads == 1) {
    for (std::int64_t c = 0; c < chunks; ++c)
      body(c);
  } else if (nthreads > 1) {
    tbb::task_arena(nthreads).execute(run);
  } else {
    run();
  }
}

}  // namespace perfuse::spectral::detail
