// perfuse/base/text.h — the small text helpers every parser of the core shares.
#pragma once

#include <algorithm>
#include <cctype>
#include <string>
#include <string_view>

namespace perfuse {

// `text` without leading and trailing white space.
inline std::string trim(std::string_view text) {
  std::size_t begin = 0, end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin])))
    ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1])))
    --end;
  return std::string(text.substr(begin, end - begin));
}

// `text` in ASCII lower case.
inline std::string lowercase(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

}  // namespace perfuse
