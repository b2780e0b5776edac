#include "perfuse/spectral/monte_carlo.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "../../../core/src/spectral/photon_transport.h"  // the private kernel: its step sampler
#include "perfuse/base/simd.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/spectral_table.h"
#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::testing::error_message;

namespace {

struct ReferenceCase {
  std::string name, layers_cm;
  double rsp = 0, rd = 0, absorbed = 0, tt = 0;
};

// Published MCML results (test material, read from the shared data folder; see its README).
std::vector<ReferenceCase> reference_cases() {
  const std::filesystem::path path =
      std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "references" / "monte_carlo_reference_slabs.csv";
  std::ifstream file(path);
  std::vector<ReferenceCase> cases;
  std::string line;
  bool header = true;
  while (std::getline(file, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    // case,"layers",photons,Rsp,Rd,A,Tt
    ReferenceCase c;
    const auto q1 = line.find('"'), q2 = line.find('"', q1 + 1);
    c.name = line.substr(0, q1 - 1);
    c.layers_cm = line.substr(q1 + 1, q2 - q1 - 1);
    std::stringstream rest(line.substr(q2 + 2));
    std::string field;
    std::vector<double> numbers;
    while (std::getline(rest, field, ','))
      numbers.push_back(std::stod(field));
    c.rsp = numbers.at(1);
    c.rd = numbers.at(2);
    c.absorbed = numbers.at(3);
    c.tt = numbers.at(4);
    cases.push_back(c);
  }
  return cases;
}

// Both kernels where the CPU has the lanes (the scalar reference alone elsewhere).
std::vector<MonteCarloKernel> kernels() {
  if (perfuse::cpu_has_avx2_fma()) return {MonteCarloKernel::kScalar, MonteCarloKernel::kLanes};
  return {MonteCarloKernel::kScalar};
}
const char* kernel_name(MonteCarloKernel kernel) {
  return kernel == MonteCarloKernel::kLanes ? "lanes" : "scalar";
}

// The reference's layers are in cm and cm^-1; ours in mm and mm^-1.
LayeredSlab slab_from_cm(const std::string& layers_cm) {
  LayeredSlab slab = LayeredSlab::parse(layers_cm);
  for (MonteCarloLayer& layer : slab.layers) {
    layer.absorption_mm_inv /= 10;
    layer.scattering_mm_inv /= 10;
    layer.thickness_mm *= 10;
  }
  return slab;
}

TEST(MonteCarlo, AgreesWithPublishedMcmlSlabs) {
  const std::vector<ReferenceCase> cases = reference_cases();
  if (cases.empty())
    GTEST_SKIP() << "no " << PERFUSE_SHARED_DATA_DIR << "/references/monte_carlo_reference_slabs.csv";
  ASSERT_EQ(cases.size(), 2u);
  for (const MonteCarloKernel kernel : kernels()) {
    for (const ReferenceCase& c : cases) {
      SCOPED_TRACE(kernel_name(kernel));
      MonteCarloOptions options;
      options.photons = 1000000;
      options.seed = 11;
      options.kernel = kernel;
      const MonteCarloResult result = monte_carlo(slab_from_cm(c.layers_cm), options);
      // Within 3 standard errors: ours and the reference run's (its spread of Rd is about 4e-4).
      const double sigma = std::hypot(result.diffuse_reflectance_stderr, 4e-4);
      EXPECT_NEAR(result.specular_reflectance, c.rsp, 1e-6) << c.name;
      EXPECT_NEAR(result.diffuse_reflectance, c.rd, 3 * sigma) << c.name;
      // A and Tt have no published error; the same order of spread as Rd (binomial at 1e6 photons).
      EXPECT_NEAR(result.absorbed_fraction, c.absorbed, 3 * std::hypot(1e-3, 4e-4)) << c.name;
      EXPECT_NEAR(result.transmittance, c.tt, 3 * std::hypot(1e-3, 4e-4)) << c.name;
      EXPECT_NEAR(result.specular_reflectance + result.diffuse_reflectance + result.absorbed_fraction +
                      result.transmittance,
                  1.0, 5e-3)
          << c.name;
    }
  }
}

TEST(MonteCarlo, ClearSlabIsFresnelAnalytic) {
  // A clear slab of index 1.5 in air, normal incidence: r = 0.04 at each face; the packets bounce
  // straight, so Rsp = r, Rd = r (1 − r)² / (1 − r²) · ... summed: Tt = (1 − r)² / (1 − r²).
  LayeredSlab slab;
  slab.layers = {{1.5, 0.0, 0.0, 0.0, 1.0}};
  for (const MonteCarloKernel kernel : kernels()) {
    SCOPED_TRACE(kernel_name(kernel));
    MonteCarloOptions options;
    options.photons = 200000;
    options.kernel = kernel;
    const MonteCarloResult result = monte_carlo(slab, options);
    const double r = 0.04;
    EXPECT_NEAR(result.specular_reflectance, r, 1e-12);
    const double tt = (1 - r) * (1 - r) / (1 - r * r);
    const double sigma = std::sqrt(tt * (1 - tt) / options.photons);
    EXPECT_NEAR(result.transmittance, tt, 4 * sigma);
    EXPECT_NEAR(result.diffuse_reflectance, 1 - r - tt, 4 * sigma);
    EXPECT_EQ(result.absorbed_fraction, 0.0);
  }
}

TEST(MonteCarlo, PureAbsorberIsBeerLambert) {
  LayeredSlab slab;
  slab.layers = {{1.0, 0.7, 0.0, 0.0, 2.0}};
  for (const MonteCarloKernel kernel : kernels()) {
    SCOPED_TRACE(kernel_name(kernel));
    MonteCarloOptions options;
    options.photons = 200000;
    options.kernel = kernel;
    const MonteCarloResult result = monte_carlo(slab, options);
    const double tt = std::exp(-1.4);
    EXPECT_NEAR(result.transmittance, tt, 4 * std::sqrt(tt * (1 - tt) / options.photons));
    EXPECT_EQ(result.diffuse_reflectance, 0.0);
  }
}

TEST(MonteCarlo, ZigguratStepsAreExponential) {
  // The step sampler (Marsaglia–Tsang ziggurat) against the exponential distribution: Kolmogorov–
  // Smirnov over 1e6 draws (critical value 1.63 / sqrt(n) at the 1 % level), the mean and variance (both
  // 1), and the far tail beyond the ziggurat's base strip (r = 7.697: e^-r of the draws).
  perfuse::spectral::detail::Random random(3, 0);
  const int n = 1000000;
  std::vector<double> x(n);
  double sum = 0, sum2 = 0;
  int tail = 0;
  for (double& v : x) {
    v = random.exponential();
    sum += v;
    sum2 += v * v;
    tail += v > perfuse::spectral::detail::ExponentialZiggurat::kR;
  }
  std::sort(x.begin(), x.end());
  double ks = 0;
  for (int i = 0; i < n; ++i) {
    const double cdf = 1 - std::exp(-x[i]);
    ks = std::max({ks, std::abs(cdf - double(i) / n), std::abs(cdf - double(i + 1) / n)});
  }
  EXPECT_LT(ks, 1.63 / std::sqrt(double(n)));
  EXPECT_NEAR(sum / n, 1.0, 4 / std::sqrt(double(n)));                         // s.d. of the mean: 1/sqrt(n)
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0, 4 * std::sqrt(8.0 / n));  // var of s²: 8/n
  const double p_tail = std::exp(-perfuse::spectral::detail::ExponentialZiggurat::kR);
  EXPECT_NEAR(tail, n * p_tail, 4 * std::sqrt(n * p_tail));
}

TEST(MonteCarlo, ReproducibleWhateverTheThreadCount) {
  // The scalar reference (photon_lanes_test.cpp checks the lanes).
  LayeredSlab slab = LayeredSlab::parse("1.4;0.5;20;0.8;0.25 | 1.4;0.2;10;0.8;inf");
  MonteCarloOptions options;
  options.kernel = MonteCarloKernel::kScalar;
  options.photons = 3 * kMonteCarloChunkPhotons + 17;
  options.nthreads = 1;
  const MonteCarloResult one = monte_carlo(slab, options);
  options.nthreads = 2;
  const MonteCarloResult two = monte_carlo(slab, options);
  options.nthreads = 0;
  const MonteCarloResult all = monte_carlo(slab, options);
  EXPECT_EQ(one.diffuse_reflectance, two.diffuse_reflectance);
  EXPECT_EQ(one.absorbed_fraction, two.absorbed_fraction);
  EXPECT_EQ(one.diffuse_reflectance, all.diffuse_reflectance);
  options.seed = 2;
  EXPECT_NE(monte_carlo(slab, options).diffuse_reflectance, one.diffuse_reflectance);
  // The standard error is what seeds actually scatter by: 20 runs, spread of Rd against the stderr.
  double sum = 0, sum2 = 0;
  const int runs = 20;
  for (int s = 0; s < runs; ++s) {
    options.seed = 100 + s;
    const double rd = monte_carlo(slab, options).diffuse_reflectance;
    sum += rd;
    sum2 += rd * rd;
  }
  const double spread = std::sqrt((sum2 - sum * sum / runs) / (runs - 1));
  EXPECT_NEAR(spread / one.diffuse_reflectance_stderr, 1.0, 0.45);  // χ² with 19 dof: ±0.3 at 2σ
}

TEST(MonteCarlo, SkinReflectanceAgreesRoughlyWithKubelkaMunkShape) {
  // Rd falls with haemoglobin at 540 nm (the Q bands) by more than its error.
  SkinParameters skin;
  MonteCarloOptions options;
  options.photons = 20000;
  const WavelengthGrid grid(540, 540, 1);
  skin.blood_fraction = 0.005;
  Spectrum low_err, high_err;
  const Spectrum low = monte_carlo_reflectance(skin, grid, options, &low_err);
  skin.blood_fraction = 0.08;
  const Spectrum high = monte_carlo_reflectance(skin, grid, options, &high_err);
  EXPECT_GT(low[0] - high[0], 5 * std::hypot(low_err[0], high_err[0]));
}

TEST(MonteCarlo, BadLayersNameTheLayerAndParameter) {
  EXPECT_EQ(error_message([] { LayeredSlab::parse("1.4;0.1;10;0.9;0"); }),
            "layer 1 thickness must be > 0 mm, got 0");
  EXPECT_NE(error_message([] {
              LayeredSlab::parse("1.4;0.1;10;0.9;1 | 1.4;-1;10;0.9;1");
            }).find("layer 2 absorption must be >= 0"),
            std::string::npos);
  EXPECT_NE(error_message([] { LayeredSlab::parse("1.4;0.1;10;1.5;1"); }).find("anisotropy"),
            std::string::npos);
  EXPECT_NE(error_message([] { LayeredSlab::parse("1.4;0.1;10;0.9"); }).find("5 fields"), std::string::npos);
  EXPECT_NE(error_message([] { LayeredSlab::parse("1.4;nan;10;0.9;1"); }).find("mua"), std::string::npos);
  EXPECT_NE(error_message([] {
              LayeredSlab::parse("1.4;0.1;10;0.9;inf | 1.4;0.1;10;0.9;1");
            }).find("semi-infinite"),
            std::string::npos);
  EXPECT_NE(error_message([] { LayeredSlab::parse("0.5;0.1;10;0.9;1"); }).find("refractive index"),
            std::string::npos);
  MonteCarloOptions options;
  options.photons = 0;
  EXPECT_NE(
      error_message([&] { monte_carlo(LayeredSlab::parse("1.4;0.1;10;0.9;1"), options); }).find("photons"),
      std::string::npos);
}

}  // namespace
