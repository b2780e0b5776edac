// Rig states (rig.h "States"): H' = H · max(0, 1 + Σ w_s (up(G_s) − 1)). Against closed forms (a
// constant gain scales H exactly; a region map gives each texel its own ratio, the bilinear upsampling
// of the stored map computed here by image::resample_bilinear), the graph interpreter against the fast
// evaluator, the folder round trip, old rigs without states, and the errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "../expect_error.h"
#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/rig/rig_graph.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::rig::Rig;
using perfuse::rig::Weights;

namespace {

using perfuse::testing::expect_error;

constexpr int kW = 48, kH = 40;

Rig make_rig(int factor = 4) {
  std::mt19937 rng(17);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map neutral(kW, kH, {"haemoglobin"}), joy(kW, kH, {"haemoglobin"}), anger(kW, kH, {"haemoglobin"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float n = normal(rng);
      neutral.at(x, y, 0) = 0.03f + 0.0004f * x + 0.004f * n;
      joy.at(x, y, 0) = 0.05f + 0.0003f * y + 0.006f * n;
      anger.at(x, y, 0) = 0.07f + 0.008f * n;
    }
  perfuse::rig::RigBuildOptions options;
  options.radius = 5;
  options.downsample_factor = factor;
  return perfuse::rig::build_rig(neutral, Map(kW, kH, {"melanin"}, 0.1f),
                                 {{"joy", joy, "j"}, {"anger", anger, "a"}}, options);
}

// A gain map: `inside` where x < split (the "region"), `outside` elsewhere.
Map region_gain(float inside, float outside, int split) {
  Map gain(kW, kH, {"gain"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      gain.at(x, y, 0) = x < split ? inside : outside;
  return gain;
}

void add_state(Rig& rig, const std::string& name, const Map& gain) {
  rig.states.push_back(perfuse::rig::state_from_map(rig, {name, gain, name + ".exr"}));
}

double max_relative_difference(const Map& a, const Map& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.pixel_count(); ++i)
    worst = std::max(
        worst, std::abs(double(a.data()[i]) - b.data()[i]) / std::max(1e-9, std::abs(double(b.data()[i]))));
  return worst;
}

const Weights kJoyAnger{0.2, {{"joy", 0.5}, {"anger", 0.3}}, {}};

TEST(RigStates, AConstantGainScalesTheHaemoglobinExactly) {
  Rig rig = make_rig();
  add_state(rig, "flush", Map(kW, kH, {"gain"}, 1.5f));
  EXPECT_EQ(rig.states[0].gain.width(), kW / 4);  // stored downsampled like bias and scale
  EXPECT_LT(rig.states[0].gain_error, 1e-7);      // a constant survives the downsampling
  const Map plain = perfuse::rig::haemoglobin(rig, kJoyAnger);
  for (const double w : {0.0, 0.6, 1.0}) {
    Weights with_state = kJoyAnger;
    with_state.states = {{"flush", w}};
    const Map h = perfuse::rig::haemoglobin(rig, with_state);
    const double factor = 1 + w * (1.5 - 1);  // the closed form: H · (1 + w (G − 1))
    for (std::size_t i = 0; i < h.pixel_count(); ++i)
      ASSERT_NEAR(h.data()[i], factor * plain.data()[i], 2e-7 * std::abs(plain.data()[i])) << "w " << w;
  }
}

TEST(RigStates, ARegionMapGivesEachTexelItsRatio) {
  Rig rig = make_rig();
  add_state(rig, "exercise", region_gain(1.8f, 1.1f, 24));  // the region: the left half
  const Map plain = perfuse::rig::haemoglobin(rig, kJoyAnger);
  Weights with_state = kJoyAnger;
  with_state.states = {{"exercise", 0.7}};
  const Map h = perfuse::rig::haemoglobin(rig, with_state);
  // Far from the border (2 low texels), the painted gains exactly; everywhere, the upsampled stored map.
  const Map up = perfuse::image::resample_bilinear(rig.states[0].gain, kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double ratio = h.at(x, y, 0) / plain.at(x, y, 0);
      ASSERT_NEAR(ratio, 1 + 0.7 * (up.at(x, y, 0) - 1), 1e-6) << x << ", " << y;
      if (x < 24 - 8) ASSERT_NEAR(ratio, 1 + 0.7 * 0.8, 1e-6) << x;
      if (x >= 24 + 8) ASSERT_NEAR(ratio, 1 + 0.7 * 0.1, 1e-6) << x;
    }
  // A region of interest is the same texels as the whole map.
  Map part = h;
  std::fill(part.data(), part.data() + part.pixel_count(), -1.0f);
  perfuse::rig::haemoglobin(part, rig, with_state, perfuse::image::Roi{5, 31, 3, 29});
  for (int y = 3; y < 29; ++y)
    for (int x = 5; x < 31; ++x)
      ASSERT_FLOAT_EQ(part.at(x, y, 0), h.at(x, y, 0));
  EXPECT_EQ(part.at(0, 0, 0), -1.0f);
}

TEST(RigStates, TheFactorIsClampedAtZero) {
  Rig rig = make_rig();
  add_state(rig, "pale", Map(kW, kH, {"gain"}, 0.0f));
  add_state(rig, "paler", Map(kW, kH, {"gain"}, 0.2f));
  Weights w = kJoyAnger;
  w.states = {{"pale", 1.0}, {"paler", 1.0}};  // 1 + (0 − 1) + (0.2 − 1) = −0.8 → 0
  const Map h = perfuse::rig::haemoglobin(rig, w);
  for (std::size_t i = 0; i < h.pixel_count(); ++i)
    ASSERT_EQ(h.data()[i], 0.0f);
}

TEST(RigStates, TheGraphEqualsTheFastEvaluator) {
  for (const int factor : {1, 3, 4}) {
    Rig rig = make_rig(factor);
    add_state(rig, "exercise", region_gain(1.6f, 1.2f, 20));
    add_state(rig, "alcohol", region_gain(1.0f, 1.4f, 30));
    const auto graph = perfuse::rig::rig_graph(rig);
    int state_inputs = 0;
    for (const auto& op : graph.ops)
      state_inputs += op.kind == perfuse::rig::GraphOpKind::kStateInput;
    EXPECT_EQ(state_inputs, 2);
    const std::vector<std::map<std::string, double>> cases = {
        {{"joy", 0.3}, {"exercise", 0.8}},
        {{"joy", 1.0}, {"anger", 0.7}, {"exercise", 0.25}, {"alcohol", 1.0}},
        {{"alcohol", 0.5}},
        {}};
    for (const auto& raw : cases) {
      std::map<std::string, double> expressions, states;
      for (const auto& [name, v] : raw)
        (rig.find_state(name) >= 0 ? states : expressions)[name] = v;
      Weights w = perfuse::rig::blend_weights(expressions, true);
      w.states = states;
      const Map expected = perfuse::rig::haemoglobin(rig, w);
      const Map graphed = perfuse::rig::interpret_graph(graph, rig, raw);
      EXPECT_LT(max_relative_difference(graphed, expected), 2e-6) << "factor " << factor;
    }
    // The graph clamps a host's raw intensity to 0 … 1, as the evaluator's range is.
    Weights one = perfuse::rig::blend_weights({{"joy", 0.5}}, true);
    one.states = {{"exercise", 1.0}};
    EXPECT_LT(
        max_relative_difference(perfuse::rig::interpret_graph(graph, rig, {{"joy", 0.5}, {"exercise", 1.7}}),
                                perfuse::rig::haemoglobin(rig, one)),
        2e-6);
  }
}

TEST(RigStates, RoundTripAndOldRigsWithoutStates) {
  perfuse::testing::ScratchFolder folder;
  Rig rig = make_rig();
  const auto graph_without = perfuse::rig::rig_graph(rig);
  for (const auto& op : graph_without.ops)  // a rig without states: no state ops, the graph as before
    ASSERT_NE(op.kind, perfuse::rig::GraphOpKind::kStateInput);
  perfuse::rig::write_rig(rig, folder / "old.perfuse");
  {
    std::ifstream in(folder / "old.perfuse" / "rig.json");
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(text.str().find("\"states\""), std::string::npos);  // the file an older Perfuse wrote
  }
  EXPECT_TRUE(perfuse::rig::read_rig(folder / "old.perfuse").states.empty());

  add_state(rig, "exercise", region_gain(1.6f, 1.2f, 20));
  perfuse::rig::write_rig(rig, folder / "new.perfuse");
  const Rig back = perfuse::rig::read_rig(folder / "new.perfuse");
  ASSERT_EQ(back.states.size(), 1u);
  EXPECT_EQ(back.states[0].name, "exercise");
  EXPECT_EQ(back.states[0].gain_file.file, "state_exercise.exr");
  EXPECT_DOUBLE_EQ(back.states[0].gain_error, rig.states[0].gain_error);
  Weights w = kJoyAnger;
  w.states = {{"exercise", 0.9}};
  const Map a = perfuse::rig::haemoglobin(rig, w), b = perfuse::rig::haemoglobin(back, w);
  for (std::size_t i = 0; i < a.pixel_count(); ++i)
    ASSERT_EQ(a.data()[i], b.data()[i]);
  std::stringstream written;
  written << std::ifstream(folder / "new.perfuse" / "rig.json").rdbuf();
  EXPECT_EQ(perfuse::rig::rig_json(back), written.str());  // what was read writes back the same text
}

TEST(RigStates, ErrorsNameTheStateAndTheFile) {
  Rig rig = make_rig();
  add_state(rig, "exercise", Map(kW, kH, {"gain"}, 1.3f));
  Weights w = kJoyAnger;
  w.states = {{"exercize", 0.5}};
  expect_error([&] { perfuse::rig::haemoglobin(rig, w); }, "no state \"exercize\"; did you mean exercise?");
  w.states = {{"exercise", 1.5}};
  expect_error([&] { perfuse::rig::haemoglobin(rig, w); },
               "intensity of state \"exercise\" is 1.5, expected 0 … 1");
  expect_error([&] { add_state(rig, "joy", Map(kW, kH, {"gain"}, 1.0f)); }, "already has");
  expect_error([&] { add_state(rig, "cold", region_gain(-0.5f, 1.0f, 3)); }, "expected >= 0");
  expect_error([&] { add_state(rig, "small", Map(kW / 2, kH, {"gain"}, 1.0f)); }, "24 x 40 x 1");

  perfuse::testing::ScratchFolder folder;
  const fs::path path = folder / "face.perfuse";
  perfuse::rig::write_rig(rig, path);
  std::stringstream text;
  text << std::ifstream(path / "rig.json").rdbuf();
  const std::string good = text.str();
  auto with = [&](const std::string& from, const std::string& to) {
    std::string changed = good;
    const auto at = changed.find(from, changed.find("\"states\""));
    ASSERT_NE(at, std::string::npos) << from;
    changed.replace(at, from.size(), to);
    std::ofstream(path / "rig.json") << changed;
  };
  with("\"name\": \"exercise\"", "\"name\": \"anger\"");
  expect_error([&] { perfuse::rig::read_rig(path); }, "rig.states[0].name \"anger\" is repeated");
  with("\"state_exercise.exr\"", "\"../state.exr\"");
  expect_error([&] { perfuse::rig::read_rig(path); }, "leaves the rig folder");
  with("\"channel\": \"gain\"", "\"channel\": \"G\"");
  expect_error([&] { perfuse::rig::read_rig(path); }, "state_exercise.exr: no channel \"G\"");
  // A negative gain written by another tool is refused on reading, naming the file and the texel.
  std::ofstream(path / "rig.json") << good;
  Map bad = rig.states[0].gain;
  bad.at(3, 2, 0) = -0.25f;
  perfuse::image::write_map(bad, path / "state_exercise.exr");
  expect_error([&] { perfuse::rig::read_rig(path); },
               "state_exercise.exr: channel \"gain\" is -0.25 at pixel 3, 2");
}

}  // namespace
