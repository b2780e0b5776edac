// The AVX2 photon lanes (core/src/spectral/photon_lanes.cpp) against the scalar reference kernel, the
// H-function of a semi-infinite isotropic medium, and the distributions their samplers must draw.
#include "../../../core/src/spectral/photon_lanes.h"  // the private kernel: its samplers

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "perfuse/base/simd.h"
#include "perfuse/spectral/monte_carlo.h"
#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::testing::error_message;

namespace {

bool lanes_here() {
  return perfuse::cpu_has_avx2_fma();
}

#define SKIP_WITHOUT_LANES() \
  if (!lanes_here()) GTEST_SKIP() << "no AVX2 + FMA on this CPU (or PERFUSE_SIMD=sse): the lanes do not run"

struct SeedSummary {
  double rd = 0, rd_stderr = 0;  // pooled over seeds; stderr from the per-photon estimates
  double tt = 0, tt_stderr = 0;  // mean over seeds; stderr from the spread over seeds
  double a = 0, a_stderr = 0;
};

double mean(const std::vector<double>& x) {
  return std::accumulate(x.begin(), x.end(), 0.0) / x.size();
}
double stderr_of_mean(const std::vector<double>& x) {
  const double m = mean(x);
  double s2 = 0;
  for (double v : x)
    s2 += (v - m) * (v - m);
  return std::sqrt(s2 / (x.size() - 1) / x.size());
}

SeedSummary run_seeds(const LayeredSlab& slab, MonteCarloKernel kernel, std::int64_t photons, int seeds,
                      std::uint64_t first_seed) {
  std::vector<double> rd, tt, a;
  double rd_variance = 0;
  for (int s = 0; s < seeds; ++s) {
    MonteCarloOptions options;
    options.photons = photons;
    options.seed = first_seed + s;
    options.kernel = kernel;
    const MonteCarloResult result = monte_carlo(slab, options);
    EXPECT_EQ(result.kernel, kernel);
    rd.push_back(result.diffuse_reflectance);
    tt.push_back(result.transmittance);
    a.push_back(result.absorbed_fraction);
    rd_variance += result.diffuse_reflectance_stderr * result.diffuse_reflectance_stderr;
  }
  return {mean(rd), std::sqrt(rd_variance) / seeds, mean(tt), stderr_of_mean(tt), mean(a), stderr_of_mean(a)};
}

// Rd, Tt and A of the lanes and the scalar kernel over eight seeds each (different seeds for the two)
// within 4.5 combined standard errors; the standard error's floor (1e-6) covers quantities that are
// exactly 0 for both.
void expect_kernels_agree(const std::string& name, const LayeredSlab& slab, std::int64_t photons) {
  const SeedSummary lanes = run_seeds(slab, MonteCarloKernel::kLanes, photons, 8, 1000);
  const SeedSummary scalar = run_seeds(slab, MonteCarloKernel::kScalar, photons, 8, 2000);
  const auto sigma = [](double a, double b) { return std::max(std::hypot(a, b), 1e-6); };
  EXPECT_NEAR(lanes.rd, scalar.rd, 4.5 * sigma(lanes.rd_stderr, scalar.rd_stderr)) << name << " Rd";
  EXPECT_NEAR(lanes.tt, scalar.tt, 4.5 * sigma(lanes.tt_stderr, scalar.tt_stderr)) << name << " Tt";
  EXPECT_NEAR(lanes.a, scalar.a, 4.5 * sigma(lanes.a_stderr, scalar.a_stderr)) << name << " A";
  // The same physics has the same per-photon spread: the lanes' Rd standard error is the scalar's.
  EXPECT_NEAR(lanes.rd_stderr / scalar.rd_stderr, 1.0, 0.05) << name;
}

TEST(PhotonLanes, AgreeWithScalarKernelStatistically) {
  SKIP_WITHOUT_LANES();
  // Matched everywhere (no Fresnel at all), transmitting: MCML's published slab.
  expect_kernels_agree("matched slab", LayeredSlab::parse("1.0;1;9;0.75;0.2"), 20000);
  // Air over skin (mismatched top, matched inside, a thick dermis): the benchmark's two-layer slab.
  expect_kernels_agree("two-layer skin", LayeredSlab::parse("1.4;2.19;18.7;0.8;0.25 | 1.4;0.505;9.35;0.8;20"),
                       20000);
  // Mismatched inside and below (Fresnel and total internal reflection at every boundary), isotropic
  // scattering below, transmitting into glass.
  expect_kernels_agree("mismatched layers",
                       LayeredSlab::parse("1.5;0.5;20;0.9;0.1 | 1.33;0.3;10;0;0.5", 1.0, 1.52), 20000);
  // A clear glass layer on top (μt = 0: steps of infinite length), then a forward-scattering layer.
  expect_kernels_agree("glass over tissue", LayeredSlab::parse("1.52;0;0;0;0.5 | 1.4;0.2;15;0.9;1"), 20000);
  // The seven-layer skin of the benchmark: thin, index-mismatched, weakly absorbing layers.
  expect_kernels_agree(
      "seven-layer skin",
      LayeredSlab::parse("1.53;0.02;100;0.9;0.02 | 1.34;0.015;40;0.85;0.08 | 1.4;0.07;30;0.8;0.1 | "
                         "1.39;0.1;35;0.9;0.08 | 1.4;0.07;20;0.76;1.62 | 1.39;0.1;35;0.95;0.2 | "
                         "1.44;0.03;15;0.8;5.9"),
      4000);
}

// Chandrasekhar's H-function for isotropic scattering with single-scattering albedo `albedo`:
// H(μ) = 1 / (√(1 − a) + (a/2) ∫₀¹ μ' H(μ') / (μ + μ') dμ') (the form that converges by iteration),
// on 200 Gauss–Legendre points in [0, 1]. Returns H(1) and, as a check, the zeroth moment ∫₀¹ H dμ.
struct HFunction {
  double at_one = 0, moment0 = 0;
};
HFunction h_function(double albedo) {
  const int n = 200;
  std::vector<double> x(n), weight(n);
  for (int i = 0; i < n; ++i) {  // Newton on the Legendre polynomial P_n
    double t = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1;
    for (int iteration = 0; iteration < 100; ++iteration) {
      double p0 = 1, p1 = t;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * t * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (t * p1 - p0) / (t * t - 1);
      const double step = p1 / dp;
      t -= step;
      if (std::abs(step) < 1e-15) break;
    }
    x[i] = 0.5 * (1 - t);
    weight[i] = 1 / ((1 - t * t) * dp * dp);  // 2 / ((1 − t²) P_n'²) on [−1, 1], halved for [0, 1]
  }
  std::vector<double> h(n, 1.0), next(n);
  const auto evaluate = [&](double mu) {
    double integral = 0;
    for (int j = 0; j < n; ++j)
      integral += weight[j] * x[j] * h[j] / (mu + x[j]);
    return 1 / (std::sqrt(1 - albedo) + 0.5 * albedo * integral);
  };
  for (int iteration = 0; iteration < 3000; ++iteration) {
    for (int i = 0; i < n; ++i)
      next[i] = evaluate(x[i]);
    h.swap(next);
  }
  HFunction result;
  result.at_one = evaluate(1.0);
  for (int i = 0; i < n; ++i)
    result.moment0 += weight[i] * h[i];
  return result;
}

TEST(PhotonLanes, SemiInfiniteIsotropicMediumIsChandrasekharsAlbedo) {
  // A semi-infinite, index-matched, isotropically scattering medium lit normally reflects
  // 1 − H(1) √(1 − a) of the light (Chandrasekhar, Radiative Transfer, 1950, ch. IV), H computed here.
  // Both kernels, 1e5 photons each, within 4 standard errors.
  for (const double albedo : {0.5, 0.9, 0.99}) {
    const HFunction h = h_function(albedo);
    // The solver against Chandrasekhar's exact zeroth moment, ∫₀¹ H dμ = (2/a)(1 − √(1 − a)).
    EXPECT_NEAR(h.moment0, 2 / albedo * (1 - std::sqrt(1 - albedo)), 1e-9) << albedo;
    const double expected = 1 - h.at_one * std::sqrt(1 - albedo);
    LayeredSlab slab;
    slab.layers = {{1.0, 1 - albedo, albedo, 0.0, std::numeric_limits<double>::infinity()}};
    for (const MonteCarloKernel kernel : {MonteCarloKernel::kScalar, MonteCarloKernel::kLanes}) {
      if (kernel == MonteCarloKernel::kLanes && !lanes_here()) continue;
      MonteCarloOptions options;
      options.photons = 100000;
      options.seed = 31;
      options.kernel = kernel;
      const MonteCarloResult result = monte_carlo(slab, options);
      EXPECT_NEAR(result.diffuse_reflectance, expected, 4 * result.diffuse_reflectance_stderr)
          << "albedo " << albedo << " kernel " << static_cast<int>(kernel);
    }
  }
}

TEST(PhotonLanes, ReproducibleWhateverTheThreadCount) {
  SKIP_WITHOUT_LANES();
  const LayeredSlab slab = LayeredSlab::parse("1.4;0.5;20;0.8;0.25 | 1.4;0.2;10;0.8;inf");
  MonteCarloOptions options;
  options.kernel = MonteCarloKernel::kLanes;
  options.photons = 3 * kMonteCarloChunkPhotons + 5;  // the last chunk has fewer photons than lanes
  options.nthreads = 1;
  const MonteCarloResult one = monte_carlo(slab, options);
  options.nthreads = 2;
  const MonteCarloResult two = monte_carlo(slab, options);
  options.nthreads = 0;
  const MonteCarloResult all = monte_carlo(slab, options);
  EXPECT_EQ(one.diffuse_reflectance, two.diffuse_reflectance);
  EXPECT_EQ(one.absorbed_fraction, two.absorbed_fraction);
  EXPECT_EQ(one.diffuse_reflectance_stderr, two.diffuse_reflectance_stderr);
  EXPECT_EQ(one.diffuse_reflectance, all.diffuse_reflectance);
  EXPECT_EQ(one.absorbed_fraction, all.absorbed_fraction);
  options.seed = 2;
  EXPECT_NE(monte_carlo(slab, options).diffuse_reflectance, one.diffuse_reflectance);
  // Weight is conserved: what is launched (1 − Rsp per photon) is reflected, transmitted or absorbed,
  // up to the roulette's zero-mean imbalance.
  EXPECT_NEAR(one.specular_reflectance + one.diffuse_reflectance + one.absorbed_fraction + one.transmittance,
              1.0, 5e-3);
  // Fewer photons than lanes: only those are traced.
  options.photons = 3;
  const MonteCarloResult three = monte_carlo(slab, options);
  EXPECT_NEAR(three.diffuse_reflectance + three.absorbed_fraction + three.transmittance,
              1 - three.specular_reflectance, 0.5);
}

TEST(PhotonLanes, StepsAreExponential) {
  SKIP_WITHOUT_LANES();
  // Kolmogorov–Smirnov over 1e6 draws (1 % critical value 1.63 / √n), mean and variance 1, and the tail
  // beyond 10 mean free paths (e^-10 of the draws).
  const int n = 1 << 20;
  std::vector<float> steps(n);
  detail::sample_steps_lanes(7, 0, steps.data(), n);
  std::vector<double> x(steps.begin(), steps.end());
  double sum = 0, sum2 = 0;
  int tail = 0;
  for (double v : x) {
    sum += v;
    sum2 += v * v;
    tail += v > 10;
  }
  std::sort(x.begin(), x.end());
  EXPECT_GT(x.front(), 0.0);
  double ks = 0;
  for (int i = 0; i < n; ++i) {
    const double cdf = 1 - std::exp(-x[i]);
    ks = std::max({ks, std::abs(cdf - double(i) / n), std::abs(cdf - double(i + 1) / n)});
  }
  EXPECT_LT(ks, 1.63 / std::sqrt(double(n)));
  EXPECT_NEAR(sum / n, 1.0, 4 / std::sqrt(double(n)));
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0, 4 * std::sqrt(8.0 / n));
  const double p_tail = std::exp(-10.0);
  EXPECT_NEAR(tail, n * p_tail, 4 * std::sqrt(n * p_tail));
}

