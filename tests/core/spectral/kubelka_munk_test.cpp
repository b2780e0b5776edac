#include "perfuse/spectral/kubelka_munk.h"

#include <gtest/gtest.h>

#include <cmath>

#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/scattering.h"
#include "spectral_test_util.h"

using namespace perfuse::spectral;
using perfuse::testing::error_message;

namespace {

// Kubelka's hyperbolic solution (Kubelka 1948) with K_KM = 2μa, S_KM = 2μs: an independent form of
// docs/science.md §1.1's exponential one. a = 1 + K/S, b = sqrt(a² − 1).
LayerReflectance hyperbolic_kubelka_munk(double mua, double mus, double d) {
  const double K = 2 * mua, S = 2 * mus;
  const double a = 1 + K / S, b = std::sqrt(a * a - 1);
  const double denominator = a * std::sinh(b * S * d) + b * std::cosh(b * S * d);
  return {std::sinh(b * S * d) / denominator, b / denominator};
}

TEST(KubelkaMunk, AgreesWithKubelkasHyperbolicForm) {
  for (double mua : {0.01, 0.3, 5.0})
    for (double mus : {0.5, 3.0, 20.0})
      for (double d : {0.05, 0.25, 2.0}) {
        const LayerReflectance ours = kubelka_munk_layer(mua, mus, d);
        const LayerReflectance theirs = hyperbolic_kubelka_munk(mua, mus, d);
        EXPECT_NEAR(ours.reflectance, theirs.reflectance, 1e-12) << mua << " " << mus << " " << d;
        EXPECT_NEAR(ours.transmittance, theirs.transmittance, 1e-12) << mua << " " << mus << " " << d;
      }
}

TEST(KubelkaMunk, NoAbsorptionLimit) {
  // μa = 0: R = S d / (1 + S d) with S = 2μs, and R + T = 1 (nothing is lost).
  for (double d : {0.1, 1.0, 10.0}) {
    const double sd = 2 * 4.0 * d;
    const LayerReflectance exact = kubelka_munk_layer(0.0, 4.0, d);
    EXPECT_NEAR(exact.reflectance, sd / (1 + sd), 1e-15);
    EXPECT_NEAR(exact.reflectance + exact.transmittance, 1.0, 1e-15);
    // The general formula approaches the limit continuously.
    const LayerReflectance near = kubelka_munk_layer(1e-9, 4.0, d);
    EXPECT_NEAR(near.reflectance, sd / (1 + sd), 1e-6);
  }
  EXPECT_EQ(kubelka_munk_semi_infinite(0.0, 4.0), 1.0);
}

TEST(KubelkaMunk, ThickLayerTendsToRInfinity) {
  for (double mua : {0.02, 0.5, 10.0}) {
    const double mus = 3.0;
    const double beta = std::sqrt(2 * mua / (2 * mua + 4 * mus));
    const double r_infinity = (1 - beta) / (1 + beta);
    EXPECT_NEAR(kubelka_munk_semi_infinite(mua, mus), r_infinity, 1e-15);
    const LayerReflectance thick = kubelka_munk_layer(mua, mus, 1e4);  // e^{Kd} would overflow
    EXPECT_NEAR(thick.reflectance, r_infinity, 1e-12);
    EXPECT_NEAR(thick.transmittance, 0.0, 1e-12);
  }
}

TEST(KubelkaMunk, TwoLayersSumTheInterReflections) {
  // Sum the series of bounces between the layers explicitly: R1 + T1² R2 Σ (R1 R2)^k.
  const LayerReflectance top = kubelka_munk_layer(0.4, 6.0, 0.25);
  const LayerReflectance bottom = kubelka_munk_layer(0.1, 2.0, 3.0);
  double reflectance = top.reflectance, transmittance = 0, bounce = 1;
  for (int k = 0; k < 200; ++k) {
    reflectance += top.transmittance * top.transmittance * bottom.reflectance * bounce;
    transmittance += top.transmittance * bottom.transmittance * bounce;
    bounce *= top.reflectance * bottom.reflectance;
  }
  const LayerReflectance both = kubelka_munk_two_layer(top, bottom);
  EXPECT_NEAR(both.reflectance, reflectance, 1e-14);
  EXPECT_NEAR(both.transmittance, transmittance, 1e-14);
}

TEST(KubelkaMunk, SkinIsTheSpecTwoLayerModel) {
  // K(m, h, λ) built by hand from the formulas of docs/science.md §1 at 550 nm.
  SkinParameters skin;
  skin.melanin_fraction = 0.1;
  skin.blood_fraction = 0.03;
  const WavelengthGrid grid(550, 550, 1);
  const double mua_epi = epidermis_absorption_mm_inv(0.1, 0.7, grid)[0];
  const double mua_derm = dermis_absorption_mm_inv(0.03, 0.75, grid)[0];
  const double mus_epi = 0.375 * reduced_scattering_mm_inv(550.0);
  const double mus_derm = 0.375 * 0.5 * reduced_scattering_mm_inv(550.0);
  const LayerReflectance e = hyperbolic_kubelka_munk(mua_epi, mus_epi, 0.25);
  const double b = std::sqrt(2 * mua_derm / (2 * mua_derm + 4 * mus_derm));
  const double r2 = (1 - b) / (1 + b);
  const double expected = e.reflectance + e.transmittance * e.transmittance * r2 / (1 - e.reflectance * r2);
  EXPECT_NEAR(kubelka_munk_reflectance(skin, grid)[0], expected, 1e-12);
}

TEST(KubelkaMunk, ReflectanceFallsWithHaemoglobinAndMelanin) {
  const WavelengthGrid grid;
  const int at_420 = 2, at_540 = 14;
  SkinParameters skin;
  Spectrum previous;
  for (double h = 0.001; h <= 0.1; h *= 1.5) {
    skin.blood_fraction = h;
    const Spectrum r = kubelka_munk_reflectance(skin, grid);
    if (previous.size() > 0) {
      EXPECT_LT(r[at_420], previous[at_420]) << h;
      EXPECT_LT(r[at_540], previous[at_540]) << h;
    }
    previous = r;
  }
  skin.blood_fraction = 0.02;
  previous = Spectrum();
  for (double m = 0.001; m <= 0.5; m *= 1.5) {
    skin.melanin_fraction = m;
    const Spectrum r = kubelka_munk_reflectance(skin, grid);
    if (previous.size() > 0) {
      for (int i = 0; i < grid.size(); ++i)
        EXPECT_LT(r[i], previous[i]) << m << " at " << grid.nm(i);
    }
    previous = r;
  }
}

TEST(KubelkaMunk, BadInputNamesTheParameter) {
  SkinParameters skin;
  skin.melanin_fraction = 1.3;
  EXPECT_EQ(error_message([&] { kubelka_munk_reflectance(skin, WavelengthGrid()); }),
            "melanin fraction must be in [0, 1], got 1.3");
  skin = SkinParameters();
  skin.blood_fraction = -0.1;
  EXPECT_NE(error_message([&] { skin.validate(); }).find("blood"), std::string::npos);
  skin = SkinParameters();
  skin.epidermis_thickness_mm = 0;
  EXPECT_NE(error_message([&] { skin.validate(); }).find("epidermis thickness must be > 0 mm"),
            std::string::npos);
  skin = SkinParameters();
  skin.oxygen_saturation = std::nan("");
  EXPECT_NE(error_message([&] { skin.validate(); }).find("oxygen saturation"), std::string::npos);
  EXPECT_NE(error_message([] { kubelka_munk_layer(0.1, 1.0, 0.0); }).find("thickness"), std::string::npos);
  EXPECT_NE(error_message([] { kubelka_munk_layer(-0.1, 1.0, 1.0); }).find("absorption"), std::string::npos);
}

}  // namespace
