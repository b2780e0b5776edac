// The spectral skin model's hot paths (issue 3, SPEC §1–§3): the Kubelka–Munk lookup table, Monte Carlo
// photon transport (photons per second per core from CPU time, and the cores a run keeps busy), the white
// Monte Carlo run and its roulette, and the Monte Carlo lookup table at a reduced photon count with its
// extrapolation to 1e6 photons per wavelength; issue 25's two slabs with the scalar kernel and the photon
// lanes (MCML 1.2.2 itself runs beside `perfuse mc run` in bench/mc_peers.py). Also computes the Monte Carlo
// vs Kubelka–Munk haemoglobin correlation of thesis §3.6 (BM_mc_km_haemoglobin_correlation's counters).
#include <benchmark/benchmark.h>

#include <tbb/parallel_for.h>

#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "perfuse/base/simd.h"
#include "perfuse/base/threads.h"
#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/path_length_histogram.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/spectral/tristimulus.h"

namespace {

using namespace perfuse::spectral;

// CPU seconds of the whole process (every thread): photons per CPU second is the rate per core, and the
// wall-clock rate over it is the number of cores the run kept busy (its scaling).
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Sets photons_per_core_s (photons per CPU second) and cores_busy (CPU time / wall time) on `state`.
void set_core_counters(benchmark::State& state, double photons, double cpu_seconds, double wall_seconds) {
  state.counters["photons_per_core_s"] = photons / cpu_seconds;
  state.counters["cores_busy"] = cpu_seconds / wall_seconds;
}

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
  const double cpu0 = process_cpu_seconds();
  const auto wall0 = std::chrono::steady_clock::now();
  for (auto _ : state)
    benchmark::DoNotOptimize(monte_carlo(slab, options));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  state.SetItemsProcessed(state.iterations() * options.photons);  // photons/s
  set_core_counters(state, double(state.iterations() * options.photons), process_cpu_seconds() - cpu0, wall);
}