TEST(PhotonLanes, DeflectionsAreHenyeyGreenstein) {
  SKIP_WITHOUT_LANES();
  // KS against the Henyey–Greenstein CDF F(μ) = (1 − g²)/(2g) (1/√(1 + g² − 2gμ) − 1/(1 + g)) (uniform
  // at g = 0), and the first two moments ⟨μ⟩ = g, ⟨μ²⟩ = (1 + 2g²)/3.
  const int n = 1 << 19;
  for (const float g : {0.9f, 0.8f, 0.0f, -0.5f}) {
    std::vector<float> cosines(n);
    detail::sample_hg_cosines_lanes(11, 8, g, cosines.data(), n);
    std::vector<double> mu(cosines.begin(), cosines.end());
    double m1 = 0, m2 = 0;
    for (double v : mu) {
      m1 += v;
      m2 += v * v;
    }
    m1 /= n;
    m2 /= n;
    const double var1 = (1 + 2.0 * g * g) / 3 - double(g) * g;
    EXPECT_NEAR(m1, g, 4 * std::sqrt(var1 / n)) << g;
    EXPECT_NEAR(m2, (1 + 2.0 * g * g) / 3, 4 * std::sqrt(1.0 / n)) << g;
    std::sort(mu.begin(), mu.end());
    double ks = 0;
    for (int i = 0; i < n; ++i) {
      const double cdf = g == 0
                             ? (mu[i] + 1) / 2
                             : (1 - double(g) * g) / (2 * g) *
                                   (1 / std::sqrt(1 + double(g) * g - 2 * g * mu[i]) - 1 / (1 + double(g)));
      ks = std::max({ks, std::abs(cdf - double(i) / n), std::abs(cdf - double(i + 1) / n)});
    }
    EXPECT_LT(ks, 1.63 / std::sqrt(double(n))) << g;
  }
}

