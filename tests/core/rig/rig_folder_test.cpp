#include "perfuse/rig/rig_folder.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "../expect_error.h"
#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::rig::Rig;

namespace {

using perfuse::testing::expect_error;

Rig small_rig() {
  std::mt19937 rng(4);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map neutral(40, 30, {"haemoglobin"}), joy(40, 30, {"haemoglobin"}), fear(40, 30, {"haemoglobin"});
  for (std::size_t i = 0; i < neutral.pixel_count(); ++i) {
    const float n = normal(rng);
    neutral.data()[i] = 0.05f + 0.005f * n;
    joy.data()[i] = 0.07f + 0.008f * n;
    fear.data()[i] = 0.04f + 0.004f * n;
  }
  perfuse::rig::RigBuildOptions options;
  options.radius = 4;
  options.downsample_factor = 4;
  options.subject = "test subject";
  return perfuse::rig::build_rig(neutral, Map(40, 30, {"melanin"}, 0.12f),
                                 {{"joy", joy, "j"}, {"fear", fear, "f"}}, options);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(RigFolder, RoundTripEvaluatesTheSame) {
  perfuse::testing::ScratchFolder folder;
  const Rig rig = small_rig();
  perfuse::rig::write_rig(rig, folder / "face.perfuse");
  EXPECT_EQ(folder.entries(), 1);  // the rig folder alone: no temporary left
  const Rig back = perfuse::rig::read_rig(folder / "face.perfuse");
  EXPECT_EQ(back.subject, "test subject");
  EXPECT_EQ(back.width, 40);
  ASSERT_EQ(back.expressions.size(), 2u);
  EXPECT_DOUBLE_EQ(back.expressions[1].gain, 0.81);  // fear's default gain
  const perfuse::rig::Weights w{0.2, {{"joy", 0.5}, {"fear", 0.3}}};
  const Map a = perfuse::rig::haemoglobin(rig, w), b = perfuse::rig::haemoglobin(back, w);
  for (std::size_t i = 0; i < a.pixel_count(); ++i)
    ASSERT_EQ(a.data()[i], b.data()[i]);
  // The packed expression file holds bias and scale, as an independent reader (OpenImageIO) sees it.
  const auto info = perfuse::image::read_file_info(folder / "face.perfuse" / "expression_joy.exr");
  EXPECT_EQ(info.width, 10);
  EXPECT_EQ(info.channel_names.size(), 2u);
  // Never overwritten unless asked; replaced when asked.
  EXPECT_THROW(perfuse::rig::write_rig(rig, folder / "face.perfuse"), perfuse::Error);
  perfuse::rig::write_rig(back, folder / "face.perfuse", true);
  EXPECT_EQ(folder.entries(), 1);
  EXPECT_NO_THROW(perfuse::rig::read_rig(folder / "face.perfuse"));
}

TEST(RigFolder, FileNamesMustStayInside) {
  EXPECT_TRUE(perfuse::rig::confined_file_name("h0.exr"));
  EXPECT_TRUE(perfuse::rig::confined_file_name("maps/h0.exr"));
  EXPECT_FALSE(perfuse::rig::confined_file_name("/etc/passwd"));
  EXPECT_FALSE(perfuse::rig::confined_file_name("../other.perfuse/h0.exr"));
  EXPECT_FALSE(perfuse::rig::confined_file_name("maps/../../h0.exr"));
  EXPECT_FALSE(perfuse::rig::confined_file_name(""));
  EXPECT_FALSE(perfuse::rig::confined_file_name("maps/"));
}

TEST(RigFolder, BadRigsNameTheFirstProblem) {
  perfuse::testing::ScratchFolder folder;
  const fs::path rig_path = folder / "face.perfuse";
  perfuse::rig::write_rig(small_rig(), rig_path);
  const std::string good = read_text(rig_path / "rig.json");
  // Replaces the first `from` after "maps" (rig.json's keys are sorted: "graph" comes before it).
  auto with = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const auto at =
        text.find(from, from.find("exr") != std::string::npos || from.find("channel") != std::string::npos
                            ? text.find("\"maps\"")
                            : 0);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    write_text(rig_path / "rig.json", text);
  };
  auto read = [&] { perfuse::rig::read_rig(rig_path); };

  write_text(rig_path / "rig.json", good.substr(0, good.size() / 2));  // truncated
  expect_error(read, "not valid JSON");
  write_text(rig_path / "rig.json", "\x01\x02garbage");  // corrupt
  expect_error(read, "not valid JSON");
  with("\"gain\": 0.81", "\"gain\": 1e999");  // a number no double holds (found by the fuzz target)
  expect_error(read, "not valid JSON");
  with("\"schema_version\": 1", "\"schema_version\": 99");
  expect_error(read, "newer");
  with("\"h0.exr\"", "\"../h0.exr\"");
  expect_error(read, "leaves the rig folder");
  with("\"h0.exr\"", "\"/tmp/h0.exr\"");
  expect_error(read, "leaves the rig folder");
  with("\"h0.exr\"", "\"missing.exr\"");
  expect_error(read, "missing.exr");
  with("\"channel\": \"h0\"", "\"channel\": \"R\"");
  expect_error(read, "no channel \"R\"");
  with("\"gain\": 0.81", "\"gain\": -1");
  expect_error(read, "gain");
  with("\"uv_resolution\": [\n    40,", "\"uv_resolution\": [\n    41,");
  expect_error(read, "41 x 30");  // the maps are 40 x 30
  with("\"name\": \"joy\"", "\"name\": \"fear\"");
  expect_error(read, "repeated");
  write_text(rig_path / "rig.json", good);
  fs::remove(rig_path / "expression_fear.exr");
  expect_error(read, "expression_fear.exr");
  expect_error([&] { perfuse::rig::read_rig(folder / "nothing.perfuse"); }, "nothing.perfuse");
}

TEST(RigFolder, AFailedWriteLeavesNothing) {
  perfuse::testing::ScratchFolder folder;
  Rig rig = small_rig();
  rig.h0 = Map();  // cannot be written: the write fails half way
  EXPECT_THROW(perfuse::rig::write_rig(rig, folder / "face.perfuse"), perfuse::Error);
  EXPECT_EQ(folder.entries(), 0);
  EXPECT_THROW(perfuse::rig::write_rig(small_rig(), folder / "no" / "such" / "face.perfuse"), perfuse::Error);
}

}  // namespace
