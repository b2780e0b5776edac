// Blending (rig.h "Blending"): normalised (Eq 5.1) against additive (a FACS rig's keys). The additive
// result is checked against its closed form built from independent single-key evaluations,
// H = max(0, Hn + Σ ri (Hi − Hn)) with Hi the rig at key i alone (weight 1) and Hn the neutral alone;
// the two modes agree bit for bit where Σ ri ≤ 1; the graph interpreter equals the fast evaluator; the
// folder round trip and the errors.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "../expect_error.h"
#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/rig/rig_graph.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::rig::Blending;
using perfuse::rig::Rig;
using perfuse::rig::Weights;

namespace {

using perfuse::testing::expect_error;

constexpr int kW = 48, kH = 40;

// Three keys: two that fill (smile on the left and right halves) and one that drains everywhere.
Rig make_rig(Blending blending, int factor = 4) {
  std::mt19937 rng(23);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map neutral(kW, kH, {"haemoglobin"}), left(kW, kH, {"haemoglobin"}), right(kW, kH, {"haemoglobin"}),
      drain(kW, kH, {"haemoglobin"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float n = normal(rng), base = 0.03f + 0.0003f * x;
      neutral.at(x, y, 0) = base + 0.003f * n;
      left.at(x, y, 0) = base + (x < kW / 2 ? 0.02f : 0.0f) + 0.003f * n;
      right.at(x, y, 0) = base + (x >= kW / 2 ? 0.025f : 0.0f) + 0.003f * n;
      drain.at(x, y, 0) = 0.45f * base + 0.002f * n;
    }
  perfuse::rig::RigBuildOptions options;
  options.radius = 5;
  options.downsample_factor = factor;
  options.blending = blending;
  return perfuse::rig::build_rig(
      neutral, Map(kW, kH, {"melanin"}, 0.1f),
      {{"mouthSmileLeft", left, "l"}, {"mouthSmileRight", right, "r"}, {"cheekDrain", drain, "d"}}, options);
}

Map evaluate(const Rig& rig, const std::map<std::string, double>& raw) {
  return perfuse::rig::haemoglobin(rig, perfuse::rig::blend_weights(raw, false, rig.blending));
}

double max_difference(const Map& a, const Map& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.pixel_count(); ++i)
    worst = std::max(worst, std::abs(double(a.data()[i]) - b.data()[i]));
  return worst;
}

TEST(RigBlending, AdditiveWeightsKeepTheKeysAndTheNeutralTakesTheRest) {
  const Weights a = perfuse::rig::blend_weights({{"x", 0.7}, {"y", 0.8}}, false, Blending::kAdditive);
  EXPECT_DOUBLE_EQ(a.neutral, 1.0 - 0.7 - 0.8);
  EXPECT_DOUBLE_EQ(a.expressions.at("x"), 0.7);
  EXPECT_DOUBLE_EQ(a.expressions.at("y"), 0.8);
  const Weights n = perfuse::rig::blend_weights({{"x", 0.7}, {"y", 0.8}});
  EXPECT_DOUBLE_EQ(n.neutral, 0.0);
  EXPECT_DOUBLE_EQ(n.expressions.at("x"), 0.7 / 1.5);
  // Σ ≤ 1: the same weights either way.
  const Weights a2 = perfuse::rig::blend_weights({{"x", 0.25}, {"y", 0.5}}, false, Blending::kAdditive);
  const Weights n2 = perfuse::rig::blend_weights({{"x", 0.25}, {"y", 0.5}});
  EXPECT_DOUBLE_EQ(a2.neutral, n2.neutral);
  EXPECT_DOUBLE_EQ(a2.expressions.at("y"), n2.expressions.at("y"));
  // The same rules for bad weights.
  expect_error(
      [] {
        perfuse::rig::blend_weights({{"x", -0.5}}, false, Blending::kAdditive);
      },
      "expected >= 0");
  EXPECT_DOUBLE_EQ(perfuse::rig::blend_weights({{"x", -0.5}}, true, Blending::kAdditive).neutral, 1.0);
}

TEST(RigBlending, AdditiveEqualsTheSumOfEachKeysChange) {
  for (const int factor : {1, 4}) {
    const Rig rig = make_rig(Blending::kAdditive, factor);
    const Map neutral = evaluate(rig, {});
    const Map left = evaluate(rig, {{"mouthSmileLeft", 1.0}});
    const Map right = evaluate(rig, {{"mouthSmileRight", 1.0}});
    const Map drain = evaluate(rig, {{"cheekDrain", 1.0}});
    struct Case {
      double l, r, d;
    };
    // Both smiles at 1 (Σ = 2: normalised would halve each), a partial mix, and enough drain that the
    // closed form goes below 0 (clamped).
    for (const Case c : {Case{1, 1, 0}, Case{0.6, 0.9, 0.3}, Case{0, 0, 2.5}, Case{1, 0, 2.2}}) {
      const Map got = evaluate(rig, {{"mouthSmileLeft", c.l}, {"mouthSmileRight", c.r}, {"cheekDrain", c.d}});
      int clamped = 0;
      double worst = 0;
      for (std::size_t i = 0; i < got.pixel_count(); ++i) {
        const double n = neutral.data()[i];
        const double closed =
            n + c.l * (left.data()[i] - n) + c.r * (right.data()[i] - n) + c.d * (drain.data()[i] - n);
        clamped += closed < 0;
        worst = std::max(worst, std::abs(got.data()[i] - std::max(0.0, closed)));
      }
      EXPECT_LT(worst, 2e-7) << "factor " << factor << " case " << c.l << "," << c.r << "," << c.d;
      if (c.d > 2) EXPECT_GT(clamped, 0) << "the case meant to go below 0 did not";
    }
    // Both smiles at 1: each half keeps its whole change (normalised gives half of it).
    const Map both = evaluate(rig, {{"mouthSmileLeft", 1.0}, {"mouthSmileRight", 1.0}});
    const Rig normalised = make_rig(Blending::kNormalised, factor);
    const Map halved = evaluate(normalised, {{"mouthSmileLeft", 1.0}, {"mouthSmileRight", 1.0}});
    const int x = kW / 4, y = kH / 2;
    const double change = both.at(x, y, 0) - neutral.at(x, y, 0);
    EXPECT_NEAR(change, left.at(x, y, 0) - neutral.at(x, y, 0), 2e-7);
    EXPECT_NEAR(halved.at(x, y, 0) - neutral.at(x, y, 0),
                0.5 * (left.at(x, y, 0) + right.at(x, y, 0)) - neutral.at(x, y, 0), 2e-7);
  }
}

TEST(RigBlending, BothModesAgreeBitForBitUpToASumOfOne) {
  const Rig additive = make_rig(Blending::kAdditive), normalised = make_rig(Blending::kNormalised);
  for (const auto& raw : std::vector<std::map<std::string, double>>{
           {}, {{"mouthSmileLeft", 0.4}, {"cheekDrain", 0.6}}, {{"mouthSmileRight", 0.3}}}) {
    const Map a = evaluate(additive, raw), n = evaluate(normalised, raw);
    for (std::size_t i = 0; i < a.pixel_count(); ++i)
      ASSERT_EQ(a.data()[i], n.data()[i]);
  }
}

TEST(RigBlending, TheGraphEqualsTheFastEvaluator) {
  for (const int factor : {1, 3, 4}) {
    Rig rig = make_rig(Blending::kAdditive, factor);
    Map gain(kW, kH, {"gain"}, 1.3f);
    rig.states.push_back(perfuse::rig::state_from_map(rig, {"exercise", gain, "exercise.exr"}));
    const auto graph = perfuse::rig::rig_graph(rig);
    for (const auto& op : graph.ops)
      EXPECT_NE(op.kind, perfuse::rig::GraphOpKind::kDivide) << "an additive graph divides by nothing";
    for (const auto& raw : std::vector<std::map<std::string, double>>{
             {{"mouthSmileLeft", 1.0}, {"mouthSmileRight", 1.0}},
             {{"mouthSmileLeft", 1.0}, {"cheekDrain", 2.2}, {"exercise", 0.5}},
             {{"mouthSmileRight", -0.4}, {"cheekDrain", 0.3}}}) {
      std::map<std::string, double> expressions, states;
      for (const auto& [name, v] : raw)
        (rig.find_state(name) >= 0 ? states : expressions)[name] = v;
      Weights w = perfuse::rig::blend_weights(expressions, true, rig.blending);
      w.states = states;
      const Map expected = perfuse::rig::haemoglobin(rig, w);
      const Map graphed = perfuse::rig::interpret_graph(graph, rig, raw);
      EXPECT_LT(max_difference(graphed, expected), 2e-7) << "factor " << factor;
    }
  }
}

TEST(RigBlending, RoundTripAndErrors) {
  perfuse::testing::ScratchFolder folder;
  perfuse::rig::write_rig(make_rig(Blending::kNormalised), folder / "n.perfuse");
  perfuse::rig::write_rig(make_rig(Blending::kAdditive), folder / "a.perfuse");
  const auto text = [&](const fs::path& path) {
    std::stringstream s;
    s << std::ifstream(path).rdbuf();
    return s.str();
  };
  EXPECT_EQ(text(folder / "n.perfuse" / "rig.json").find("\"blending\""), std::string::npos);  // as before
  EXPECT_NE(text(folder / "a.perfuse" / "rig.json").find("\"blending\": \"additive\""), std::string::npos);
  EXPECT_EQ(perfuse::rig::read_rig(folder / "n.perfuse").blending, Blending::kNormalised);
  EXPECT_EQ(perfuse::rig::read_rig(folder / "a.perfuse").blending, Blending::kAdditive);

  std::string json = text(folder / "a.perfuse" / "rig.json");
  json.replace(json.find("\"additive\""), 10, "\"summed\"");
  std::ofstream(folder / "a.perfuse" / "rig.json") << json;
  expect_error([&] { perfuse::rig::read_rig(folder / "a.perfuse"); },
               "rig.blending is \"summed\", expected \"normalised\" or \"additive\"");
  expect_error([&] { perfuse::rig::read_rig(folder / "a.perfuse"); }, "rig.json");
}

}  // namespace