TEST(PhotonLanes, AzimuthsAreUniformOnTheCircle) {
  SKIP_WITHOUT_LANES();
  const int n = 1 << 19;
  std::vector<float> c(n), s(n);
  detail::sample_azimuths_lanes(5, 16, c.data(), s.data(), n);
  std::vector<double> angle(n);
  double worst_norm = 0, mean_c = 0, mean_s = 0, mean_cs = 0;
  for (int i = 0; i < n; ++i) {
    worst_norm = std::max(worst_norm, std::abs(double(c[i]) * c[i] + double(s[i]) * s[i] - 1));
    angle[i] = std::atan2(s[i], c[i]);
    mean_c += c[i];
    mean_s += s[i];
    mean_cs += double(c[i]) * s[i];
  }
  EXPECT_LT(worst_norm, 1e-6);
  // ⟨cos⟩ = ⟨sin⟩ = ⟨cos sin⟩ = 0 with variances 1/2, 1/2, 1/8 per draw.
  EXPECT_NEAR(mean_c / n, 0, 4 * std::sqrt(0.5 / n));
  EXPECT_NEAR(mean_s / n, 0, 4 * std::sqrt(0.5 / n));
  EXPECT_NEAR(mean_cs / n, 0, 4 * std::sqrt(0.125 / n));
  std::sort(angle.begin(), angle.end());
  double ks = 0;
  for (int i = 0; i < n; ++i) {
    const double cdf = (angle[i] + M_PI) / (2 * M_PI);
    ks = std::max({ks, std::abs(cdf - double(i) / n), std::abs(cdf - double(i + 1) / n)});
  }
  EXPECT_LT(ks, 1.63 / std::sqrt(double(n)));
}

