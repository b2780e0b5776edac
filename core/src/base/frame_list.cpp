// frame_list.cpp — the `--frames` syntax of perfuse/base/frame_list.h.
#include "perfuse/base/frame_list.h"

#include <fmt/format.h>

#include <cctype>
#include <charconv>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/base/text.h"

namespace perfuse {

namespace {

// An integer at the start of `text` (optionally signed); advances `text` past it.
bool take_integer(std::string_view& text, long long* value) {
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  const auto [ptr, error] = std::from_chars(begin, end, *value);
  if (error != std::errc() || ptr == begin) return false;
  text.remove_prefix(static_cast<std::size_t>(ptr - begin));
  return true;
}

}  // namespace

std::vector<int> parse_frame_list(std::string_view text, const FrameListOptions& options) {
  const auto error = [&](std::string_view item, std::string_view why) {
    return Error(ErrorCode::kInvalidArgument,
                 fmt::format("{} \"{}\": \"{}\" {}", options.option, text, item, why));
  };
  std::vector<int> frames;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = trim(text.substr(start, comma - start));
    std::string_view rest = item;
    long long first = 0, last = 0, step = 1;
    bool ok = take_integer(rest, &first);
    last = first;
    if (ok && !rest.empty() && rest.front() == '-') {
      rest.remove_prefix(1);
      ok = take_integer(rest, &last);
      if (ok && !rest.empty() && (rest.front() == 'x' || rest.front() == ':')) {
        rest.remove_prefix(1);
        ok = take_integer(rest, &step);
      }
    }
    if (!ok || !rest.empty()) throw error(item, "is not N, A-B or A-BxSTEP (A-B:STEP)");
    if (last < first) throw error(item, "is an empty range (the last frame is before the first)");
    if (step < 1) throw error(item, "has a step below 1");
    if (!options.allow_negative && first < 0) throw error(item, "is negative (frames count from 0)");
    if (first < -2147483647LL || last > 2147483647LL) throw error(item, "is out of range");
    if ((last - first) / step + 1 > options.max_frames - static_cast<long long>(frames.size()))
      throw error(item, fmt::format("makes more than {} frames", options.max_frames));
    for (long long f = first; f <= last; f += step)
      frames.push_back(static_cast<int>(f));
    if (comma >= text.size()) break;
    start = comma + 1;
  }
  return frames;
}

}  // namespace perfuse
