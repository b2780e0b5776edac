// perfuse/base/frame_list.h — the one frame-list syntax of every `--frames` option.
//
//   "7"          one frame
//   "1-150"      a range, both ends included
//   "1-150x2"    every second frame of it (also "1-150:2")
//   "1-10,20,30-40x5"  a comma list of those, white space allowed around each item
//
// Frame numbers are non-negative unless the caller allows negative ones ("-5--1", "-10-10").
#pragma once

#include <string_view>
#include <vector>

namespace perfuse {

struct FrameListOptions {
  const char* option = "--frames";  // named in every error
  bool allow_negative = false;
  int max_frames = 10'000'000;  // a list longer than this is an error, not a hang
};

// The frames in the order written (a frame listed twice appears twice). Throws
// Error(kInvalidArgument) naming the option, the whole text and the item at fault: an item that is not
// N, A-B or A-BxSTEP, an empty range (B < A), a step < 1, a negative frame where not allowed, an empty
// list, or more than max_frames frames.
std::vector<int> parse_frame_list(std::string_view text, const FrameListOptions& options = {});

}  // namespace perfuse