TEST(PhotonLanes, VectorLogarithmMatchesStdLog) {
  SKIP_WITHOUT_LANES();
  // From the smallest step argument (2^-31) to 1, and up to 1e30: relative (absolute near 1) error.
  std::vector<float> x;
  for (double v = 0x1.0p-31; v < 1e30; v *= 1.0007)
    x.push_back(static_cast<float>(v));
  x.push_back(0x1.fffffep-1f);
  x.push_back(1.0f);
  while (x.size() % 8)
    x.push_back(0.5f);
  std::vector<float> y(x.size());
  detail::log_lanes(x.data(), y.data(), x.size());
  double worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double exact = std::log(double(x[i]));
    worst = std::max(worst, std::abs(y[i] - exact) / std::max(std::abs(exact), 1e-3));
  }
  EXPECT_LT(worst, 3e-7);
}

TEST(PhotonLanes, BoundaryReflectanceIsTheScalarKernels) {
  SKIP_WITHOUT_LANES();
  // Every incidence cosine on a fine grid (and the ends), into a lower, a higher and the same index,
  // against photon_transport.h's double-precision choice (matched 0, total internal reflection 1,
  // MCML's RFresnel between) to 2e-6; single precision loses more digits only next to the critical
  // angle, where the reflectance has a square-root edge.
  const std::vector<std::pair<double, double>> pairs = {
      {1.4, 1.0}, {1.0, 1.4}, {1.53, 1.34}, {1.34, 1.4}, {1.4, 1.4}};
  std::vector<float> ca1;
  for (int i = 0; i <= 20000; ++i)
    ca1.push_back(static_cast<float>(i / 20000.0));
  ca1.push_back(1e-7f);
  ca1.push_back(0x1.fffffep-1f);
  while (ca1.size() % 8)
    ca1.push_back(0.5f);
  for (const auto& [n1, n2] : pairs) {
    std::vector<float> r(ca1.size()), ca2(ca1.size());
    detail::boundary_reflectance_lanes(n1, n2, ca1.data(), r.data(), ca2.data(), ca1.size());
    const double cos_critical = n1 > n2 ? std::sqrt(1 - (n2 / n1) * (n2 / n1)) : 0.0;
    double worst = 0, worst_ca2 = 0, worst_at = 0;
    for (std::size_t i = 0; i < ca1.size(); ++i) {
      const double c = ca1[i];
      if (c == 0) continue;  // uz = 0 never meets a boundary
      double expected_ca2 = c, expected = 0;
      if (n1 != n2) {
        expected = c <= cos_critical ? 1.0 : detail::fresnel_reflectance(n1, n2, c, expected_ca2);
        if (c <= cos_critical) expected_ca2 = 0;
      }
      // Float rounding of ca2 = √(1 − sa2²) is amplified as 1/√(ca1 − critical) next to the edge.
      const double tolerance =
          2e-6 + (n1 > n2 ? 1e-6 / std::sqrt(std::max(std::abs(c - cos_critical), 1e-7)) : 0.0);
      const double error = std::abs(r[i] - expected) / tolerance;
      if (error > worst) worst = error, worst_at = c;
      if (expected < 1) worst_ca2 = std::max(worst_ca2, std::abs(ca2[i] - expected_ca2) / tolerance);
    }
    EXPECT_LT(worst, 1.0) << n1 << " into " << n2 << " at ca1 = " << worst_at;
    EXPECT_LT(worst_ca2, 1.0) << n1 << " into " << n2;
  }
}

