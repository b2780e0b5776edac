// The spectral skin model's hot paths: the Kubelka–Munk lookup table and Monte Carlo photon transport
// (photons per second per core, one thread and all threads), and the white Monte Carlo table. MCML 1.2.2
// itself is not installed here: its figures are the (docs/spectral.md). Also computes the Monte
// Carlo vs Kubelka–Munk haemoglobin correlation of thesis §3.6 (counters r_linear, r_log).
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include "perfuse/base/threads.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/path_length_histogram.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/spectral/tristimulus.h"

namespace {

using namespace perfuse::spectral;

void km_lut(benchmark::State& state) {
  SkinLutOptions options;  // 256 × 256 at 400:700:10 (31 wavelengths)
  options.monte_carlo.nthreads = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(skin_reflectance_table(SkinParameters(), options));
  state.SetItemsProcessed(state.iterations() * 256 * 256 * 31);
}

LayeredSlab skin_slab_at(double nm) {
  return skin_slabs(SkinParameters(), WavelengthGrid(nm, nm, 1))[0];
}

void mc_skin(benchmark::State& state) {
  const LayeredSlab slab = skin_slab_at(static_cast<double>(state.range(0)));
  MonteCarloOptions options;
  options.photons = 100000;
  options.nthreads = static_cast<int>(state.range(1));
  for (auto _ : state)
    benchmark::DoNotOptimize(monte_carlo(slab, options));
  state.SetItemsProcessed(state.iterations() * options.photons);  // photons/s
}

void mc_mcml_sample(benchmark::State& state) {
  // MCML 1.2.2's sample three-layer slab (cm units converted to mm).
  const LayeredSlab slab = LayeredSlab::parse("1.37;0.1;10;0.9;1 | 1.37;0.1;1;0;1 | 1.37;0.2;1;0.7;2");
  MonteCarloOptions options;
  options.photons = 100000;
  options.nthreads = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(monte_carlo(slab, options));
  state.SetItemsProcessed(state.iterations() * options.photons);
}

void white_mc(benchmark::State& state) {
  // The Monte Carlo table's run at the table's smallest melanin and haemoglobin (0.001, 0.001).
  SkinParameters base;
  base.melanin_fraction = 0.001;
  base.blood_fraction = 0.001;
  const LayeredSlab slab = skin_slabs(base, WavelengthGrid(state.range(0), state.range(0), 1))[0];
  MonteCarloOptions options;
  options.photons = 20000;
  options.nthreads = static_cast<int>(state.range(1));
  for (auto _ : state)
    benchmark::DoNotOptimize(path_length_histogram(slab, options));
  state.SetItemsProcessed(state.iterations() * options.photons);
}

// Spherical normalisation (SPEC §3): k / |k|.
std::array<double, 3> normalised(std::array<double, 3> rgb) {
  const double n = std::sqrt(rgb[0] * rgb[0] + rgb[1] * rgb[1] + rgb[2] * rgb[2]);
  return {rgb[0] / n, rgb[1] / n, rgb[2] / n};
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= a.size();
  mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

struct Correlation {
  double r_linear = 0, r_log = 0, r_log_light_skin = 0;
};

// Inverts every cell of `simulated` with the table `inverse` (spherical normalisation, nearest
// neighbour) and correlates the true with the recovered haemoglobin: over all cells, and over the cells
// with melanin <= 0.1 (light to medium skin; under more melanin little light reaches the dermis).
Correlation haemoglobin_correlation(const SkinReflectanceTable& simulated,
                                    const SkinReflectanceTable& inverse, const CameraResponse& camera) {
  std::vector<std::array<double, 3>> points;
  for (int h = 0; h < inverse.haemoglobin.count; ++h)
    for (int m = 0; m < inverse.melanin.count; ++m)
      points.push_back(normalised(camera_rgb(inverse.spectrum(m, h), camera)));
  std::vector<double> truth, recovered, truth_log, recovered_log, light_truth, light_recovered;
  for (int h = 0; h < simulated.haemoglobin.count; ++h)
    for (int m = 0; m < simulated.melanin.count; ++m) {
      const auto p = normalised(camera_rgb(simulated.spectrum(m, h), camera));
      double best = std::numeric_limits<double>::infinity();
      int best_h = 0;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const double d = std::pow(p[0] - points[k][0], 2) + std::pow(p[1] - points[k][1], 2) +
                         std::pow(p[2] - points[k][2], 2);
        if (d < best) {
          best = d;
          best_h = static_cast<int>(k) / inverse.melanin.count;
        }
      }
      truth.push_back(simulated.haemoglobin.value(h));
      recovered.push_back(inverse.haemoglobin.value(best_h));
      truth_log.push_back(std::log(truth.back()));
      recovered_log.push_back(std::log(recovered.back()));
      if (simulated.melanin.value(m) <= 0.1) {
        light_truth.push_back(truth_log.back());
        light_recovered.push_back(recovered_log.back());
      }
    }
  return {pearson(truth, recovered), pearson(truth_log, recovered_log),
          pearson(light_truth, light_recovered)};
}

void mc_km_correlation(benchmark::State& state) {
  // Skin simulated by Monte Carlo (16 × 16 cells over the default ranges, white Monte Carlo with
  // state.range(0) photons per wavelength) seen by a camera whose channels are the CIE x̄, ȳ, z̄ under
  // D65, each pixel inverted with the Kubelka–Munk table (256 × 256): r between the true and the
  // recovered haemoglobin. The same inversion of Kubelka–Munk cells (km_self) checks the method.
  const WavelengthGrid grid(400, 700, 10);
  const SpectralTable& observer = builtin_spectral_table("cie1931_2deg_observer");
  const Spectrum d65 = light_spectrum("D65", grid);
  CameraResponse camera;
  camera.curves = {observer.resampled("xbar", grid) * d65, observer.resampled("ybar", grid) * d65,
                   observer.resampled("zbar", grid) * d65};
  Correlation mc_vs_km, km_self;
  for (auto _ : state) {
    const SkinReflectanceTable km_table = skin_reflectance_table(SkinParameters(), SkinLutOptions());
    SkinLutOptions cells;
    cells.melanin.count = 16;
    cells.haemoglobin.count = 16;
    const SkinReflectanceTable km_cells = skin_reflectance_table(SkinParameters(), cells);
    cells.model = SkinModel::kMonteCarlo;
    cells.monte_carlo.photons = state.range(0);
    const SkinReflectanceTable mc_cells = skin_reflectance_table(SkinParameters(), cells);
    mc_vs_km = haemoglobin_correlation(mc_cells, km_table, camera);
    km_self = haemoglobin_correlation(km_cells, km_table, camera);
  }
  state.counters["r_linear"] = mc_vs_km.r_linear;
  state.counters["r_log"] = mc_vs_km.r_log;
  state.counters["r_log_Cm_le_0.1"] = mc_vs_km.r_log_light_skin;
  state.counters["km_self_r_log"] = km_self.r_log;
}

}  // namespace

BENCHMARK(km_lut)
    ->Name("BM_km_lut_256x256x31/perfuse")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(mc_skin)
    ->Name("BM_mc_skin_two_layer/perfuse")
    ->Args({550, 1})
    ->Args({550, 0})
    ->Args({600, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(mc_mcml_sample)
    ->Name("BM_mc_mcml_sample_three_layer/perfuse")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(white_mc)
    ->Name("BM_white_mc_base/perfuse")
    ->Args({400, 0})
    ->Args({550, 0})
    ->Args({700, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(mc_km_correlation)
    ->Name("BM_mc_km_haemoglobin_correlation/perfuse")
    ->Arg(20000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

BENCHMARK_MAIN();
