// What every libFuzzer target of tests/fuzz shares (docs/hardening.md).
//
// The contract each target checks: any bytes either parse, or the parser throws perfuse::Error. A crash,
// a sanitizer report, a hang or any other exception escaping (std::out_of_range, nlohmann::json's own,
// std::bad_alloc) is a finding. Readers that take a path get the bytes as a file in a folder of this
// process's own (under /dev/shm when it exists, else the temp folder), rewritten for every input.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "perfuse/base/error.h"

namespace perfuse::fuzz {

inline const std::filesystem::path& scratch_folder() {
  static const std::filesystem::path folder = [] {
    std::error_code ec;
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : std::filesystem::temp_directory_path();
    const std::filesystem::path path = base / ("perfuse_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    // Lower limits than the defaults, so an input the limits let through stays far below libFuzzer's
    // -rss_limit_mb (a declaration over them must be refused with perfuse::Error, which is the point).
    ::setenv("PERFUSE_MAX_IMAGE_BYTES", "64M", 0);
    ::setenv("PERFUSE_MAX_TABLE_BYTES", "64M", 0);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratch_folder(), ignored);
    });
    return path;
  }();
  return folder;
}

// The bytes as the file `name` in the scratch folder; returns its path.
inline std::filesystem::path write_input(std::string_view bytes, const std::string& name) {
  const std::filesystem::path path = scratch_folder() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

// Runs `parse`; perfuse::Error is the expected outcome of bad input, anything else escapes to libFuzzer.
template <class Parse>
int expect_parse_or_error(Parse parse) {
  try {
    parse();
  } catch (const perfuse::Error&) {
  }
  return 0;
}

}  // namespace perfuse::fuzz
