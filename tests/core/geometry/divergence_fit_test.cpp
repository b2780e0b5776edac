#include "perfuse/geometry/divergence_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/geometry/divergence_haemoglobin.h"

using perfuse::image::Map;

namespace {

TEST(DivergenceFit, RecoversAKnownBetaFromNoisyData) {
  const int w = 24, h = 20, frames = 80;
  const double noise_sigma = 0.002;
  auto beta_true = [](int x, int y) { return 0.05 + 0.03 * std::sin(0.4 * x) * std::cos(0.3 * y); };
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, noise_sigma);
  std::vector<Map> divergence, haemoglobin;
  std::vector<double> amplitude(frames);
  for (int f = 0; f < frames; ++f) {
    amplitude[f] = f == 0 ? 0.0 : 0.4 * std::sin(0.2 * f) + 0.1 * std::cos(0.7 * f);
    Map d(w, h, {"divergence"}), hb(w, h, {"haemoglobin"});
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double xf = amplitude[f] * (1 + 0.5 * std::cos(0.2 * x + 0.1 * y));
        d.at(x, y, 0) = float(xf);
        // H_0 = 0.03 + spatial pattern; the change follows β·x plus measurement noise.
        hb.at(x, y, 0) = float(0.03 + 0.001 * x + beta_true(x, y) * xf + (f > 0 ? noise(rng) : 0.0));
      }
    divergence.push_back(d);
    haemoglobin.push_back(hb);
  }
  const auto fit = perfuse::geometry::divergence_fit(divergence, haemoglobin);
  EXPECT_EQ(fit.fitted_texels, w * h);
  double worst_z = 0, mean_r = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sxx = 0;
      for (int f = 0; f < frames; ++f)
        sxx += double(divergence[f].at(x, y, 0)) * divergence[f].at(x, y, 0);
      // The estimate's standard error is σ / sqrt(Σx²): every texel within 4.5 of them.
      const double standard_error = noise_sigma / std::sqrt(sxx);
      worst_z = std::max(worst_z, std::abs(fit.beta.at(x, y, 0) - beta_true(x, y)) / standard_error);
      mean_r += fit.pearson.at(x, y, 0);
    }
  EXPECT_LT(worst_z, 4.5);
  EXPECT_GT(mean_r / (w * h), 0.95);
  // Reconstruction error per frame: the noise itself (frame 0: none).
  EXPECT_EQ(fit.frame_rms_error[0], 0.0);
  for (int f = 1; f < frames; ++f)
    EXPECT_NEAR(fit.frame_rms_error[f], noise_sigma, 0.25 * noise_sigma) << "frame " << f;
}

TEST(DivergenceFit, TexelsWithoutDeformationOrWithNanAreNotFitted) {
  std::vector<Map> d(3, Map(2, 1, {"divergence"})), hb(3, Map(2, 1, {"haemoglobin"}));
  for (int f = 0; f < 3; ++f) {
    d[f].at(1, 0, 0) = 0.1f * f;
    hb[f].at(1, 0, 0) = 0.2f * f;
    hb[f].at(0, 0, 0) = 0.5f * f;  // haemoglobin changes where nothing deforms
  }
  auto fit = perfuse::geometry::divergence_fit(d, hb);
  EXPECT_EQ(fit.beta.at(0, 0, 0), 0.0f);
  EXPECT_TRUE(std::isnan(fit.pearson.at(0, 0, 0)));
  EXPECT_NEAR(fit.beta.at(1, 0, 0), 2.0, 1e-6);
  EXPECT_NEAR(fit.pearson.at(1, 0, 0), 1.0, 1e-6);
  d[2].at(1, 0, 0) = NAN;
  fit = perfuse::geometry::divergence_fit(d, hb);
  EXPECT_TRUE(std::isnan(fit.beta.at(1, 0, 0)));
  EXPECT_EQ(fit.fitted_texels, 0);
}

TEST(DivergenceFit, MismatchedFramesAreErrors) {
  std::vector<Map> d(3, Map(4, 4, {"divergence"})), hb(2, Map(4, 4, {"haemoglobin"}));
  EXPECT_THROW(perfuse::geometry::divergence_fit(d, hb), perfuse::Error);
  hb.push_back(Map(4, 5, {"haemoglobin"}));
  try {
    perfuse::geometry::divergence_fit(d, hb);
    FAIL() << "no error";
  } catch (const perfuse::Error& error) {
    EXPECT_NE(std::string(error.what()).find("frame 2 is 4 x 5"), std::string::npos) << error.what();
  }
}

TEST(DivergenceHaemoglobin, AddsBetaTimesDivergenceToTheNeutral) {
  Map neutral(3, 2, {"haemoglobin"}, 0.04f), beta(3, 2, {"beta"}, 0.5f), div(3, 2, {"divergence"}, -0.02f);
  div.at(2, 1, 0) = NAN;
  const Map h = perfuse::geometry::divergence_haemoglobin(neutral, beta, div);
  EXPECT_NEAR(h.at(0, 0, 0), 0.04 - 0.01, 1e-7);
  EXPECT_NEAR(h.at(2, 1, 0), 0.04, 1e-7);  // no divergence: the neutral
  const auto v = perfuse::geometry::divergence_haemoglobin({0.1, 0.2}, {1.0, 2.0}, {0.5, -0.05});
  EXPECT_NEAR(v[0], 0.6, 1e-12);
  EXPECT_NEAR(v[1], 0.1, 1e-12);
  EXPECT_THROW(perfuse::geometry::divergence_haemoglobin(neutral, Map(2, 2, {"beta"}), div), perfuse::Error);
}

}  // namespace
