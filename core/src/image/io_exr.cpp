// perfuse/image/io.h for the host runtime (libperfuse_runtime): OpenEXR only, through tinyexr compiled
// into the library with a static zlib, so a host's process (which has its own OpenImageIO and OpenEXR)
// loads no second copy of either. Scanline and tiled (level 0) files; NONE, RLE, ZIPS, ZIP and PIZ
// compression; half, float and uint channels. It keeps what io.cpp keeps — channel names and order
// (perfuse:ChannelOrder), the colour space (perfuse:ColorSpace), the unit (perfuse:Unit) — and string,
// int, float and double attributes as metadata; a file either writes reads the same through the other.
// Other formats are refused with a message that names the file and says what reads them.
#include <zlib.h>

#define TINYEXR_IMPLEMENTATION
#define TINYEXR_USE_MINIZ 0
#define TINYEXR_USE_THREAD 0
#define TINYEXR_USE_OPENMP 0
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wall"
#pragma GCC diagnostic ignored "-Wextra"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wcast-function-type"
#endif
#include <tinyexr.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numeric>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io_common.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/image/io.h"

namespace fs = std::filesystem;

namespace perfuse::image {

namespace {

bool is_exr_path(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".exr";
}

[[noreturn]] void refuse_format(const fs::path& path, const char* what) {
  throw Error(ErrorCode::kFileRead,
              fmt::format("{}: the Perfuse host runtime {} OpenEXR (.exr) only; convert it with `perfuse "
                          "convert` or `oiiotool`, or use libperfuse (the full library) outside the host",
                          path.string(), what));
}

// tinyexr's error text, freed; "" when none.
std::string take_error(const char* error) {
  if (!error) return "";
  std::string text = error;
  FreeEXRErrorMessage(error);
  return text;
}

// A parsed header, freed on scope exit.
struct Header {
  EXRHeader header;
  Header() { InitEXRHeader(&header); }
  ~Header() { FreeEXRHeader(&header); }
  Header(const Header&) = delete;
  Header& operator=(const Header&) = delete;
};

void parse_header(const fs::path& path, Header& parsed) {
  check_readable(path);
  if (!is_exr_path(path)) refuse_format(path, "reads");
  EXRVersion version;
  if (ParseEXRVersionFromFile(&version, path.string().c_str()) != TINYEXR_SUCCESS) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: cannot read image: not an OpenEXR file", path.string()));
  }
  if (version.multipart || version.non_image) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: a {} OpenEXR file; the host runtime reads single-part images", path.string(),
                            version.multipart ? "multi-part" : "deep"));
  }
  const char* error = nullptr;
  if (ParseEXRHeaderFromFile(&parsed.header, &version, path.string().c_str(), &error) != TINYEXR_SUCCESS) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: cannot read image: {}", path.string(), take_error(error)));
  }
}

PixelType pixel_type_of(int exr_type) {
  return exr_type == TINYEXR_PIXELTYPE_HALF ? PixelType::kHalf : PixelType::kFloat;  // uint is kept as float
}

std::string attribute_text(const EXRAttribute& attribute) {
  return std::string(reinterpret_cast<const char*>(attribute.value), attribute.size);
}

std::vector<std::string> rgba_first(const std::vector<std::string>& names) {
  std::vector<std::string> ordered;
  for (const char* name : {"R", "G", "B", "A"}) {
    if (std::find(names.begin(), names.end(), name) != names.end()) ordered.emplace_back(name);
  }
  for (const std::string& name : names) {
    if (std::find(ordered.begin(), ordered.end(), name) == ordered.end()) ordered.push_back(name);
  }
  return ordered;
}