// Issue 25's two slabs against MCML 1.2.2 (bench/mc_peers.py runs MCML itself beside `perfuse mc run`):
// state.range(0) 0 = the two-layer skin at 550 nm, 1 = the seven-layer skin; state.range(1) 0 = the
// scalar reference, 1 = the photon lanes. One thread; photons_per_core_s is per CPU second.
void mc_issue_slab(benchmark::State& state) {
  const char* layers[] = {"1.4;2.19;18.7;0.8;0.25 | 1.4;0.505;9.35;0.8;20",
                          "1.53;0.02;100;0.9;0.02 | 1.34;0.015;40;0.85;0.08 | 1.4;0.07;30;0.8;0.1 | "
                          "1.39;0.1;35;0.9;0.08 | 1.4;0.07;20;0.76;1.62 | 1.39;0.1;35;0.95;0.2 | "
                          "1.44;0.03;15;0.8;5.9"};
  const LayeredSlab slab = LayeredSlab::parse(layers[state.range(0)]);
  MonteCarloOptions options;
  options.photons = state.range(0) == 0 ? 200000 : 50000;
  options.nthreads = 1;
  options.kernel = state.range(1) == 1 ? MonteCarloKernel::kLanes : MonteCarloKernel::kScalar;
  if (options.kernel == MonteCarloKernel::kLanes && !perfuse::cpu_has_avx2_fma()) {
    state.SkipWithError("no AVX2 + FMA here (or PERFUSE_SIMD=sse)");
    return;
  }
  double rd = 0, rd_stderr = 0;
  const double cpu0 = process_cpu_seconds();
  const auto wall0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const MonteCarloResult result = monte_carlo(slab, options);
    rd = result.diffuse_reflectance;
    rd_stderr = result.diffuse_reflectance_stderr;
    ++options.seed;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  state.SetItemsProcessed(state.iterations() * options.photons);
  set_core_counters(state, double(state.iterations() * options.photons), process_cpu_seconds() - cpu0, wall);
  state.counters["Rd"] = rd;
  state.counters["Rd_stderr"] = rd_stderr;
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

// The Monte Carlo lookup table (256 × 256 at 31 wavelengths, default ranges and preset) at a reduced
// photon count state.range(0), on all threads. Counters: cpu_s and wall_s of the run, and
// cpu_s_at_1e6 = cpu_s × 1e6 / photons, the extrapolation to the issue's 1e6 photons per wavelength
// (transport is linear in photons; the reweighting, about 1 s of it, is not, so this is an upper
// bound), and wall_s_at_1e6_2_cores = cpu_s_at_1e6 / 2, what two idle cores would take with linear
// scaling (mc_skin's cores_busy measures the scaling).
void mc_lut(benchmark::State& state) {
  SkinLutOptions options;
  options.model = SkinModel::kMonteCarlo;
  options.monte_carlo.photons = state.range(0);
  const SkinParameters skin = skin_preset("default");
  double cpu = 0, wall = 0;
  for (auto _ : state) {
    const double cpu0 = process_cpu_seconds();
    const auto wall0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(skin_reflectance_table(skin, options));
    cpu += process_cpu_seconds() - cpu0;
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["cpu_s"] = cpu / n;
  state.counters["wall_s"] = wall / n;
  state.counters["cpu_s_at_1e6"] = cpu / n * 1e6 / static_cast<double>(options.monte_carlo.photons);
  state.counters["wall_s_at_1e6_2_cores"] = state.counters["cpu_s_at_1e6"] / 2;
  state.SetItemsProcessed(state.iterations() * options.monte_carlo.photons * 31);
}

// The white run's roulette weight: time and the standard errors of reweighted cells against MCML's 1e-4
// (state.range(1) = −log10 of the weight), one thread, so the CPU column is one core's time.
void white_mc_roulette(benchmark::State& state) {
  const double nm = static_cast<double>(state.range(0));
  const double roulette = std::pow(10.0, -static_cast<double>(state.range(1)));
  const WavelengthGrid grid(nm, nm, 1);
  SkinParameters base;
  base.melanin_fraction = 0.001;
  base.blood_fraction = 0.001;
  const LayeredSlab slab = skin_slabs(base, grid)[0];
  MonteCarloOptions options;
  options.photons = 40000;
  options.nthreads = 1;
  const double cells[][2] = {{0.001, 0.001}, {0.05, 0.02}, {0.3, 0.005}, {0.02, 0.1}};
  std::vector<double> top, bottom;
  for (const auto& cell : cells) {
    top.push_back(epidermis_absorption_mm_inv(cell[0], 0.7, grid)[0]);
    bottom.push_back(dermis_absorption_mm_inv(cell[1], 0.75, grid)[0]);
  }
  std::vector<double> rd, errors;
  for (auto _ : state) {
    const PathLengthHistogram histogram = path_length_histogram(slab, options, 512, roulette);
    rd = reweighted_reflectance(histogram, top, bottom, &errors);
  }
  state.SetItemsProcessed(state.iterations() * options.photons);
  for (int k = 0; k < 4; ++k) {
    const std::size_t i = std::size_t(k) * 4 + k;
    state.counters["rd" + std::to_string(k)] = rd[i];
    state.counters["se" + std::to_string(k)] = errors[i];
  }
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

// Ranks (0 … n−1, ties averaged) for Spearman's correlation.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> out(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]])
      ++j;
    for (std::size_t k = i; k <= j; ++k)
      out[order[k]] = 0.5 * double(i + j);
    i = j + 1;
  }
  return out;
}

struct Correlation {
  double r_linear = 0, r_log = 0, spearman = 0, r_log_light_skin = 0;
};

// Inverts cells of `simulated` (every `stride`-th along each axis) with the whole table `inverse`
// (spherical normalisation, nearest neighbour, in camera RGB) and correlates the simulated cell's
// haemoglobin with the recovered one: Pearson on the values and on their logarithms, Spearman, and
// Pearson on logarithms over the cells with melanin <= 0.1 (under more melanin little light reaches the
// dermis).
Correlation haemoglobin_correlation(const SkinReflectanceTable& simulated,
                                    const SkinReflectanceTable& inverse, const CameraResponse& camera,
                                    int stride) {
  std::vector<std::array<double, 3>> points;
  for (int h = 0; h < inverse.haemoglobin.count; ++h)
    for (int m = 0; m < inverse.melanin.count; ++m)
      points.push_back(normalised(camera_rgb(inverse.spectrum(m, h), camera)));
  std::vector<std::array<int, 2>> queries;
  for (int h = 0; h < simulated.haemoglobin.count; h += stride)
    for (int m = 0; m < simulated.melanin.count; m += stride)
      queries.push_back({m, h});
  std::vector<int> found(queries.size());
  tbb::parallel_for(std::size_t(0), queries.size(), [&](std::size_t q) {
    const auto p = normalised(camera_rgb(simulated.spectrum(queries[q][0], queries[q][1]), camera));
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < points.size(); ++k) {
      const double d0 = p[0] - points[k][0], d1 = p[1] - points[k][1], d2 = p[2] - points[k][2];
      const double d = d0 * d0 + d1 * d1 + d2 * d2;
      if (d < best) {
        best = d;
        found[q] = static_cast<int>(k) / inverse.melanin.count;
      }
    }
  });
  std::vector<double> truth, recovered, truth_log, recovered_log, light_truth, light_recovered;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    truth.push_back(simulated.haemoglobin.value(queries[q][1]));
    recovered.push_back(inverse.haemoglobin.value(found[q]));
    truth_log.push_back(std::log(truth.back()));
    recovered_log.push_back(std::log(recovered.back()));
    if (simulated.melanin.value(queries[q][0]) <= 0.1) {
      light_truth.push_back(truth_log.back());
      light_recovered.push_back(recovered_log.back());
    }
  }
  return {pearson(truth, recovered), pearson(truth_log, recovered_log),
          pearson(ranks(truth), ranks(recovered)), pearson(light_truth, light_recovered)};
}

