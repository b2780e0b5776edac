// perfuse/image/image_kind.h — what an image file says it is (perfuse/base/file_kind.h), from its header
// alone, and the check that it is what a reader wants. Files that say nothing are accepted (other tools'
// files, Perfuse's own from before kinds were written).
#pragma once

#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "perfuse/base/file_kind.h"
#include "perfuse/image/io.h"

namespace perfuse::image {

// The kind `path` says it is ("skin_table", "melanin_map", …; empty: it says nothing). No pixels are
// read. A file that cannot be opened says nothing here: the reader that follows names the problem.
inline std::string image_kind(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return {};
  const FileInfo info = read_file_info(path);
  const auto kind = info.metadata.find(kKindAttribute);
  return file_kind_of(kind == info.metadata.end() ? std::string() : kind->second.to_string(),
                      info.channel_names);
}

// `path` must be one of `wanted` kinds (or say nothing), else Error(kInvalidArgument) naming `consumer`
// (the verb and option, e.g. "invert --lut") and both kinds.
inline void check_image_kind(const std::string& path, const std::vector<std::string>& wanted,
                             const std::string& consumer) {
  check_file_kind(path, image_kind(path), wanted, consumer);
}

}  // namespace perfuse::image
