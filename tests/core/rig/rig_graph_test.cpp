// The host graph: its raw-weight normalisation, albedo and geometric outputs against independent
// implementations (blend_weights + haemoglobin, spectral::albedo, geometry::divergence_haemoglobin).
#include "perfuse/rig/rig_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "../expect_error.h"
#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/color/color_config.h"
#include "perfuse/geometry/divergence_haemoglobin.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/spectral/albedo.h"
#include "perfuse/spectral/skin_lut.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::rig::Rig;

namespace {

using perfuse::testing::expect_error;

constexpr int kW = 48, kH = 40;

Rig make_rig() {
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map neutral(kW, kH, {"haemoglobin"}), melanin(kW, kH, {"melanin"}), joy(kW, kH, {"haemoglobin"}),
      anger(kW, kH, {"haemoglobin"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float n = normal(rng);
      neutral.at(x, y, 0) = 0.03f + 0.0004f * x + 0.004f * n;
      joy.at(x, y, 0) = 0.05f + 0.0003f * y + 0.006f * n;
      anger.at(x, y, 0) = 0.07f + 0.008f * n;
      melanin.at(x, y, 0) = 0.02f + 0.3f * float(x * y) / (kW * kH);  // spans most of the LUT's axis
    }
  perfuse::rig::RigBuildOptions options;
  options.radius = 5;
  options.downsample_factor = 4;
  return perfuse::rig::build_rig(neutral, melanin, {{"joy", joy, "j"}, {"anger", anger, "a"}}, options);
}

// A small Kubelka–Munk albedo LUT (16 × 12, log axes) and its axes, as the spectral module makes it.
struct Lut {
  Map map;
  perfuse::spectral::LutAxis melanin, haemoglobin;
};
Lut make_lut() {
  perfuse::spectral::SkinLutOptions options;
  options.melanin = {0.01, 0.45, 16, perfuse::spectral::AxisSpacing::kLog};
  options.haemoglobin = {0.002, 0.2, 12, perfuse::spectral::AxisSpacing::kLog};
  const auto table = perfuse::spectral::skin_reflectance_table(perfuse::spectral::SkinParameters{}, options);
  const auto config = perfuse::color::Config::builtin();
  return {perfuse::spectral::albedo_lut(table, "Linear Rec.709", config), options.melanin,
          options.haemoglobin};
}

perfuse::rig::RigAlbedoLut rig_lut(const Lut& lut) {
  perfuse::rig::RigAlbedoLut out;
  out.lut = lut.map;
  out.melanin = {lut.melanin.first, lut.melanin.last, lut.melanin.count, true};
  out.haemoglobin = {lut.haemoglobin.first, lut.haemoglobin.last, lut.haemoglobin.count, true};
  return out;
}

double max_abs_difference(const Map& a, const Map& b) {
  EXPECT_EQ(a.width(), b.width());
  EXPECT_EQ(a.height(), b.height());
  EXPECT_EQ(a.channels(), b.channels());
  double worst = 0;
  for (std::size_t i = 0; i < a.pixel_count() * a.channels(); ++i)
    worst = std::max(worst, double(std::abs(a.data()[i] - b.data()[i])));
  return worst;
}

TEST(RigGraph, RawWeightsAreNormalisedInTheGraphAsEq51) {
  const Rig rig = make_rig();
  const auto graph = perfuse::rig::rig_graph(rig);
  // Under one, over one (joy + anger = 1.7), exactly one, negative (counts as 0), none.
  const std::vector<std::map<std::string, double>> cases = {{{"joy", 0.3}, {"anger", 0.2}},
                                                            {{"joy", 1.0}, {"anger", 0.7}},
                                                            {{"anger", 1.0}},
                                                            {{"joy", -0.4}, {"anger", 0.5}},
                                                            {}};
  for (const auto& raw : cases) {
    const Map expected = perfuse::rig::haemoglobin(rig, perfuse::rig::blend_weights(raw, true));
    const Map graphed = perfuse::rig::interpret_graph(graph, rig, raw);
    EXPECT_LT(max_abs_difference(expected, graphed), 2e-7);
  }
}

TEST(RigGraph, AlbedoEqualsTheSpectralAlbedoOfTheBlend) {
  Rig rig = make_rig();
  const Lut lut = make_lut();
  rig.albedo_lut = rig_lut(lut);
  const auto graph = perfuse::rig::rig_graph(rig);
  ASSERT_TRUE(graph.outputs.count("albedo"));
  ASSERT_FALSE(graph.outputs.count("geometric_albedo"));  // no β yet
  for (const auto& raw : std::vector<std::map<std::string, double>>{{}, {{"joy", 0.6}, {"anger", 0.4}}}) {
    const Map h = perfuse::rig::haemoglobin(rig, perfuse::rig::blend_weights(raw));
    const Map expected =
        perfuse::spectral::albedo(rig.neutral_melanin, h, lut.map, lut.melanin, lut.haemoglobin);
    const Map graphed = perfuse::rig::interpret_graph(graph, rig, raw, "albedo");
    ASSERT_EQ(graphed.channels(), 3);
    // Float texture coordinates against the double positions of spectral::albedo.
    EXPECT_LT(max_abs_difference(expected, graphed), 1e-5);
  }
  // The melanin output is the neutral melanin.
  EXPECT_EQ(max_abs_difference(perfuse::rig::interpret_graph(graph, rig, {}, "melanin"), rig.neutral_melanin),
            0.0);
}

TEST(RigGraph, GeometricOutputEqualsDivergenceHaemoglobin) {
  Rig rig = make_rig();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  Map beta(kW, kH, {"beta"}), divergence(kW, kH, {"divergence"});
  for (std::size_t i = 0; i < beta.pixel_count(); ++i) {
    beta.data()[i] = 0.02f * uniform(rng);
    divergence.data()[i] = 0.3f * uniform(rng);
  }
  rig.beta = beta;
  rig.beta_file = {"beta.exr", "beta"};
  rig.albedo_lut = rig_lut(make_lut());
  const auto graph = perfuse::rig::rig_graph(rig);
  const Map expected = perfuse::geometry::divergence_haemoglobin(rig.neutral_haemoglobin, beta, divergence);
  const Map graphed = perfuse::rig::interpret_graph(graph, rig, {}, "geometric_haemoglobin",
                                                    {{perfuse::rig::kDivergenceAttribute, divergence}});
  EXPECT_LT(max_abs_difference(expected, graphed), 1e-7);
  EXPECT_TRUE(graph.outputs.count("geometric_albedo"));
  expect_error([&] { perfuse::rig::interpret_graph(graph, rig, {}, "geometric_haemoglobin"); },
               "perfuse_divergence");
  expect_error([&] { perfuse::rig::interpret_graph(graph, rig, {}, "sheen"); }, "albedo, geometric_albedo");
}

TEST(RigLutAxis, CoordinateIsTheSpectralPositionOnTexelCentres) {
  for (const auto spacing : {perfuse::spectral::AxisSpacing::kLog, perfuse::spectral::AxisSpacing::kLinear}) {
    const perfuse::spectral::LutAxis axis{0.002, 0.3, 37, spacing};
    const perfuse::rig::RigLutAxis rig_axis{0.002, 0.3, 37, spacing == perfuse::spectral::AxisSpacing::kLog};
    for (const double v : {0.0, 0.001, 0.002, 0.0137, 0.1, 0.29999, 0.3, 0.8}) {
      EXPECT_NEAR(rig_axis.coordinate(v), (axis.position(v) + 0.5) / 37, 1e-12) << v;
    }
  }
}

TEST(RigFolder, AlbedoLutAndBetaRoundTripAndAreValidated) {
  perfuse::testing::ScratchFolder scratch;
  Rig rig = make_rig();
  rig.albedo_lut = rig_lut(make_lut());
  Map beta(kW, kH, {"beta"}, 0.01f);
  beta.at(3, 4, 0) = -0.02f;
  rig.beta = beta;
  const fs::path folder = scratch.path() / "face.perfuse";
  perfuse::rig::write_rig(rig, folder);
  const Rig back = perfuse::rig::read_rig(folder);
  ASSERT_TRUE(back.albedo_lut && back.beta);
  EXPECT_EQ(max_abs_difference(back.albedo_lut->lut, rig.albedo_lut->lut), 0.0);
  EXPECT_EQ(max_abs_difference(*back.beta, beta), 0.0);
  EXPECT_EQ(back.albedo_lut->haemoglobin.count, 12);
  EXPECT_TRUE(back.albedo_lut->melanin.log);
  // The manifest names the outputs hosts build.
  std::ifstream in(folder / "rig.json");
  const auto doc = nlohmann::json::parse(in);
  for (const char* output : {"haemoglobin", "melanin", "albedo", "geometric_haemoglobin", "geometric_albedo"})
    EXPECT_TRUE(doc["graph"]["outputs"].contains(output)) << output;
  // A missing β file is named.
  fs::remove(folder / "beta.exr");
  expect_error([&] { perfuse::rig::read_rig(folder); }, "beta.exr");
}

}  // namespace