FileInfo info_of(const fs::path& path, const EXRHeader& header) {
  FileInfo info;
  info.format = "openexr";
  // In 64 bits: a crafted data window (INT_MIN … INT_MAX) overflows int.
  const std::int64_t width = std::int64_t(header.data_window.max_x) - header.data_window.min_x + 1;
  const std::int64_t height = std::int64_t(header.data_window.max_y) - header.data_window.min_y + 1;
  if (width <= 0 || height <= 0 || header.num_channels <= 0) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: image has no pixels", path.string()));
  }
  check_image_size(path.string(), width, height, header.num_channels);
  info.width = static_cast<int>(width);
  info.height = static_cast<int>(height);
  for (int c = 0; c < header.num_channels; ++c) {
    info.channel_names.emplace_back(header.channels[c].name);
    if (info.channel_names.back().empty()) info.channel_names.back() = fmt::format("C{}", c);
    info.pixel_types.push_back(pixel_type_of(header.pixel_types[c]));
    if (header.channels[c].x_sampling != 1 || header.channels[c].y_sampling != 1) {
      throw Error(ErrorCode::kFileRead,
                  fmt::format("{}: channel \"{}\" is subsampled; expected full resolution", path.string(),
                              info.channel_names.back()));
    }
  }
  std::string order;
  for (int a = 0; a < header.num_custom_attributes; ++a) {
    const EXRAttribute& attribute = header.custom_attributes[a];
    const std::string name = attribute.name, type = attribute.type;
    if (name == kChannelOrderAttribute) {
      order = attribute_text(attribute);
    } else if (name == kColorSpaceAttribute) {
      info.color_space = attribute_text(attribute);
    } else if (name == kUnitAttribute) {
      info.unit = attribute_text(attribute);
    } else if (name.rfind("oiio:", 0) == 0) {
      continue;
    } else if (type == "string") {
      info.metadata[name] = MetadataValue::from_string(attribute_text(attribute));
    } else if ((type == "int" || type == "float") && attribute.size == 4) {
      info.metadata[name] = {type, {attribute.value, attribute.value + 4}};
    } else if (type == "double" && attribute.size == 8) {
      info.metadata[name] = {type, {attribute.value, attribute.value + 8}};
    }
  }
  // A file Perfuse did not write has no perfuse:ChannelOrder: present R, G, B, A first, in that order,
  // then the rest as stored (name order), as OpenImageIO's OpenEXR reader does.
  if (order.empty()) order = channel_order_of(rgba_first(info.channel_names));
  restore_channel_order(info, order);
  // As io.cpp: untagged files are "Raw" with one channel, else linear (EXR holds linear light).
  if (info.color_space.empty()) info.color_space = info.channel_names.size() == 1 ? "Raw" : "Linear Rec.709";
  return info;
}

// The value of pixel p of a loaded channel, as float.
float value_at(const unsigned char* plane, int exr_type, std::size_t p) {
  if (exr_type == TINYEXR_PIXELTYPE_UINT)
    return static_cast<float>(reinterpret_cast<const std::uint32_t*>(plane)[p]);
  return reinterpret_cast<const float*>(plane)[p];
}

}  // namespace

FileInfo read_file_info(const fs::path& path) {
  Header parsed;
  parse_header(path, parsed);
  return info_of(path, parsed.header);
}

Map read_map(const fs::path& path, const ReadOptions& options) {
  Header parsed;
  parse_header(path, parsed);
  EXRHeader& header = parsed.header;
  const FileInfo info = info_of(path, header);
  const std::vector<int> indices = channel_indices(path, info, options.channels);
  for (int c = 0; c < header.num_channels; ++c) {
    if (header.pixel_types[c] == TINYEXR_PIXELTYPE_HALF)
      header.requested_pixel_types[c] = TINYEXR_PIXELTYPE_FLOAT;
  }
  EXRImage image;
  InitEXRImage(&image);
  const char* error = nullptr;
  if (LoadEXRImageFromFile(&image, &header, path.string().c_str(), &error) != TINYEXR_SUCCESS) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: cannot read pixels: {}", path.string(), take_error(error)));
  }
  std::unique_ptr<EXRImage, int (*)(EXRImage*)> owned(&image, FreeEXRImage);

  std::vector<std::string> names;
  std::vector<PixelType> types;
  for (int index : indices) {
    names.push_back(info.channel_names[index]);
    types.push_back(info.pixel_types[index]);
  }
  Map map = Map::uninitialised(info.width, info.height, names);
  const std::size_t width = info.width;
  for (std::size_t i = 0; i < indices.size(); ++i) {
    float* plane = map.plane(static_cast<int>(i));
    const int c = info.file_channels[indices[i]];
    const int type = header.requested_pixel_types[c];
    if (!header.tiled) {
      const std::size_t count = width * info.height;
      for (std::size_t p = 0; p < count; ++p)
        plane[p] = value_at(image.images[c], type, p);
      continue;
    }
    std::fill(plane, plane + width * info.height, 0.0f);
    for (int t = 0; t < image.num_tiles; ++t) {
      const EXRTile& tile = image.tiles[t];
      const int x0 = tile.offset_x * header.tile_size_x, y0 = tile.offset_y * header.tile_size_y;
      for (int y = 0; y < tile.height; ++y) {
        for (int x = 0; x < tile.width; ++x) {
          if (x0 + x >= info.width || y0 + y >= info.height) continue;
          plane[std::size_t(y0 + y) * width + x0 + x] =
              value_at(tile.images[c], type, std::size_t(y) * header.tile_size_x + x);
        }
      }
    }
  }
  apply_file_tags(map, types, info);
  return map;
}

