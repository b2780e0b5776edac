// The sequence layer: every frame-token spelling against the path written out by hand, every refused
// spelling named; the output policy on real files (refuse, overwrite, skip, the interrupted frame);
// per-frame failures counted, listed and turned into the exit code.
#include "perfuse/base/sequence.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "perfuse/base/error.h"
#include "scratch_folder.h"

namespace fs = std::filesystem;

namespace perfuse {
namespace {

// The message of the Error `call` throws (failing the test when it throws none or another code).
template <typename Call>
std::string error_of(Call call, ErrorCode code = ErrorCode::kInvalidArgument) {
  try {
    call();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return {};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(FramePattern, EachSpellingHasItsOneMeaning) {
  const auto path = [](const char* pattern, int frame) { return parse_frame_pattern(pattern).path(frame); };
  // printf
  EXPECT_EQ(path("H.%04d.exr", 7), "H.0007.exr");
  EXPECT_EQ(path("H.%04d.exr", 1234), "H.1234.exr");
  EXPECT_EQ(path("H.%04d.exr", 12345), "H.12345.exr");  // never truncated
  EXPECT_EQ(path("H.%d.exr", 7), "H.7.exr");
  EXPECT_EQ(path("H.%d.exr", 1001), "H.1001.exr");
  EXPECT_EQ(path("H.%01d.exr", 7), "H.7.exr");
  EXPECT_EQ(path("H.%09d.exr", 7), "H.000000007.exr");
  // hashes: one per digit
  EXPECT_EQ(path("photo.####.tif", 7), "photo.0007.tif");
  EXPECT_EQ(path("photo.##.tif", 123), "photo.123.tif");
  EXPECT_EQ(path("photo.#.tif", 42), "photo.42.tif");
  EXPECT_EQ(path("mesh_######.obj", 150), "mesh_000150.obj");
  // Houdini
  EXPECT_EQ(path("geo.$F4.bgeo", 7), "geo.0007.bgeo");
  EXPECT_EQ(path("geo.$F.bgeo", 7), "geo.7.bgeo");
  EXPECT_EQ(path("$F3_H.exr", 5), "005_H.exr");
  // The same frame through each spelling of 4 digits gives one file.
  for (const char* p : {"a/%04d.exr", "a/####.exr", "a/$F4.exr"})
    EXPECT_EQ(path(p, 42), "a/0042.exr") << p;
  // Negative frames keep the sign in front of the zeros, as printf.
  EXPECT_EQ(path("H.%04d.exr", -7), "H.-007.exr");
  EXPECT_EQ(path("H.%d.exr", -7), "H.-7.exr");
  // %% is a literal %, in a path with a token.
  EXPECT_EQ(path("100%%/H.%04d.exr", 3), "100%/H.0003.exr");
  // A token in a folder name; several tokens are the same frame, each with its own padding.
  EXPECT_EQ(path("shot_####/H.exr", 12), "shot_0012/H.exr");
  EXPECT_EQ(path("f##/m#.ply", 12), "f12/m12.ply");
  EXPECT_EQ(path("sh_####/H.%d.$F3.exr", 7), "sh_0007/H.7.007.exr");
  EXPECT_EQ(parse_frame_pattern("sh_####/H.%04d.exr").tokens.size(), 2u);
}

TEST(FramePattern, TellsItsTokenAndStyle) {
  const FramePattern printf_pattern = parse_frame_pattern("H.%04d.exr");
  EXPECT_EQ(printf_pattern.style(), FramePattern::Style::kPrintf);
  EXPECT_EQ(printf_pattern.token(), "%04d");
  EXPECT_EQ(printf_pattern.literals, (std::vector<std::string>{"H.", ".exr"}));
  EXPECT_EQ(printf_pattern.digits(), 4);
  EXPECT_EQ(parse_frame_pattern("a/$F2.exr").style(), FramePattern::Style::kHoudini);
  EXPECT_EQ(parse_frame_pattern("a/##.exr").style(), FramePattern::Style::kHashes);
  EXPECT_EQ(parse_frame_pattern("a.exr").style(), FramePattern::Style::kNone);
  EXPECT_EQ(parse_frame_pattern("x.###.y").token(), "###");
  EXPECT_EQ(parse_frame_pattern("x.#.y").token(), "#");
  EXPECT_EQ(parse_frame_pattern("x.$F2.y").token(), "$F2");
  EXPECT_EQ(parse_frame_pattern("x.$F.y").token(), "$F");
  EXPECT_EQ(parse_frame_pattern("x.%d.y").token(), "%d");
}

TEST(FramePattern, APathWithoutATokenIsOneFileAsWritten) {
  const FramePattern single = parse_frame_pattern("maps/H.exr");
  EXPECT_FALSE(single.has_frame());
  EXPECT_EQ(single.path(7), "maps/H.exr");
  EXPECT_EQ(single.token(), "");
  // Not tokens: a % that starts none, $F followed by a letter (another variable), %% alone.
  EXPECT_FALSE(has_frame_token("100%.exr"));
  EXPECT_FALSE(has_frame_token("$FOO/H.exr"));
  EXPECT_FALSE(has_frame_token("$F_x/H.exr"));
  EXPECT_FALSE(has_frame_token("50%%.exr"));
  EXPECT_EQ(parse_frame_pattern("50%%.exr").path(1), "50%%.exr");
  EXPECT_FALSE(has_frame_token("%s.exr"));
  EXPECT_TRUE(has_frame_token("H.%04d.exr"));
  EXPECT_TRUE(has_frame_token("H.#.exr"));
  EXPECT_TRUE(has_frame_token("H.$F.exr"));
}

TEST(FramePattern, RefusesAmbiguousSpellingsNamingTheOption) {
  // %4d pads with spaces in printf: refused, pointing at %04d.
  std::string message = error_of([] { parse_frame_pattern("H.%4d.exr", "--out"); });
  EXPECT_TRUE(contains(message, "--out \"H.%4d.exr\"")) << message;
  EXPECT_TRUE(contains(message, "%0Nd")) << message;
  EXPECT_TRUE(contains(error_of([] { parse_frame_pattern("H.%00d.exr"); }), "%00d"));
  EXPECT_TRUE(contains(error_of([] { parse_frame_pattern("H.%010d.exr"); }), "%010d"));
  // $F with more than one digit or a zero.
  EXPECT_TRUE(contains(error_of([] { parse_frame_pattern("a.$F12.exr"); }), "$F12"));
  EXPECT_TRUE(contains(error_of([] { parse_frame_pattern("a.$F0.exr"); }), "$F0"));
  EXPECT_FALSE(has_frame_token("a.%4d"));
}

TEST(FramePattern, PaddedFrame) {
  EXPECT_EQ(padded_frame(7, 4), "0007");
  EXPECT_EQ(padded_frame(7, 0), "7");
  EXPECT_EQ(padded_frame(-12, 4), "-012");
  EXPECT_EQ(padded_frame(123456, 4), "123456");
}

class OutputPolicyTest : public ::testing::Test {
 protected:
  fs::path file(const std::string& name, const std::string& text = "old") {
    const fs::path path = folder_ / name;
    std::ofstream(path) << text;
    return path;
  }
  static std::string contents(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  perfuse::testing::ScratchFolder scratch_;
  const fs::path folder_ = scratch_.path();
};

TEST_F(OutputPolicyTest, FlagsMakeThePolicy) {
  EXPECT_EQ(OutputPolicy::from_flags(false, false).existing, ExistingOutput::kRefuse);
  EXPECT_EQ(OutputPolicy::from_flags(true, false).existing, ExistingOutput::kOverwrite);
  EXPECT_EQ(OutputPolicy::from_flags(false, true).existing, ExistingOutput::kSkip);
  EXPECT_FALSE(OutputPolicy::from_flags(false, false).offers_skip);
  EXPECT_TRUE(OutputPolicy::from_flags(false, false, true).offers_skip);
  EXPECT_TRUE(contains(error_of([] { OutputPolicy::from_flags(true, true); }),
                       "--overwrite and --skip-existing exclude each other"));
}

TEST_F(OutputPolicyTest, RefusesAnExistingOutputNamingItAndOverwrite) {
  const fs::path existing = file("albedo.exr");
  const fs::path absent = folder_ / "lut.exr";
  const std::string message = error_of(
      [&] {
        check_outputs({absent, existing}, OutputPolicy{});
      },
      ErrorCode::kFileWrite);
  EXPECT_EQ(message, existing.string() + " already exists: pass --overwrite to replace it");
  EXPECT_EQ(contents(existing), "old");
  // A batch verb names --skip-existing too; further existing outputs are counted.
  const fs::path second = file("b.exr"), third = file("c.exr");
  OutputPolicy batch;
  batch.offers_skip = true;
  EXPECT_EQ(error_of(
                [&] {
                  check_outputs({existing, second, third}, batch);
                },
                ErrorCode::kFileWrite),
            existing.string() +
                " already exists (and 2 more outputs of this run): pass --overwrite to replace it or "
                "--skip-existing to keep it");
  // A host names its own ways out (perfuse.host.bake_sequence's existing="overwrite" / "skip").
  batch.overwrite_flag = "existing=\"overwrite\"";
  batch.skip_flag = "existing=\"skip\"";
  EXPECT_EQ(error_of([&] { check_outputs({existing}, batch); }, ErrorCode::kFileWrite),
            existing.string() +
                " already exists: pass existing=\"overwrite\" to replace it or existing=\"skip\" to keep it");
  // A folder is an output too (a rig).
  fs::create_directory(folder_ / "face.perfuse");
  EXPECT_TRUE(contains(
      error_of([&] { check_output(folder_ / "face.perfuse", OutputPolicy{}); }, ErrorCode::kFileWrite),
      "face.perfuse already exists"));
}

TEST_F(OutputPolicyTest, OverwriteAndAbsentOutputsPassButAMissingFolderDoesNot) {
  const fs::path existing = file("albedo.exr");
  EXPECT_NO_THROW(check_outputs({existing}, OutputPolicy::from_flags(true)));
  EXPECT_NO_THROW(check_outputs({folder_ / "new.exr"}, OutputPolicy{}));
  EXPECT_NO_THROW(check_outputs({}, OutputPolicy{}));
  const std::string message =
      error_of([&] { check_output(folder_ / "missing" / "x.exr", OutputPolicy::from_flags(true)); },
               ErrorCode::kFileWrite);
  EXPECT_TRUE(contains(message, "folder " + (folder_ / "missing").string() + " does not exist")) << message;
  file("plain");
  EXPECT_TRUE(contains(
      error_of([&] { check_output(folder_ / "plain" / "x.exr", OutputPolicy{}); }, ErrorCode::kFileWrite),
      "is not a folder"));
}

TEST_F(OutputPolicyTest, PlansFramesUnderEachPolicy) {
  // Frame 1: both outputs there; frame 2: one of two (interrupted); frame 3: none.
  const std::vector<FrameOutputs> frames = {{1, {file("m.0001.exr"), file("h.0001.exr")}},
                                            {2, {file("m.0002.exr"), folder_ / "h.0002.exr"}},
                                            {3, {folder_ / "m.0003.exr", folder_ / "h.0003.exr"}}};
  const std::string refused = error_of(
      [&] { plan_frames(frames, OutputPolicy::from_flags(false, false, true)); }, ErrorCode::kFileWrite);
  EXPECT_EQ(refused,
            (folder_ / "m.0001.exr").string() +
                " already exists (and 2 more outputs of this run): pass --overwrite to replace it or "
                "--skip-existing to keep it");
  EXPECT_EQ(plan_frames(frames, OutputPolicy::from_flags(true)),
            (std::vector<FrameAction>{FrameAction::kWrite, FrameAction::kWrite, FrameAction::kWrite}));
  EXPECT_EQ(plan_frames(frames, OutputPolicy::from_flags(false, true)),
            (std::vector<FrameAction>{FrameAction::kSkip, FrameAction::kWrite, FrameAction::kWrite}));
  // Nothing exists: every frame is written under the default policy.
  EXPECT_EQ(plan_frames({{9, {folder_ / "a.exr"}}}, OutputPolicy{}),
            (std::vector<FrameAction>{FrameAction::kWrite}));
  // A frame to write whose folder is missing fails before anything is written; a skipped one does not.
  EXPECT_TRUE(contains(error_of(
                           [&] {
                             plan_frames({{4, {folder_ / "nope" / "a.exr"}}}, OutputPolicy{});
                           },
                           ErrorCode::kFileWrite),
                       "does not exist"));
}

TEST(SequenceReport, CountsListsAndGivesTheExitCode) {
  const std::vector<FrameOutputs> frames = {{10, {}}, {11, {}}, {12, {}}, {13, {}}};
  const std::vector<FrameAction> plan = {FrameAction::kWrite, FrameAction::kSkip, FrameAction::kWrite,
                                         FrameAction::kWrite};
  std::vector<std::size_t> ran;
  std::vector<std::string> seen;
  const SequenceReport report = run_frames(
      frames, plan,
      [&](std::size_t index) {
        ran.push_back(index);
        if (frames[index].frame == 12) throw Error(ErrorCode::kFileNotFound, "photo.0012.tif: no such photo");
      },
      [&](const FrameResult& result, std::size_t done, std::size_t total) {
        seen.push_back(std::to_string(result.frame) + " " + frame_status_name(result.status) + " " +
                       std::to_string(done) + "/" + std::to_string(total));
      });
  EXPECT_EQ(ran, (std::vector<std::size_t>{0, 2, 3})) << "the frame after a failure still runs";
  EXPECT_EQ(seen, (std::vector<std::string>{"10 written 1/4", "11 skipped 2/4", "12 failed 3/4",
                                            "13 written 4/4"}));
  EXPECT_EQ(report.count(FrameStatus::kWritten), 2u);
  EXPECT_EQ(report.count(FrameStatus::kSkipped), 1u);
  EXPECT_EQ(report.count(FrameStatus::kFailed), 1u);
  EXPECT_EQ(report.exit_code(), 1);
  EXPECT_EQ(report.summary(), "2 written, 1 skipped, 1 failed");
  ASSERT_EQ(report.failures().size(), 1u);
  EXPECT_EQ(report.failures()[0].frame, 12);
  EXPECT_EQ(report.failures()[0].message, "photo.0012.tif: no such photo");
  EXPECT_EQ(error_of([&] { report.throw_if_failed(); }, ErrorCode::kFileNotFound),
            "1 of 4 frames failed: frame 12: photo.0012.tif: no such photo");
}

TEST(SequenceReport, AllWellIsExitZeroAndLongFailureListsAreCut) {
  SequenceReport fine;
  fine.add({1, FrameStatus::kWritten});
  fine.add({2, FrameStatus::kSkipped});
  EXPECT_EQ(fine.exit_code(), 0);
  EXPECT_EQ(fine.summary(), "1 written, 1 skipped");
  EXPECT_NO_THROW(fine.throw_if_failed());

  SequenceReport bad;
  for (int f = 1; f <= 8; ++f)
    bad.add({f, FrameStatus::kFailed, "broken"});
  const std::string message = error_of([&] { bad.throw_if_failed(); });
  EXPECT_EQ(
      message,
      "8 of 8 frames failed: frame 1: broken; frame 2: broken; frame 3: broken; frame 4: broken; frame 5: "
      "broken; … and 3 more");
}

TEST(SequenceReport, ABugIsNotAFrameFailure) {
  const std::vector<FrameOutputs> frames = {{1, {}}};
  EXPECT_THROW(run_frames(frames, {FrameAction::kWrite}, [](std::size_t) { throw std::logic_error("bug"); }),
               std::logic_error);
  EXPECT_THROW(run_frames(frames, {}, [](std::size_t) {}), Error);
}

}  // namespace
}  // namespace perfuse
