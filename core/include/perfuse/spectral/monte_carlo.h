// perfuse/spectral/monte_carlo.h — photon-packet transport in a layered slab (docs/science.md §1.2),
// equivalent to MCML (Wang, Jacques & Zheng 1995).
//
// Packets launch normal to the surface with weight 1 − Rsp; step lengths follow μt = μa + μs; each
// interaction deposits the fraction μa/μt of the weight; directions follow Henyey–Greenstein; every
// boundary between different refractive indices reflects or refracts by Fresnel's equations (all or
// none, chosen at random, as MCML does); a weight below 1e-4 plays Russian roulette (survives 1 in 10).
//
// Reproducible: photons are cut into fixed chunks, each with its own random streams seeded from (seed,
// chunk index), and chunk tallies are summed in chunk order, so the result depends on the seed, the
// photon count and the kernel only, never on the thread count. Threads: oneTBB (nthreads 0 = process
// default).
//
// Kernels: on CPUs with AVX2 and FMA (and PERFUSE_SIMD not "sse", perfuse/base/simd.h) slabs of up to 8
// layers run eight packets per vector in single precision (docs/spectral.md, "The models"); elsewhere,
// and with MonteCarloKernel::kScalar, one packet at a time in double precision, the reference the lanes
// are tested against. The two draw different random numbers: the same seed gives results that agree
// within their standard errors, not bit for bit.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace perfuse {
class Progress;
}

namespace perfuse::spectral {

struct MonteCarloLayer {
  double refractive_index = 1.4;                                  // n >= 1
  double absorption_mm_inv = 0;                                   // μa >= 0
  double scattering_mm_inv = 0;                                   // μs >= 0 (the full coefficient, not μs')
  double anisotropy = 0;                                          // Henyey–Greenstein g in (-1, 1)
  double thickness_mm = std::numeric_limits<double>::infinity();  // > 0; infinity: semi-infinite
};

struct LayeredSlab {
  std::vector<MonteCarloLayer> layers;  // top to bottom; only the last may be semi-infinite
  double refractive_index_above = 1.0;
  double refractive_index_below = 1.0;

  // Throws Error(kInvalidArgument) naming the layer and parameter ("layer 2 thickness must be > 0 mm,
  // got 0").
  void validate() const;
  // "n;mua;mus;g;d | n;mua;mus;g;d" (mm, mm^-1; d may be "inf"), the CLI's --layers.
  static LayeredSlab parse(std::string_view text, double refractive_index_above = 1.0,
                           double refractive_index_below = 1.0);
};

enum class MonteCarloKernel {
  kAuto,    // the photon lanes where the CPU and the slab allow, else scalar
  kScalar,  // the double-precision reference
  kLanes,   // the AVX2 photon lanes; Error(kInvalidArgument) where the CPU lacks AVX2 or the slab has > 8
            // layers
};

struct MonteCarloOptions {
  std::int64_t photons = 100000;  // > 0
  std::uint64_t seed = 1;
  int nthreads = 0;
  Progress* progress = nullptr;  // advanced by one unit per finished chunk (see monte_carlo_chunks)
  MonteCarloKernel kernel = MonteCarloKernel::kAuto;
};

struct MonteCarloResult {
  double specular_reflectance = 0;        // Rsp, at the top surface
  double diffuse_reflectance = 0;         // Rd
  double diffuse_reflectance_stderr = 0;  // standard error of Rd over the photons
  double absorbed_fraction = 0;           // A
  double transmittance = 0;               // Tt (ballistic + diffuse); 0 for a semi-infinite slab
  std::int64_t photons = 0;
  double seconds = 0;                                   // wall-clock time of the run
  MonteCarloKernel kernel = MonteCarloKernel::kScalar;  // the kernel that ran (kScalar or kLanes)
};

// Photons per random stream (the unit of work and of reproducibility).
constexpr std::int64_t kMonteCarloChunkPhotons = 4096;
std::int64_t monte_carlo_chunks(std::int64_t photons);

MonteCarloResult monte_carlo(const LayeredSlab& slab, const MonteCarloOptions& options);

}  // namespace perfuse::spectral
