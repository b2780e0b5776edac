#include "io_common.h"

#include <algorithm>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/error.h"
#include "perfuse/base/text.h"

namespace fs = std::filesystem;

namespace perfuse::image {

namespace detail {

void check_readable(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
  if (fs::is_directory(path, ec)) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: is a directory, expected an image file", path.string()));
  }
}

void restore_channel_order(FileInfo& info, const std::string& order) {
  info.file_channels.clear();
  for (int c = 0; c < static_cast<int>(info.channel_names.size()); ++c)
    info.file_channels.push_back(c);
  if (order.empty()) return;
  std::vector<std::string> names;
  for (std::size_t begin = 0; begin <= order.size();) {
    const std::size_t end = std::min(order.find(',', begin), order.size());
    names.push_back(order.substr(begin, end - begin));
    begin = end + 1;
  }
  std::vector<std::string> sorted_written = names, sorted_file = info.channel_names;
  std::sort(sorted_written.begin(), sorted_written.end());
  std::sort(sorted_file.begin(), sorted_file.end());
  if (sorted_written != sorted_file ||
      std::adjacent_find(sorted_file.begin(), sorted_file.end()) != sorted_file.end()) {
    return;
  }
  std::vector<PixelType> types;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int c = static_cast<int>(std::find(info.channel_names.begin(), info.channel_names.end(), names[i]) -
                                   info.channel_names.begin());
    info.file_channels[i] = c;
    types.push_back(info.pixel_types[c]);
  }
  info.channel_names = names;
  info.pixel_types = types;
}

std::string channel_order_of(const std::vector<std::string>& names) {
  if (std::any_of(names.begin(), names.end(), [](const std::string& n) { return n.find(',') != n.npos; }))
    return "";
  return fmt::format("{}", fmt::join(names, ","));
}

std::vector<int> channel_indices(const fs::path& path, const FileInfo& info,
                                 const std::vector<std::string>& names) {
  std::vector<int> indices;
  if (names.empty()) {
    for (int c = 0; c < static_cast<int>(info.channel_names.size()); ++c)
      indices.push_back(c);
    return indices;
  }
  for (const auto& name : names) {
    const auto it = std::find(info.channel_names.begin(), info.channel_names.end(), name);
    if (it == info.channel_names.end()) {
      throw Error(ErrorCode::kChannelNotFound,
                  fmt::format("{}: no channel \"{}\" (the file has: {})", path.string(), name,
                              fmt::join(info.channel_names, ", ")));
    }
    indices.push_back(static_cast<int>(it - info.channel_names.begin()));
  }
  return indices;
}

void apply_file_tags(Map& map, const std::vector<PixelType>& types, const FileInfo& info) {
  map.set_file_pixel_types(types);
  map.set_color_space(info.color_space);
  map.set_unit(info.unit);
  map.metadata() = info.metadata;
}

void check_writable_map(const Map& map, const fs::path& path) {
  if (map.empty())
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: cannot write an empty map", path.string()));
}

}  // namespace detail

Map read_quantity(const fs::path& path, const std::string& quantity) {
  const FileInfo info = read_file_info(path);
  std::string channel;
  if (info.channel_names.size() == 1) {
    channel = info.channel_names[0];
  } else {
    for (const auto& name : info.channel_names) {
      if (lowercase(name) == lowercase(quantity)) channel = name;
    }
    if (channel.empty()) {
      throw Error(ErrorCode::kChannelNotFound,
                  fmt::format("{}: no channel \"{}\" (the file has: {}); expected a single-channel file or a "
                              "channel of that name",
                              path.string(), quantity, fmt::join(info.channel_names, ", ")));
    }
  }
  ReadOptions options;
  options.channels = {channel};
  Map map = read_map(path, options);
  map.set_channel_name(0, quantity);
  return map;
}

namespace {

// An OpenEXR compression name and its level, if any ("zip:4" -> "zip", "4").
std::pair<std::string, std::string> split_level(const std::string& compression) {
  const std::size_t colon = compression.find(':');
  if (colon == std::string::npos) return {lowercase(compression), ""};
  return {lowercase(compression.substr(0, colon)), compression.substr(colon + 1)};
}

}  // namespace

bool is_lossless_exr_compression(const std::string& compression) {
  const auto [name, level] = split_level(compression);
  if (name == "zip" || name == "zips") return true;
  return level.empty() && (name == "none" || name == "rle" || name == "piz");
}

void check_exr_compression(const std::string& compression, const std::string& what, bool lossless_only) {
  const auto [name, level] = split_level(compression);
  const bool levelled = name == "zip" || name == "zips" || name == "dwaa" || name == "dwab";
  const bool known = levelled || name == "none" || name == "rle" || name == "piz" || name == "pxr24" ||
                     name == "b44" || name == "b44a";
  const bool level_ok = level.empty() || (levelled && !level.empty() &&
                                          std::all_of(level.begin(), level.end(),
                                                      [](char c) { return c >= '0' && c <= '9'; }) &&
                                          level.size() <= 3);
  if (!known || !level_ok) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: compression \"{}\" is not an OpenEXR one (expected none, rle, zips, zip, piz, "
                    "pxr24, b44, b44a, dwaa or dwab; zip, zips, dwaa and dwab may take \":LEVEL\")",
                    what, compression));
  }
  if (lossless_only && !is_lossless_exr_compression(compression)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: compression \"{}\" is lossy; data maps take a lossless one (none, rle, zips, "
                    "zip or piz)",
                    what, compression));
  }
}

}  // namespace perfuse::image
