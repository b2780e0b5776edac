// The C ABI's frame sequences (perfuse_frame_list, perfuse_frame_pattern, perfuse_frame_path,
// perfuse_padded_frame, perfuse_sequence_plan) against the C++ layer they wrap (perfuse/base/frame_list.h,
// perfuse/base/sequence.h) on many inputs, valid and not: the same frames, paths, plans, error codes and
// messages; and a few answers written out by hand, so that the two cannot agree on a wrong one.
#include <gtest/gtest.h>

#include <climits>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "perfuse.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/sequence.h"
#include "scratch_folder.h"

namespace fs = std::filesystem;

namespace {

// What the C++ layer answers: its value, or its error's code and message.
struct Expected {
  bool ok = true;
  PerfuseError code = PERFUSE_OK;
  std::string message;
};

template <typename Call>
Expected expected_of(Call call) {
  try {
    call();
    return {};
  } catch (const perfuse::Error& error) {
    return {false, static_cast<PerfuseError>(error.code()), error.what()};
  }
}

// The C call's status against the C++ layer's: the same code and the same last-error message.
void expect_same_status(PerfuseError status, const Expected& expected, const std::string& what) {
  EXPECT_EQ(status, expected.code) << what << ": " << perfuse_last_error_message();
  EXPECT_EQ(perfuse_last_error(), expected.code) << what;
  EXPECT_EQ(std::string(perfuse_last_error_message()), expected.message) << what;
}

std::vector<int> c_frame_list(const char* text, const char* option, bool negative, PerfuseError* status) {
  const int* frames = nullptr;
  int count = -1;
  *status = perfuse_frame_list(text, option, negative ? 1 : 0, &frames, &count);
  if (*status != PERFUSE_OK) {
    EXPECT_EQ(frames, nullptr);
    EXPECT_EQ(count, 0);
    return {};
  }
  return std::vector<int>(frames, frames + count);
}

void expect_frame_list_as_core(const std::string& text, bool negative, const char* option = nullptr) {
  perfuse::FrameListOptions options;
  options.option = option ? option : "--frames";
  options.allow_negative = negative;
  std::vector<int> core;
  const Expected expected = expected_of([&] { core = perfuse::parse_frame_list(text, options); });
  PerfuseError status;
  const std::vector<int> ours = c_frame_list(text.c_str(), option, negative, &status);
  const std::string what = "\"" + text + "\"" + (negative ? " (negative allowed)" : "");
  expect_same_status(status, expected, what);
  EXPECT_EQ(ours, core) << what;
}

TEST(CApiSequence, FrameListsAreTheCoresOnManyTexts) {
  const std::vector<std::string> texts = {
      "7", "0", "1-150", "1-150x2", "1-150:2", "1-10x3", "5-5", "1,3,5-9", "1-10,20,30-40x5", " 1 , 2 ,3 ",
      "3,3,1", "1001-1100", "2147483640-2147483647", "-5--1", "-10-10", "-7", "-3-3x2",
      // refused
      "", " ", "a", "1-", "-", "1-x2", "5-2", "1-10x0", "1-10x-1", "1-10x", "1,,2", "1,", ",1", "1 - 3",
      "1-3y2", "0x10", "99999999999", "1-99999999999", "0-20000000", "1.5", "1e3", "+3", "1-3x2x2"};
  for (const std::string& text : texts) {
    expect_frame_list_as_core(text, false);
    expect_frame_list_as_core(text, true);
  }
  expect_frame_list_as_core("5-2", false, "--range");  // the option is named as given
}

TEST(CApiSequence, FrameListsAreTheCoresOnRandomTexts) {
  std::mt19937 rng(24);
  std::uniform_int_distribution<int> frame(-20, 300), step(-1, 6), items(1, 4), kind(0, 3);
  for (int trial = 0; trial < 500; ++trial) {
    std::string text;
    for (int i = 0, n = items(rng); i < n; ++i) {
      if (i) text += kind(rng) == 0 ? " , " : ",";
      const int first = frame(rng), last = first + frame(rng) / 3;
      switch (kind(rng)) {
        case 0:
          text += std::to_string(first);
          break;
        case 1:
          text += std::to_string(first) + "-" + std::to_string(last);
          break;
        case 2:
          text += std::to_string(first) + "-" + std::to_string(last) + "x" + std::to_string(step(rng));
          break;
        default:
          text += std::to_string(first) + "-" + std::to_string(last) + ":" + std::to_string(step(rng));
      }
    }
    expect_frame_list_as_core(text, trial % 2 == 0);
  }
}

TEST(CApiSequence, FrameListsWrittenOutByHand) {
  PerfuseError status;
  EXPECT_EQ(c_frame_list("1-9x4,20", nullptr, false, &status), (std::vector<int>{1, 5, 9, 20}));
  EXPECT_EQ(c_frame_list("-2-1", nullptr, true, &status), (std::vector<int>{-2, -1, 0, 1}));
  EXPECT_TRUE(c_frame_list("3-1", "--frames", false, &status).empty());
  EXPECT_EQ(status, PERFUSE_ERROR_INVALID_ARGUMENT);
  const std::string message = perfuse_last_error_message();
  EXPECT_NE(message.find("--frames \"3-1\""), std::string::npos) << message;
  EXPECT_NE(message.find("empty range"), std::string::npos) << message;
}

const std::vector<std::string> kPatterns = {
    "H.%04d.exr", "H.%d.exr", "H.%01d.exr", "H.%09d.exr", "photo.####.tif", "photo.#.tif", "photo.##.tif",
    "geo.$F4.bgeo", "geo.$F.bgeo", "$F3_H.exr", "f####/mesh_####.obj", "f##/m#.ply", "a/%04d_$F2_###.exr",
    "100%%/H.%04d.exr", "50%%.exr", "plain.exr", "", "$FOO/H.exr", "$F_x.exr", "a%b.exr", "%", "x%", "%%",
    "$HIP/div.$F4.exr", "H.%04d", "#", "##########", "%03d%03d", "$F9$F1",
    // refused
    "H.%4d.exr", "H.%00d.exr", "H.%010d.exr", "H.%5d.exr", "geo.$F0.bgeo", "geo.$F12.bgeo", "a/%4d/####.exr"};

TEST(CApiSequence, FramePathsAreTheCoresForEveryPatternAndFrame) {
  const std::vector<int> frames = {0, 1, 7, 42, 1001, 12345, 1234567890, INT_MAX, -1, -7, -12345, INT_MIN};
  for (const std::string& pattern : kPatterns) {
    perfuse::FramePattern core;
    const Expected parsed = expected_of([&] { core = perfuse::parse_frame_pattern(pattern, "--out"); });
    int tokens = -1, digits = -1;
    expect_same_status(perfuse_frame_pattern(pattern.c_str(), "--out", &tokens, &digits), parsed, pattern);
    if (parsed.ok) {
      EXPECT_EQ(tokens, static_cast<int>(core.tokens.size())) << pattern;
      EXPECT_EQ(digits, core.digits()) << pattern;
    }
    for (const int frame : frames) {
      const char* path = nullptr;
      expect_same_status(perfuse_frame_path(pattern.c_str(), frame, "--out", &path), parsed, pattern);
      if (parsed.ok) {
        ASSERT_NE(path, nullptr) << pattern;
        EXPECT_EQ(std::string(path), core.path(frame)) << pattern << " at " << frame;
      } else {
        EXPECT_EQ(path, nullptr) << pattern;
      }
    }
  }
}

TEST(CApiSequence, FramePathsWrittenOutByHand) {
  const auto path = [](const char* pattern, int frame) {
    const char* out = nullptr;
    EXPECT_EQ(perfuse_frame_path(pattern, frame, nullptr, &out), PERFUSE_OK) << pattern;
    return std::string(out ? out : "");
  };
  for (const char* pattern : {"a/%04d.exr", "a/####.exr", "a/$F4.exr"})
    EXPECT_EQ(path(pattern, 42), "a/0042.exr") << pattern;
  EXPECT_EQ(path("f##/m#.ply", 7), "f07/m7.ply");
  EXPECT_EQ(path("100%%/H.%04d.exr", -7), "100%/H.-007.exr");
  EXPECT_EQ(path("50%%.exr", 3), "50%%.exr");  // no token: one file, as written
  int tokens = -1, digits = -1;
  EXPECT_EQ(perfuse_frame_pattern("f####/mesh_##.obj", nullptr, &tokens, &digits), PERFUSE_OK);
  EXPECT_EQ(tokens, 2);
  EXPECT_EQ(digits, 4);
  EXPECT_EQ(perfuse_frame_pattern("H.%04d.exr", nullptr, nullptr, nullptr), PERFUSE_OK);  // both optional
  const char* out = nullptr;
  EXPECT_EQ(perfuse_frame_path("H.%4d.exr", 1, nullptr, &out), PERFUSE_ERROR_INVALID_ARGUMENT);
  const std::string message = perfuse_last_error_message();
  EXPECT_EQ(message.rfind("path \"H.%4d.exr\": \"%4d\"", 0), 0u) << message;  // the default option name
  EXPECT_EQ(perfuse_frame_path(nullptr, 1, nullptr, &out), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(perfuse_frame_path("x", 1, nullptr, nullptr), PERFUSE_ERROR_INVALID_ARGUMENT);
}

TEST(CApiSequence, PaddedFramesAreTheCores) {
  for (const int frame : {0, 7, -7, 12345, INT_MAX, INT_MIN})
    for (int digits = 0; digits <= 9; ++digits) {
      const char* text = nullptr;
      ASSERT_EQ(perfuse_padded_frame(frame, digits, &text), PERFUSE_OK);
      EXPECT_EQ(std::string(text), perfuse::padded_frame(frame, digits)) << frame << ", " << digits;
    }
  const char* text = nullptr;
  ASSERT_EQ(perfuse_padded_frame(-7, 4, &text), PERFUSE_OK);
  EXPECT_STREQ(text, "-007");
  for (const int digits : {-1, 10}) {
    EXPECT_EQ(perfuse_padded_frame(1, digits, &text), PERFUSE_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(text, nullptr);
    EXPECT_NE(std::string(perfuse_last_error_message()).find("digits " + std::to_string(digits)),
              std::string::npos);
  }
}

// ---- the output plan ----

void touch(const fs::path& path) {
  std::ofstream(path) << "x";
}

struct Batch {
  std::vector<perfuse::FrameOutputs> frames;
  // The C arguments.
  std::vector<int> numbers, counts;
  std::vector<std::string> paths;
  std::vector<const char*> outputs;

  void add(int frame, std::vector<fs::path> files) {
    frames.push_back({frame, files});
    numbers.push_back(frame);
    counts.push_back(static_cast<int>(files.size()));
    for (const fs::path& file : files)
      paths.push_back(file.string());
  }
  PerfuseError plan(int existing, const char* overwrite, const char* skip, std::vector<int>* actions) {
    outputs.clear();
    for (const std::string& path : paths)
      outputs.push_back(path.c_str());
    actions->assign(frames.size(), -1);
    return perfuse_sequence_plan(numbers.data(), static_cast<int>(numbers.size()), counts.data(),
                                 outputs.data(), existing, overwrite, skip, actions->data());
  }
};

perfuse::OutputPolicy policy_of(PerfuseExistingOutput existing, const char* overwrite, const char* skip) {
  perfuse::OutputPolicy policy;
  policy.existing = existing == PERFUSE_EXISTING_REFUSE      ? perfuse::ExistingOutput::kRefuse
                    : existing == PERFUSE_EXISTING_OVERWRITE ? perfuse::ExistingOutput::kOverwrite
                                                             : perfuse::ExistingOutput::kSkip;
  if (overwrite) policy.overwrite_flag = overwrite;
  policy.offers_skip = skip != nullptr;
  if (skip) policy.skip_flag = skip;
  return policy;
}

TEST(CApiSequence, PlansAreTheCoresOnRealFiles) {
  const perfuse::testing::ScratchFolder scratch;
  fs::create_directories(scratch / "f0002");
  // Frames 1 (all outputs there), 2 (none), 3 (one of two: an interrupted frame), 4 (no outputs), 5 (into a
  // missing folder), 6 (one output, there).
  touch(scratch / "H.0001.exr");
  touch(scratch / "A.0001.exr");
  touch(scratch / "H.0003.exr");
  touch(scratch / "H.0006.exr");
  const std::vector<std::vector<std::vector<fs::path>>> batches = {
      {{scratch / "H.0001.exr", scratch / "A.0001.exr"}, {scratch / "f0002" / "H.exr"}},
      {{scratch / "H.0002.exr"}, {scratch / "H.0003.exr", scratch / "A.0003.exr"}, {}},
      {{scratch / "H.0001.exr", scratch / "A.0001.exr"},
       {scratch / "H.0003.exr", scratch / "A.0003.exr"},
       {scratch / "H.0006.exr"}},
      {{scratch / "H.0006.exr"}, {scratch / "none" / "H.0005.exr"}},
      {{scratch / "none" / "H.0005.exr"}},
      {},
  };
  const std::vector<std::pair<const char*, const char*>> hints = {
      {nullptr, nullptr}, {nullptr, "--skip-existing"}, {"existing=\"overwrite\"", "existing=\"skip\""}};
  int compared = 0;
  for (const auto& files : batches) {
    Batch batch;
    for (std::size_t f = 0; f < files.size(); ++f)
      batch.add(static_cast<int>(f) + 1, files[f]);
    for (const PerfuseExistingOutput existing :
         {PERFUSE_EXISTING_REFUSE, PERFUSE_EXISTING_OVERWRITE, PERFUSE_EXISTING_SKIP}) {
      for (const auto& hint : hints) {
        // Named copies, not structured bindings: a lambda may not capture those before clang 16 (the
        // sanitizer build's clang 14 refuses it).
        const char* const overwrite = hint.first;
        const char* const skip = hint.second;
        std::vector<perfuse::FrameAction> core;
        const Expected expected = expected_of(
            [&] { core = perfuse::plan_frames(batch.frames, policy_of(existing, overwrite, skip)); });
        std::vector<int> actions;
        const std::string what = std::to_string(compared) + ", existing " + std::to_string(existing);
        expect_same_status(batch.plan(existing, overwrite, skip, &actions), expected, what);
        if (expected.ok) {
          ASSERT_EQ(actions.size(), core.size());
          for (std::size_t f = 0; f < core.size(); ++f)
            EXPECT_EQ(actions[f],
                      core[f] == perfuse::FrameAction::kSkip ? PERFUSE_FRAME_SKIP : PERFUSE_FRAME_WRITE)
                << what << ", frame " << f + 1;
        }
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 54);
}

TEST(CApiSequence, PlansWrittenOutByHand) {
  const perfuse::testing::ScratchFolder scratch;
  touch(scratch / "H.0001.exr");
  touch(scratch / "A.0001.exr");
  touch(scratch / "H.0002.exr");
  Batch batch;
  batch.add(1, {scratch / "H.0001.exr", scratch / "A.0001.exr"});
  batch.add(2, {scratch / "H.0002.exr", scratch / "A.0002.exr"});
  batch.add(3, {scratch / "H.0003.exr", scratch / "A.0003.exr"});
  std::vector<int> actions;
  ASSERT_EQ(batch.plan(PERFUSE_EXISTING_SKIP, nullptr, nullptr, &actions), PERFUSE_OK);
  EXPECT_EQ(actions, (std::vector<int>{PERFUSE_FRAME_SKIP, PERFUSE_FRAME_WRITE, PERFUSE_FRAME_WRITE}));
  ASSERT_EQ(batch.plan(PERFUSE_EXISTING_OVERWRITE, nullptr, nullptr, &actions), PERFUSE_OK);
  EXPECT_EQ(actions, (std::vector<int>{PERFUSE_FRAME_WRITE, PERFUSE_FRAME_WRITE, PERFUSE_FRAME_WRITE}));
  EXPECT_EQ(batch.plan(PERFUSE_EXISTING_REFUSE, "existing=\"overwrite\"", "existing=\"skip\"", &actions),
            PERFUSE_ERROR_FILE_WRITE);
  EXPECT_EQ(
      std::string(perfuse_last_error_message()),
      (scratch / "H.0001.exr").string() +
          " already exists (and 2 more outputs of this run): pass existing=\"overwrite\" to replace it or "
          "existing=\"skip\" to keep it");
  EXPECT_EQ(batch.plan(PERFUSE_EXISTING_REFUSE, nullptr, nullptr, &actions), PERFUSE_ERROR_FILE_WRITE);
  EXPECT_EQ(std::string(perfuse_last_error_message()),
            (scratch / "H.0001.exr").string() +
                " already exists (and 2 more outputs of this run): pass --overwrite to replace it");
  // Bad arguments: errors, not crashes.
  // `existing` is the C API's int: a value outside PerfuseExistingOutput is refused by name (an enum
  // object holding 7 would itself be undefined behaviour, which the sanitizer build reports).
  EXPECT_EQ(batch.plan(7, nullptr, nullptr, &actions), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(std::string(perfuse_last_error_message()),
            "existing is 7, not a PerfuseExistingOutput (0 refuse, 1 overwrite, 2 skip)");
  EXPECT_EQ(batch.plan(-1, nullptr, nullptr, &actions), PERFUSE_ERROR_INVALID_ARGUMENT);
  const int frame = 1, negative = -1;
  int action = -1;
  EXPECT_EQ(
      perfuse_sequence_plan(&frame, 1, &negative, nullptr, PERFUSE_EXISTING_SKIP, nullptr, nullptr, &action),
      PERFUSE_ERROR_INVALID_ARGUMENT);
  const int one = 1;
  const char* null_path[] = {nullptr};
  EXPECT_EQ(
      perfuse_sequence_plan(&frame, 1, &one, null_path, PERFUSE_EXISTING_SKIP, nullptr, nullptr, &action),
      PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(perfuse_sequence_plan(&frame, 1, &one, nullptr, PERFUSE_EXISTING_SKIP, nullptr, nullptr, nullptr),
            PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(
      perfuse_sequence_plan(nullptr, 0, nullptr, nullptr, PERFUSE_EXISTING_SKIP, nullptr, nullptr, nullptr),
      PERFUSE_OK);
  EXPECT_EQ(perfuse_last_error(), PERFUSE_OK);  // a success clears the last error
}

}  // namespace
