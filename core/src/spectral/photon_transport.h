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
  // Uniform in (0, 1): never 0 (log stays finite) and never 1.
  double uniform() {
    const std::uint64_t r = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return (static_cast<double>(r >> 11) + 0.5) * 0x1.0p-53;
  }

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

struct TransportLayer {
  double z_top = 0, z_bottom = 0;  // mm
  double mua = 0, mus = 0, mut = 0, g = 0, n = 1;
  double inv_mut = 0, inv_mus = 0;                    // 1/μt, 1/μs (infinity when 0)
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

// Henyey–Greenstein deflection (SPEC Eq 2.15) and a uniform azimuth, as MCML's Spin.
inline void scatter(Direction& u, double g, Random& random) {
  double cost;
  if (g == 0) {
    cost = 2 * random.uniform() - 1;
  } else {
    const double temp = (1 - g * g) / (1 - g + 2 * g * random.uniform());
    cost = (1 + g * g - temp * temp) / (2 * g);
    cost = cost < -1 ? -1 : (cost > 1 ? 1 : cost);
  }
  // A uniform azimuth as a uniform point (cx, cy) in the unit disc, by rejection from the square (no
  // trig): sinθ cosψ = cx · s and sinθ sinψ = cy · s with s = sqrt((1 − cos²θ) / (cx² + cy²)).
  double cx, cy, r2;
  do {
    cx = 2 * random.uniform() - 1;
    cy = 2 * random.uniform() - 1;
    r2 = cx * cx + cy * cy;
  } while (r2 > 1 || r2 < 1e-20);
  const double s = std::sqrt((1 - cost * cost) / r2);
  const double a = cx * s, b = cy * s;  // sinθ cosψ, sinθ sinψ
  if (std::abs(u.uz) > 1 - 1e-12) {
    u.ux = a;
    u.uy = b;
    u.uz = u.uz >= 0 ? cost : -cost;
    return;
  }
  const double temp = std::sqrt(1 - u.uz * u.uz);
  const double inv_temp = 1 / temp;
  const double ux = (a * u.ux * u.uz - b * u.uy) * inv_temp + u.ux * cost;
  const double uy = (a * u.uy * u.uz + b * u.ux) * inv_temp + u.uy * cost;
  const double uz = -a * temp + u.uz * cost;
  u.ux = ux;
  u.uy = uy;
  u.uz = uz;
}

constexpr double kRouletteThreshold = 1e-4;
constexpr double kRouletteSurvival = 0.1;

// Traces one packet. kWhite = false: MCML's scheme (steps from μt, weight × μs/μt per interaction).
// kWhite = true: steps from μs, continuous Beer–Lambert loss exp(−μa ℓ) along each step (the scheme
// whose path lengths can be reweighted); the weight is kept as exp(−τ) times a roulette factor, with
// τ the absorption optical depth so far, so a step costs no exponential. Tally provides absorb(dw)
// (MCML scheme only), reflect(w, paths) and transmit(w); `paths` holds the path length in each of the
// first two layers (white only).
template <bool kWhite, class Tally>
void trace_packet(const Geometry& geometry, Random& random, Tally& tally) {
  const int layer_count = static_cast<int>(geometry.layers.size());
  double path_mm[2] = {0, 0};
  const double w_launch = 1 - geometry.specular_reflectance;
  double w = w_launch;
  // White scheme: w = factor · exp(−τ); roulette once τ passes tau_limit (w below the threshold).
  double tau = 0, factor = w_launch, tau_limit = std::log(w_launch / kRouletteThreshold);
  double z = 0;
  Direction u;
  int layer = 0;
  double step_left = 0;  // dimensionless (units of 1/μt, or 1/μs when white)
  const TransportLayer* L = &geometry.layers[0];
  for (;;) {
    const double inv_mu = kWhite ? L->inv_mus : L->inv_mut;
    if (step_left == 0) step_left = -std::log(random.uniform());
    const double s = step_left * inv_mu;  // infinity in a clear layer
    double to_boundary = std::numeric_limits<double>::infinity();
    if (u.uz > 0) {
      to_boundary = (L->z_bottom - z) / u.uz;
    } else if (u.uz < 0) {
      to_boundary = (L->z_top - z) / u.uz;
    }
    if (s > to_boundary) {
      // Move to the boundary, keep the rest of the step for after it.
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
          return;
        }
        if (!up && layer == layer_count - 1) {
          tally.transmit(kWhite ? factor * std::exp(-tau) : w);
          return;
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
      z += s * u.uz;
      step_left = 0;
      if constexpr (kWhite) {
        tau += L->mua * s;
        if (layer < 2) path_mm[layer] += s;
      } else {
        const double deposit = w * L->absorbed_fraction;
        tally.absorb(deposit);
        w -= deposit;
      }
      scatter(u, L->g, random);
    }
    // Russian roulette for small weights (MCML: below 1e-4, survive 1 in 10 with 10× the weight).
    if constexpr (kWhite) {
      if (tau > tau_limit) {
        if (random.uniform() > kRouletteSurvival) return;
        factor /= kRouletteSurvival;
        tau_limit += std::log(1 / kRouletteSurvival);
      }
    } else if (w < kRouletteThreshold) {
      if (w == 0) return;
      if (random.uniform() > kRouletteSurvival) return;
      w /= kRouletteSurvival;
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
