// rig::evaluate_sequence (perfuse/rig/evaluate_sequence.h) against the per-frame evaluation it runs:
// each frame's file holds exactly rig::haemoglobin of that frame's weights (the curve's keys interpolated
// by hand here), skip-existing keeps what is there and writes the rest, a frame that fails to write is
// listed while the others are written, and bad input fails before anything is written.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "../expect_error.h"
#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/evaluate_sequence.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/wheel_weights.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::rig::EvalSequenceOptions;
using perfuse::rig::Rig;
using perfuse::testing::expect_error;
using perfuse::testing::ScratchFolder;

namespace {

constexpr int kW = 40, kH = 32;

Rig make_rig() {
  std::mt19937 rng(5);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map neutral(kW, kH, {"haemoglobin"}), joy(kW, kH, {"haemoglobin"}), anger(kW, kH, {"haemoglobin"}),
      fear(kW, kH, {"haemoglobin"});
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float n = normal(rng);
      neutral.at(x, y, 0) = 0.03f + 0.0004f * x + 0.004f * n;
      joy.at(x, y, 0) = 0.05f + 0.0003f * y + 0.006f * n;
      anger.at(x, y, 0) = 0.07f + 0.008f * n;
      fear.at(x, y, 0) = 0.02f + 0.0002f * (x + y);
    }
  perfuse::rig::RigBuildOptions options;
  options.radius = 4;
  options.downsample_factor = 4;
  options.angles = {{"joy", 0.0}, {"anger", 120.0}, {"fear", 240.0}};
  return perfuse::rig::build_rig(neutral, Map(kW, kH, {"melanin"}, 0.1f),
                                 {{"joy", joy, "j"}, {"anger", anger, "a"}, {"fear", fear, "f"}}, options);
}

// Keys at frames 0 and 4: joy 0 → 1, anger 0.5 → 0.1 (linear between them).
fs::path write_curve(const ScratchFolder& folder) {
  const fs::path path = folder / "curve.csv";
  std::ofstream(path) << "frame,joy,anger\n0,0,0.5\n4,1,0.1\n";
  return path;
}

// The curve's weights at `frame`, interpolated here, through the per-frame evaluation.
Map expected_frame(const Rig& rig, int frame) {
  const double t = frame / 4.0;
  return perfuse::rig::haemoglobin(
      rig, perfuse::rig::blend_weights({{"joy", t}, {"anger", 0.5 + (0.1 - 0.5) * t}}, false, rig.blending));
}

// The file's pixels are `expected`'s, bit for bit.
void expect_same_pixels(const fs::path& path, const Map& expected) {
  const Map written = perfuse::image::read_map(path);
  ASSERT_EQ(written.width(), expected.width()) << path;
  ASSERT_EQ(written.height(), expected.height()) << path;
  ASSERT_EQ(written.channels(), 1) << path;
  EXPECT_EQ(written.channel_names(), expected.channel_names()) << path;
  EXPECT_EQ(std::memcmp(written.data(), expected.data(), sizeof(float) * expected.pixel_count()), 0) << path;
}

EvalSequenceOptions curve_options(const ScratchFolder& folder, std::vector<int> frames) {
  EvalSequenceOptions options;
  options.rig_name = "test.perfuse";
  options.curve = write_curve(folder).string();
  options.frames = std::move(frames);
  options.out = perfuse::parse_frame_pattern((folder / "H.%04d.exr").string(), "--out");
  return options;
}

TEST(EvaluateSequence, EachFrameIsThePerFrameEvaluationOfItsWeights) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  EvalSequenceOptions options = curve_options(folder, {});  // every frame from the first key to the last
  std::vector<int> seen;
  const auto result = perfuse::rig::evaluate_sequence(
      rig, options, [&](const perfuse::FrameResult& frame, std::size_t done, std::size_t total) {
        seen.push_back(frame.frame);
        EXPECT_EQ(total, 5u);
        EXPECT_EQ(done, seen.size());
      });
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(result.report.count(perfuse::FrameStatus::kWritten), 5u);
  ASSERT_EQ(result.frames.size(), 5u);
  for (int frame = 0; frame <= 4; ++frame) {
    EXPECT_EQ(result.frames[frame].outputs.front(), folder / fmt::format("H.{:04d}.exr", frame));
    expect_same_pixels(folder / fmt::format("H.{:04d}.exr", frame), expected_frame(rig, frame));
  }
  // Frame 2 is halfway: a different map from both keys.
  EXPECT_NE(perfuse::image::read_map(folder / "H.0002.exr").at(3, 3, 0),
            perfuse::image::read_map(folder / "H.0000.exr").at(3, 3, 0));
}

TEST(EvaluateSequence, AFrameListWritesOnlyThoseFrames) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  const auto result = perfuse::rig::evaluate_sequence(rig, curve_options(folder, {1, 3}));
  EXPECT_EQ(result.report.count(perfuse::FrameStatus::kWritten), 2u);
  expect_same_pixels(folder / "H.0001.exr", expected_frame(rig, 1));
  expect_same_pixels(folder / "H.0003.exr", expected_frame(rig, 3));
  EXPECT_FALSE(fs::exists(folder / "H.0000.exr"));
  EXPECT_FALSE(fs::exists(folder / "H.0002.exr"));
}