// Thesis §3.6: "We use the RGB skin lookup map generated using the Kubelka-Munk theory, and analyse it
// using the Monte-Carlo method" — every 4th cell of the 256 × 256 Kubelka–Munk table (default ranges)
// inverted with the 256 × 256 Monte Carlo table (white Monte Carlo, state.range(1) photons per
// wavelength), r between the Kubelka–Munk cell's haemoglobin and the recovered one. Also the other way
// round (Monte Carlo cells inverted with the Kubelka–Munk table) and, as a check of the inversion, the
// Kubelka–Munk table inverted with itself. Camera: the CIE x̄, ȳ, z̄ under D65 (carried in the library,
// so the figure does not depend on ../shared/data). state.range(0): 0 the `default` preset, 1 `thesis`;
// state.range(2): 0 log-spaced axes (the default), 1 linear; state.range(3): 0 the CIE camera, 1 the
// Nikon D850 of ../shared/data/cameras under D65.
void mc_km_correlation(benchmark::State& state) {
  const WavelengthGrid grid(400, 700, 10);
  const SpectralTable& observer = builtin_spectral_table("cie1931_2deg_observer");
  const Spectrum d65 = light_spectrum("D65", grid);
  CameraResponse camera;
  camera.curves = {observer.resampled("xbar", grid) * d65, observer.resampled("ybar", grid) * d65,
                   observer.resampled("zbar", grid) * d65};
  if (state.range(3) == 1) {
    const std::string nikon = PERFUSE_SHARED_DATA_DIR "/cameras/ampas/Nikon_D850_380_780_5.csv";
    if (!std::filesystem::exists(nikon)) {
      state.SkipWithError(("no " + nikon).c_str());
      return;
    }
    camera = combined_with_light(read_camera_response(nikon, grid), d65);
  }
  const SkinParameters skin = skin_preset(state.range(0) == 0 ? "default" : "thesis");
  Correlation km_by_mc, mc_by_km, km_self;
  for (auto _ : state) {
    SkinLutOptions options;
    if (state.range(2) == 1) {
      options.melanin.spacing = AxisSpacing::kLinear;
      options.haemoglobin.spacing = AxisSpacing::kLinear;
    }
    const SkinReflectanceTable km_table = skin_reflectance_table(skin, options);
    options.model = SkinModel::kMonteCarlo;
    options.monte_carlo.photons = state.range(1);
    const SkinReflectanceTable mc_table = skin_reflectance_table(skin, options);
    km_by_mc = haemoglobin_correlation(km_table, mc_table, camera, 4);
    mc_by_km = haemoglobin_correlation(mc_table, km_table, camera, 4);
    km_self = haemoglobin_correlation(km_table, km_table, camera, 4);
  }
  state.counters["km_by_mc_r"] = km_by_mc.r_linear;
  state.counters["km_by_mc_r_log"] = km_by_mc.r_log;
  state.counters["km_by_mc_spearman"] = km_by_mc.spearman;
  state.counters["km_by_mc_r_log_Cm_le_0.1"] = km_by_mc.r_log_light_skin;
  state.counters["mc_by_km_r"] = mc_by_km.r_linear;
  state.counters["mc_by_km_r_log"] = mc_by_km.r_log;
  state.counters["mc_by_km_spearman"] = mc_by_km.spearman;
  state.counters["km_self_r"] = km_self.r_linear;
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
BENCHMARK(mc_issue_slab)
    ->Name("BM_mc_issue25_slab/perfuse")
    ->ArgsProduct({{0, 1}, {0, 1}})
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
BENCHMARK(mc_lut)
    ->Name("BM_mc_lut_256x256x31_reduced/perfuse")
    ->Arg(50000)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(white_mc_roulette)
    ->Name("BM_white_mc_roulette/perfuse")
    ->ArgsProduct({{550, 700}, {4, 3, 2, 1}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(mc_km_correlation)
    ->Name("BM_mc_km_haemoglobin_correlation/perfuse")
    ->Args({0, 100000, 0, 0})
    ->Args({1, 100000, 0, 0})
    ->Args({0, 100000, 1, 0})
    ->Args({1, 100000, 1, 0})
    ->Args({0, 400000, 0, 0})
    ->Args({0, 100000, 0, 1})
    ->Args({1, 100000, 0, 1})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

BENCHMARK_MAIN();
