// Internal to core/src/image: what both implementations of perfuse/image/io.h share — io.cpp
// (OpenImageIO: libperfuse, the CLI) and io_exr.cpp (the compiled-in OpenEXR reader and writer of the
// host runtime) — so a file written by one reads the same through the other.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "perfuse/image/io.h"

namespace perfuse::image::detail {

inline constexpr const char* kColorSpaceAttribute = "perfuse:ColorSpace";
inline constexpr const char* kUnitAttribute = "perfuse:Unit";
// OpenEXR stores channels sorted by name; this attribute keeps the order the map had, restored on read.
inline constexpr const char* kChannelOrderAttribute = "perfuse:ChannelOrder";

// The input checks every reader shares: the path exists and is a file (Error naming it otherwise).
void check_readable(const std::filesystem::path& path);
// Puts info's channels (names, pixel types, file indices) in the written order `order` ("a,b,c", the
// kChannelOrderAttribute value) when it names exactly the file's channels; otherwise leaves them.
void restore_channel_order(FileInfo& info, const std::string& order);
// The kChannelOrderAttribute value for these names ("" when a name holds a comma).
std::string channel_order_of(const std::vector<std::string>& names);
// Positions in info's channel list of `names` (empty: all), or Error(kChannelNotFound) naming the file.
std::vector<int> channel_indices(const std::filesystem::path& path, const FileInfo& info,
                                 const std::vector<std::string>& names);
// What a read map takes from its file: the channels' stored pixel types, the colour space, unit, metadata.
void apply_file_tags(Map& map, const std::vector<PixelType>& types, const FileInfo& info);
// Refuses an empty map for `path` (Error(kInvalidArgument) naming it).
void check_writable_map(const Map& map, const std::filesystem::path& path);

}  // namespace perfuse::image::detail

namespace perfuse::image {
using detail::apply_file_tags;
using detail::channel_indices;
using detail::channel_order_of;
using detail::check_readable;
using detail::check_writable_map;
using detail::kChannelOrderAttribute;
using detail::kColorSpaceAttribute;
using detail::kUnitAttribute;
using detail::restore_channel_order;
}  // namespace perfuse::image
