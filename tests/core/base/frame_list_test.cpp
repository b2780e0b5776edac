// The `--frames` syntax: each form against the frames written out by hand, and every bad form refused
// with the option and the item named.
#include "perfuse/base/frame_list.h"

#include <gtest/gtest.h>

#include <string>

#include "perfuse/base/error.h"

namespace perfuse {
namespace {

TEST(FrameList, EachFormGivesTheFramesWrittenOut) {
  EXPECT_EQ(parse_frame_list("7"), (std::vector<int>{7}));
  EXPECT_EQ(parse_frame_list("0-3"), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(parse_frame_list("1-9x4"), (std::vector<int>{1, 5, 9}));
  EXPECT_EQ(parse_frame_list("1-10:4"), (std::vector<int>{1, 5, 9}));
  EXPECT_EQ(parse_frame_list(" 1-2 , 5,8-9x3 "), (std::vector<int>{1, 2, 5, 8}));
  EXPECT_EQ(parse_frame_list("3,3"), (std::vector<int>{3, 3}));
  FrameListOptions negative;
  negative.allow_negative = true;
  EXPECT_EQ(parse_frame_list("-2-1", negative), (std::vector<int>{-2, -1, 0, 1}));
  EXPECT_EQ(parse_frame_list("-5--4", negative), (std::vector<int>{-5, -4}));
  EXPECT_EQ(parse_frame_list("1-150").size(), 150u);
}

TEST(FrameList, BadListsNameTheOptionAndTheItem) {
  const auto message = [](const std::string& text, FrameListOptions options = {}) {
    try {
      parse_frame_list(text, options);
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << text;
      return std::string(e.what());
    }
    ADD_FAILURE() << "\"" << text << "\" was accepted";
    return std::string();
  };
  EXPECT_NE(message("1-5,a").find("--frames \"1-5,a\": \"a\" is not N, A-B"), std::string::npos);
  EXPECT_NE(message("").find("is not N"), std::string::npos);
  EXPECT_NE(message("1,,2").find("\"\" is not N"), std::string::npos);
  EXPECT_NE(message("1-2x").find("is not N"), std::string::npos);
  EXPECT_NE(message("1-2y3").find("is not N"), std::string::npos);
  EXPECT_NE(message("9-3").find("empty range"), std::string::npos);
  EXPECT_NE(message("1-9x0").find("step below 1"), std::string::npos);
  EXPECT_NE(message("-1").find("negative"), std::string::npos);
  FrameListOptions small;
  small.max_frames = 10;
  small.option = "--curve-frames";
  EXPECT_NE(message("1-5,6-11", small).find("--curve-frames"), std::string::npos);
  EXPECT_NE(message("1-5,6-11", small).find("more than 10 frames"), std::string::npos);
  EXPECT_NE(message("0-99999999999").find("out of range"), std::string::npos);
}

}  // namespace
}  // namespace perfuse
