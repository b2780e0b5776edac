// perfuse/image/io.h — reading and writing Maps through OpenImageIO.
//
// EXR keeps channel names, half or float per channel, and metadata; TIFF is written 16-bit by default,
// PNG and JPEG 8-bit (previews). The format follows the file extension. Every write is atomic (see
// perfuse/base/atomic_file.h). Every failure throws perfuse::Error naming the file and, where it
// applies, the channel, and what was expected.
//
// Threads: reads and writes use the core's one thread count (perfuse/base/threads.h) for OpenImageIO's
// pool and for OpenEXR's own ("exr_threads"), which compresses and decompresses an EXR's line blocks
// side by side. PNG deflate is one thread per file whatever the count.
//
// Tags: the colour space is stored as the "perfuse:ColorSpace" attribute (and "oiio:ColorSpace"); a file
// without it gets "Raw" for one channel and OpenImageIO's own guess otherwise ("Linear" → "Linear
// Rec.709", "sRGB" → "sRGB"). The unit is "perfuse:Unit". OpenEXR sorts channels by name; Perfuse
// records the map's own order ("perfuse:ChannelOrder") and read_map restores it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse {
class Progress;
}

namespace perfuse::image {

// Reports the part [begin, end) of a Progress bar as a read or write goes on (nullptr: none).
struct ProgressStage {
  Progress* progress = nullptr;
  std::int64_t begin = 0, end = 0;
};

struct ReadOptions {
  std::vector<std::string> channels;  // empty: every channel, in file order
  ProgressStage progress;
};

struct WriteOptions {
  // Unset: the map's file pixel types, else float for EXR, uint16 for TIFF, uint8 for PNG and JPEG.
  std::optional<PixelType> pixel_type;
  // OpenImageIO compression name; empty: the format's default (EXR: zip). EXR takes none, rle, zips, zip,
  // piz (lossless), pxr24, b44, b44a, dwaa, dwab (lossy), zip / zips / dwaa / dwab with ":LEVEL"; any
  // other name is refused (check_exr_compression). PNG takes zlib's strategy: default, filtered, huffman,
  // rle, fixed (all lossless; any other name is refused); rle writes a noisy preview faster than default
  // at the same level (docs/inversion.md, "Outputs").
  std::string compression;
  int jpeg_quality = 95;
  // PNG: zlib's level, 0 (stored) to 9; -1: libpng's default (6). Level 1 writes a noisy 24-MP preview
  // in about half the time of 6 for a file a few per cent larger (docs/inversion.md, "Outputs").
  int png_compression_level = -1;
  ProgressStage progress;
};

// What a file holds, without reading its pixels.
struct FileInfo {
  std::string format;  // OpenImageIO format name: "openexr", "tiff", "png", ...
  int width = 0, height = 0;
  // Channels in the order Perfuse wrote them when the file records it, else in file order.
  std::vector<std::string> channel_names;
  std::vector<PixelType> pixel_types;  // per channel, same order
  std::vector<int> file_channels;      // per channel, its index in the file
  std::string color_space;
  std::string unit;
  Metadata metadata;
};

FileInfo read_file_info(const std::filesystem::path& path);
Map read_map(const std::filesystem::path& path, const ReadOptions& options = {});
// One quantity (for example "haemoglobin"): a single-channel file is read whatever its channel is
// called; a multi-channel file must have a channel of that name (case-insensitive). The result has one
// channel named `quantity`.
Map read_quantity(const std::filesystem::path& path, const std::string& quantity);
void write_map(const Map& map, const std::filesystem::path& path, const WriteOptions& options = {});

// Whether `compression` (an OpenImageIO name, as WriteOptions::compression) is an OpenEXR compression
// that keeps every bit of float and half pixels: none, rle, zips, zip, piz (zip / zips with ":LEVEL").
bool is_lossless_exr_compression(const std::string& compression);
// Throws Error(kInvalidArgument) naming `what` (a file or an option) when `compression` is not an OpenEXR
// compression OpenImageIO writes, or, with `lossless_only`, not a lossless one; the message lists them.
void check_exr_compression(const std::string& compression, const std::string& what, bool lossless_only);

}  // namespace perfuse::image
