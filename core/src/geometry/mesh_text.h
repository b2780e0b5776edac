// Private to core/src/geometry: reading mesh text files (whole-file reads, tokens, numbers, line errors).
#pragma once

#include <charconv>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"

namespace perfuse::geometry::detail {

namespace fs = std::filesystem;

inline std::string read_whole_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
  }
  if (fs::is_directory(path, ec)) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: is a directory, expected a mesh file", path.string()));
  }
  check_text_file_size(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot open for reading", path.string()));
  std::string text;
  in.seekg(0, std::ios::end);
  text.resize(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (!in) throw Error(ErrorCode::kFileRead, fmt::format("{}: read failed", path.string()));
  return text;
}

// Splits a line into whitespace-separated tokens (no allocation).
inline void split(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r'))
      ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r')
      ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

inline bool parse_double(std::string_view token, double& value) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end;
}

inline bool parse_int(std::string_view token, long long& value) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end;
}

class LineError {
 public:
  LineError(const fs::path& path) : path_(path.string()) {}
  [[noreturn]] void fail(std::size_t line, const std::string& message) const {
    throw Error(ErrorCode::kFileRead, fmt::format("{}:{}: {}", path_, line, message));
  }

 private:
  std::string path_;
};

}  // namespace perfuse::geometry::detail