namespace {

// tinyexr's compression for WriteOptions::compression ("" is zip); fails on one the runtime does not write.
int exr_compression(const WriteOptions& options, const fs::path& path) {
  const std::string& name = options.compression;
  if (name.empty() || name == "zip") return TINYEXR_COMPRESSIONTYPE_ZIP;
  if (name == "zips") return TINYEXR_COMPRESSIONTYPE_ZIPS;
  if (name == "rle") return TINYEXR_COMPRESSIONTYPE_RLE;
  if (name == "piz") return TINYEXR_COMPRESSIONTYPE_PIZ;
  if (name == "none") return TINYEXR_COMPRESSIONTYPE_NONE;
  throw Error(
      ErrorCode::kInvalidArgument,
      fmt::format("{}: compression \"{}\" is not one the host runtime writes (none, rle, zips, zip, piz)",
                  path.string(), name));
}

// The file's channels in OpenEXR's order, sorted by name (each #channels): their descriptions, the type
// handed over (float) and the type stored (asked for, else half where read as half, else float), and the
// map's plane for each.
struct ExrChannels {
  std::vector<EXRChannelInfo> channels;
  std::vector<int> input_types, output_types;
  std::vector<const float*> planes;
};

ExrChannels exr_channels(const Map& map, const fs::path& path, const WriteOptions& options) {
  const int nchannels = map.channels();
  std::vector<int> sorted(nchannels);
  std::iota(sorted.begin(), sorted.end(), 0);
  std::sort(sorted.begin(), sorted.end(), [&](int a, int b) {
    return std::strcmp(map.channel_names()[a].c_str(), map.channel_names()[b].c_str()) < 0;
  });
  ExrChannels out{std::vector<EXRChannelInfo>(nchannels),
                  std::vector<int>(nchannels, TINYEXR_PIXELTYPE_FLOAT), std::vector<int>(nchannels),
                  std::vector<const float*>(nchannels)};
  for (int i = 0; i < nchannels; ++i) {
    const int c = sorted[i];
    const std::string& name = map.channel_names()[c];
    if (name.size() >= sizeof out.channels[i].name) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("{}: channel name \"{}\" is longer than OpenEXR's 255 bytes", path.string(), name));
    }
    std::memset(&out.channels[i], 0, sizeof out.channels[i]);
    std::memcpy(out.channels[i].name, name.c_str(), name.size() + 1);
    PixelType type = PixelType::kFloat;
    if (options.pixel_type) {
      type = *options.pixel_type;
    } else if (!map.file_pixel_types().empty() && map.file_pixel_types()[c] == PixelType::kHalf) {
      type = PixelType::kHalf;
    }
    out.output_types[i] = type == PixelType::kHalf ? TINYEXR_PIXELTYPE_HALF : TINYEXR_PIXELTYPE_FLOAT;
    out.planes[i] = map.plane(c);
  }
  return out;
}