TEST(PhotonLanes, RotationIsMcmlsSpin) {
  SKIP_WITHOUT_LANES();
  // Random directions, deflections and azimuths against MCML's Spin in double precision, on the poles
  // and next to them too; the new direction stays a unit vector.
  std::mt19937_64 random(17);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int n = 1 << 14;
  std::vector<float> ux(n), uy(n), uz(n), cost(n), cos_psi(n), sin_psi(n);
  std::vector<double> ex(n), ey(n), ez(n);
  for (int i = 0; i < n; ++i) {
    double z = uniform(random);
    if (i % 64 == 0) z = i % 128 == 0 ? 1.0 : -(1 - 3e-7);  // the poles and next to them
    const double phi = M_PI * uniform(random), t = std::sqrt(1 - z * z);
    const double ct = uniform(random), psi = M_PI * uniform(random);
    ux[i] = static_cast<float>(t * std::cos(phi));
    uy[i] = static_cast<float>(t * std::sin(phi));
    uz[i] = static_cast<float>(z);
    cost[i] = static_cast<float>(ct);
    cos_psi[i] = static_cast<float>(std::cos(psi));
    sin_psi[i] = static_cast<float>(std::sin(psi));
    const double st = std::sqrt(1 - double(cost[i]) * cost[i]), cp = cos_psi[i], sp = sin_psi[i];
    const double x = ux[i], y = uy[i], zz = uz[i];
    if (x == 0 && y == 0) {
      ex[i] = st * cp, ey[i] = st * sp, ez[i] = zz >= 0 ? cost[i] : -cost[i];
    } else {
      const double temp = std::sqrt(x * x + y * y);  // = √(1 − uz²) for a unit vector
      ex[i] = st * (x * zz * cp - y * sp) / temp + x * cost[i];
      ey[i] = st * (y * zz * cp + x * sp) / temp + y * cost[i];
      ez[i] = -st * cp * temp + zz * cost[i];
    }
  }
  detail::rotate_lanes(ux.data(), uy.data(), uz.data(), cost.data(), cos_psi.data(), sin_psi.data(), n);
  double worst = 0, worst_pole = 0, worst_norm = 0;
  for (int i = 0; i < n; ++i) {
    const double error = std::hypot(ux[i] - ex[i], uy[i] - ey[i], uz[i] - ez[i]);
    double& worst_here = i % 64 == 0 ? worst_pole : worst;
    worst_here = std::max(worst_here, error);
    worst_norm = std::max(
        worst_norm,
        std::abs(std::sqrt(double(ux[i]) * ux[i] + double(uy[i]) * uy[i] + double(uz[i]) * uz[i]) - 1));
  }
  EXPECT_LT(worst, 2e-6);
  EXPECT_LT(worst_pole, 2e-6);
  EXPECT_LT(worst_norm, 2e-6);
  // Ten thousand deflections in a row (more than a packet meets before the roulette in the seven-layer
  // skin): the direction's length drifts by rounding only, no more than 1e-4.
  for (int k = 0; k < 10000; ++k) {
    for (int i = 0; i < 64; ++i) {
      cost[i] = static_cast<float>(uniform(random));
      const double psi = M_PI * uniform(random);
      cos_psi[i] = static_cast<float>(std::cos(psi));
      sin_psi[i] = static_cast<float>(std::sin(psi));
    }
    detail::rotate_lanes(ux.data(), uy.data(), uz.data(), cost.data(), cos_psi.data(), sin_psi.data(), 64);
  }
  double drift = 0;
  for (int i = 0; i < 64; ++i)
    drift = std::max(
        drift,
        std::abs(std::sqrt(double(ux[i]) * ux[i] + double(uy[i]) * uy[i] + double(uz[i]) * uz[i]) - 1));
  EXPECT_LT(drift, 1e-4);
}