TEST(EvaluateSequence, SkipExistingKeepsWhatIsThereAndWritesTheRest) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  perfuse::rig::evaluate_sequence(rig, curve_options(folder, {0, 1, 2, 3}));
  // Frame 1 replaced by another map (a skipped frame must keep it), frame 2 removed (must come back).
  Map other(kW, kH, {"haemoglobin"}, 0.5f);
  perfuse::image::write_map(other, folder / "H.0001.exr");
  fs::remove(folder / "H.0002.exr");
  EvalSequenceOptions options = curve_options(folder, {0, 1, 2, 3});
  options.policy = perfuse::OutputPolicy::from_flags(false, true, true);
  const auto result = perfuse::rig::evaluate_sequence(rig, options);
  EXPECT_EQ(result.report.count(perfuse::FrameStatus::kWritten), 1u);
  EXPECT_EQ(result.report.count(perfuse::FrameStatus::kSkipped), 3u);
  EXPECT_EQ(result.report.frames()[2].status, perfuse::FrameStatus::kWritten);
  expect_same_pixels(folder / "H.0001.exr", other);
  expect_same_pixels(folder / "H.0002.exr", expected_frame(rig, 2));
  EXPECT_EQ(result.report.exit_code(), 0);
}

TEST(EvaluateSequence, AnExistingOutputIsRefusedBeforeAnythingIsWritten) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  perfuse::image::write_map(Map(kW, kH, {"haemoglobin"}, 0.5f), folder / "H.0003.exr");
  expect_error(
      [&] {
        perfuse::rig::evaluate_sequence(rig, curve_options(folder, {0, 1, 2, 3}));
      },
      "H.0003.exr already exists");
  EXPECT_FALSE(fs::exists(folder / "H.0000.exr"));
}

TEST(EvaluateSequence, AFrameThatFailsToWriteIsListedAndTheOthersAreWritten) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  EvalSequenceOptions options = curve_options(folder, {0, 1, 2, 3});
  // After frame 0, frame 2's output becomes a folder: its write fails, inside the batch.
  const auto result = perfuse::rig::evaluate_sequence(
      rig, options, [&](const perfuse::FrameResult& frame, std::size_t, std::size_t) {
        if (frame.frame == 0) fs::create_directory(folder / "H.0002.exr");
      });
  const auto failures = result.report.failures();
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_EQ(failures[0].frame, 2);
  EXPECT_NE(failures[0].message.find("H.0002.exr"), std::string::npos) << failures[0].message;
  EXPECT_EQ(result.report.exit_code(), 1);
  for (int frame : {0, 1, 3})
    expect_same_pixels(folder / fmt::format("H.{:04d}.exr", frame), expected_frame(rig, frame));
  expect_error([&] { result.report.throw_if_failed(); }, "1 of 4 frames failed: frame 2");
}

TEST(EvaluateSequence, OneFrameFromWeightsOrTheWheel) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  EvalSequenceOptions options;
  options.rig_name = "test.perfuse";
  options.weights = {{"joy", 0.3}, {"anger", 0.7}};
  options.out = perfuse::parse_frame_pattern((folder / "weights.exr").string(), "--out");
  perfuse::rig::evaluate_sequence(rig, options);
  expect_same_pixels(folder / "weights.exr",
                     perfuse::rig::haemoglobin(rig, perfuse::rig::blend_weights(options.weights)));

  options.wheel = perfuse::rig::WheelPosition{0.2, 0.4};
  options.out = perfuse::parse_frame_pattern((folder / "wheel.exr").string(), "--out");
  perfuse::rig::evaluate_sequence(rig, options);
  const auto wheel = perfuse::rig::wheel_weights({{"joy", 0.0}, {"anger", 120.0}, {"fear", 240.0}}, 0.2, 0.4);
  expect_same_pixels(folder / "wheel.exr", perfuse::rig::haemoglobin(rig, wheel));
}

TEST(EvaluateSequence, BadInputFailsBeforeAnythingIsWritten) {
  ScratchFolder folder;
  const Rig rig = make_rig();
  EvalSequenceOptions options = curve_options(folder, {0, 9});
  expect_error([&] { perfuse::rig::evaluate_sequence(rig, options); }, "curve.csv: frame 9:");
  options.frames = {0, 1};
  options.states = {{"exercise", 0.5}};
  expect_error([&] { perfuse::rig::evaluate_sequence(rig, options); },
               "--state: test.perfuse has no state \"exercise\"");
  options.states.clear();
  options.output = "albedo";
  expect_error([&] { perfuse::rig::evaluate_sequence(rig, options); }, "test.perfuse has no albedo LUT");
  options.output = "blood";
  expect_error([&] { perfuse::rig::evaluate_sequence(rig, options); }, "--output is \"blood\"");
  options.output = "haemoglobin";
  options.curve.clear();
  options.weights = {{"smile", 1.0}};
  options.out = perfuse::parse_frame_pattern((folder / "one.exr").string(), "--out");
  expect_error([&] { perfuse::rig::evaluate_sequence(rig, options); }, "no expression \"smile\"");
  EXPECT_EQ(folder.entries(), 1);  // the curve alone
}

}  // namespace