// The header's custom attributes; the string values they point at live here, for the write.
class ExrAttributes {
 public:
  explicit ExrAttributes(std::size_t strings) { strings_.reserve(strings); }
  ExrAttributes(const ExrAttributes&) = delete;
  ExrAttributes& operator=(const ExrAttributes&) = delete;

  void add(const std::string& name, const std::string& type, const unsigned char* bytes, int size) {
    EXRAttribute attribute;
    std::memset(&attribute, 0, sizeof attribute);
    std::snprintf(attribute.name, sizeof attribute.name, "%s", name.c_str());
    std::snprintf(attribute.type, sizeof attribute.type, "%s", type.c_str());
    attribute.value = const_cast<unsigned char*>(bytes);
    attribute.size = size;
    attributes_.push_back(attribute);
  }
  void add_string(const std::string& name, const std::string& value) {
    strings_.emplace_back(name, value);
    add(name, "string", reinterpret_cast<const unsigned char*>(strings_.back().second.data()),
        static_cast<int>(strings_.back().second.size()));
  }
  std::vector<EXRAttribute>& attributes() { return attributes_; }

 private:
  std::vector<std::pair<std::string, std::string>> strings_;  // (name, value), never reallocated
  std::vector<EXRAttribute> attributes_;
};

// The map's metadata (strings, and int, float and double of their size), then the channel order, the
// colour space and the unit, as io.cpp writes them.
void add_exr_attributes(ExrAttributes& attributes, const Map& map) {
  for (const auto& [name, value] : map.metadata()) {
    if (value.type == "string") {
      attributes.add_string(name, std::string(value.bytes.begin(), value.bytes.end()));
    } else if (((value.type == "int" || value.type == "float") && value.bytes.size() == 4) ||
               (value.type == "double" && value.bytes.size() == 8)) {
      attributes.add(name, value.type, value.bytes.data(), static_cast<int>(value.bytes.size()));
    }
  }
  if (const std::string order = channel_order_of(map.channel_names()); !order.empty())
    attributes.add_string(kChannelOrderAttribute, order);
  attributes.add_string(kColorSpaceAttribute, map.color_space());
  if (!map.unit().empty()) attributes.add_string(kUnitAttribute, map.unit());
}

}  // namespace

void write_map(const Map& map, const fs::path& path, const WriteOptions& options) {
  check_writable_map(map, path);
  if (!is_exr_path(path)) refuse_format(path, "writes");
  if (options.pixel_type && *options.pixel_type != PixelType::kFloat &&
      *options.pixel_type != PixelType::kHalf) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: openexr cannot store {} pixels (EXR: half or float)", path.string(),
                            pixel_type_name(*options.pixel_type)));
  }
  const int compression = exr_compression(options, path);
  // OpenEXR lists channels sorted by name; the map's own order goes in perfuse:ChannelOrder.
  ExrChannels channels = exr_channels(map, path, options);
  ExrAttributes attributes(map.metadata().size() + 3);
  add_exr_attributes(attributes, map);
  std::vector<EXRAttribute>& custom = attributes.attributes();

  EXRHeader header;
  InitEXRHeader(&header);
  header.num_channels = map.channels();
  header.channels = channels.channels.data();
  header.pixel_types = channels.input_types.data();
  header.requested_pixel_types = channels.output_types.data();
  header.compression_type = compression;
  header.num_custom_attributes = static_cast<int>(custom.size());
  header.custom_attributes = custom.empty() ? nullptr : custom.data();
  EXRImage image;
  InitEXRImage(&image);
  image.num_channels = map.channels();
  image.width = map.width();
  image.height = map.height();
  image.images = reinterpret_cast<unsigned char**>(const_cast<float**>(channels.planes.data()));

  write_atomically(path, [&](const fs::path& temporary) {
    const char* error = nullptr;
    if (SaveEXRImageToFile(&image, &header, temporary.string().c_str(), &error) != TINYEXR_SUCCESS) {
      throw Error(ErrorCode::kFileWrite,
                  fmt::format("{}: cannot write: {}", path.string(), take_error(error)));
    }
  });
}

}  // namespace perfuse::image