TEST(PhotonLanes, LanesKernelNamesWhatItNeeds) {
  LayeredSlab slab;
  for (int i = 0; i < 9; ++i)
    slab.layers.push_back({1.4, 0.1, 10, 0.9, 0.1});
  MonteCarloOptions options;
  options.photons = 10;
  options.kernel = MonteCarloKernel::kLanes;
  if (lanes_here()) {
    EXPECT_EQ(error_message([&] { monte_carlo(slab, options); }),
              "Monte Carlo kernel \"lanes\" traces at most 8 layers, got 9 layers");
  }
  // kAuto falls back to the scalar kernel for such a slab.
  options.kernel = MonteCarloKernel::kAuto;
  EXPECT_EQ(monte_carlo(slab, options).kernel, MonteCarloKernel::kScalar);
  // ... and runs the lanes for a slab they can trace, where the CPU has them; kLanes says why not where
  // it has not (the spectral_test_baseline_kernels run, PERFUSE_SIMD=sse).
  slab.layers.resize(2);
  EXPECT_EQ(monte_carlo(slab, options).kernel,
            lanes_here() ? MonteCarloKernel::kLanes : MonteCarloKernel::kScalar);
  if (!lanes_here()) {
    options.kernel = MonteCarloKernel::kLanes;
    EXPECT_NE(error_message([&] { monte_carlo(slab, options); }).find("needs a CPU with AVX2 and FMA"),
              std::string::npos);
  }
}

}  // namespace
