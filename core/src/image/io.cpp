// perfuse/image/io.h through OpenImageIO: libperfuse and the CLI (the host runtime has io_exr.cpp).
#include "perfuse/image/io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io_common.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/text.h"
#include "perfuse/base/threads.h"

namespace fs = std::filesystem;

namespace perfuse::image {

namespace {

OIIO::TypeDesc to_oiio(PixelType type) {
  switch (type) {
    case PixelType::kFloat:
      return OIIO::TypeDesc::FLOAT;
    case PixelType::kHalf:
      return OIIO::TypeDesc::HALF;
    case PixelType::kUInt16:
      return OIIO::TypeDesc::UINT16;
    case PixelType::kUInt8:
      return OIIO::TypeDesc::UINT8;
  }
  return OIIO::TypeDesc::FLOAT;
}

PixelType from_oiio(OIIO::TypeDesc type) {
  switch (type.basetype) {
    case OIIO::TypeDesc::HALF:
      return PixelType::kHalf;
    case OIIO::TypeDesc::UINT16:
      return PixelType::kUInt16;
    case OIIO::TypeDesc::UINT8:
      return PixelType::kUInt8;
    default:
      return PixelType::kFloat;  // float, and anything wider, is kept as float
  }
}

// OpenImageIO's progress callback: forwards to a stage of a Progress bar; never cancels.
bool report_progress(void* stage, float portion) {
  const auto* s = static_cast<const ProgressStage*>(stage);
  if (s->progress) s->progress->set_stage_fraction(s->begin, s->end, portion);
  return false;
}

// Whether a format (OpenImageIO's name) stores a pixel type; formats not listed are left to OpenImageIO.
bool format_stores(const std::string& format, PixelType type) {
  const bool integer = type == PixelType::kUInt8 || type == PixelType::kUInt16;
  if (format == "openexr") return !integer;
  if (format == "png") return integer;
  if (format == "jpeg") return type == PixelType::kUInt8;
  return true;
}

// OpenImageIO's own thread pool, and OpenEXR's (which compresses an EXR's line blocks side by side), follow
// the core's one thread count (perfuse::set_default_threads).
void sync_threads() {
  static std::atomic<int> applied{-1};
  const int wanted = requested_threads();
  if (applied.exchange(wanted) != wanted) {
    OIIO::attribute("threads", wanted);
    OIIO::attribute("exr_threads", default_threads());
  }
}

std::unique_ptr<OIIO::ImageInput> open_input(const fs::path& path) {
  sync_threads();
  check_readable(path);
  auto input = OIIO::ImageInput::open(path.string());
  if (!input) {
    std::string message = OIIO::geterror();
    if (message.empty()) message = "not an image OpenImageIO can read";
    throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot read image: {}", path.string(), message));
  }
  return input;
}

std::string guess_color_space(const OIIO::ImageSpec& spec) {
  const std::string tagged = spec.get_string_attribute(kColorSpaceAttribute);
  if (!tagged.empty()) return tagged;
  if (spec.nchannels == 1) return "Raw";
  const std::string oiio_space = spec.get_string_attribute("oiio:ColorSpace");
  if (oiio_space == "Linear" || oiio_space == "linear") return "Linear Rec.709";
  if (!oiio_space.empty()) return oiio_space;
  return spec.format == OIIO::TypeDesc::UINT8 ? "sRGB" : "Linear Rec.709";
}

Metadata metadata_of(const OIIO::ImageSpec& spec) {
  Metadata metadata;
  for (const OIIO::ParamValue& param : spec.extra_attribs) {
    const std::string name = param.name().string();
    if (name.rfind("oiio:", 0) == 0 || name == kColorSpaceAttribute || name == kUnitAttribute ||
        name == kChannelOrderAttribute) {
      continue;
    }
    MetadataValue value;
    value.type = param.type().c_str();
    if (param.type() == OIIO::TypeDesc::STRING) {
      value = MetadataValue::from_string(param.get_string());
    } else {
      const auto* bytes = static_cast<const unsigned char*>(param.data());
      value.bytes.assign(bytes, bytes + param.datasize());
    }
    metadata[name] = std::move(value);
  }
  return metadata;
}

FileInfo info_of(const fs::path& path, const OIIO::ImageInput& input) {
  const OIIO::ImageSpec& spec = input.spec();
  FileInfo info;
  info.format = input.format_name();
  info.width = spec.width;
  info.height = spec.height;
  info.channel_names = spec.channelnames;
  for (int c = 0; c < spec.nchannels; ++c) {
    info.pixel_types.push_back(from_oiio(spec.channelformat(c)));
    if (info.channel_names[c].empty()) info.channel_names[c] = fmt::format("C{}", c);
  }
  restore_channel_order(info, spec.get_string_attribute(kChannelOrderAttribute));
  info.color_space = guess_color_space(spec);
  info.unit = spec.get_string_attribute(kUnitAttribute);
  info.metadata = metadata_of(spec);
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: image has no pixels", path.string()));
  }
  return info;
}

}  // namespace

FileInfo read_file_info(const fs::path& path) {
  auto input = open_input(path);
  FileInfo info = info_of(path, *input);
  input->close();
  return info;
}

Map read_map(const fs::path& path, const ReadOptions& options) {
  auto input = open_input(path);
  const FileInfo info = info_of(path, *input);
  const std::vector<int> indices = channel_indices(path, info, options.channels);
  check_image_size(path.string(), info.width, info.height, std::int64_t(info.channel_names.size()));
  // OpenImageIO decodes a TIFF a whole strip at a time and allocates the strip as declared, so a strip
  // taller than the image is bounded as an image of its own (the 10-minute raw_tiff_fuzz run: a 213 × 2
  // TIFF declaring 1 296 911 618 rows per strip made it ask for 552 GB).
  const int rows_per_strip = input->spec().get_int_attribute("tiff:RowsPerStrip", 0);
  if (rows_per_strip > info.height)
    check_image_size(fmt::format("{} (TIFF strips of {} rows)", path.string(), rows_per_strip), info.width,
                     rows_per_strip, std::int64_t(info.channel_names.size()));

  // Read every channel interleaved in one pass (a compressed EXR decodes once), then split into planes.
  const int nchannels = static_cast<int>(info.channel_names.size());
  const std::size_t pixel_count = std::size_t(info.width) * info.height;
  std::vector<float> interleaved(pixel_count * nchannels);
  if (!input->read_image(0, 0, 0, nchannels, OIIO::TypeDesc::FLOAT, interleaved.data(), OIIO::AutoStride,
                         OIIO::AutoStride, OIIO::AutoStride, report_progress,
                         const_cast<ProgressStage*>(&options.progress))) {
    std::string message = input->geterror();
    throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot read pixels: {}", path.string(),
                                                  message.empty() ? "corrupt file" : message));
  }
  input->close();

  std::vector<std::string> names;
  std::vector<PixelType> types;
  for (int index : indices) {
    names.push_back(info.channel_names[index]);
    types.push_back(info.pixel_types[index]);
  }
  Map map(info.width, info.height, names);
  for (std::size_t i = 0; i < indices.size(); ++i) {
    float* plane = map.plane(static_cast<int>(i));
    const int c = info.file_channels[indices[i]];
    for (std::size_t p = 0; p < pixel_count; ++p)
      plane[p] = interleaved[p * nchannels + c];
  }
  apply_file_tags(map, types, info);
  return map;
}

namespace {

// An OpenImageIO writer for the path's extension that holds all the map's channels (its writers for
// fixed-layout formats silently drop channels they cannot hold: refused).
std::unique_ptr<OIIO::ImageOutput> create_output(const Map& map, const fs::path& path) {
  auto output = OIIO::ImageOutput::create(path.string());
  if (!output) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: no image format for extension \"{}\" (expected .exr, .tif, .png, .jpg, ...)",
                            path.string(), path.extension().string()));
  }
  const std::string format = output->format_name();
  const int max_channels = format == "jpeg" ? 3 : output->supports("nchannels") ? 1 << 20 : 4;
  if (map.channels() > max_channels || (format == "jpeg" && map.channels() == 2)) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: {} cannot hold {} channels ({}); write EXR or TIFF, or pick channels",
                            path.string(), format, map.channels(), fmt::join(map.channel_names(), ", ")));
  }
  return output;
}

// The pixel type per channel (#channels): asked for, else as read, else the format's default; one type
// for all where the format cannot mix them. Fails when the type asked for is one the format cannot store.
std::vector<PixelType> file_pixel_types(const Map& map, const fs::path& path, const WriteOptions& options,
                                        const OIIO::ImageOutput& output) {
  const std::string format = output.format_name();
  std::vector<PixelType> types(map.channels());
  for (int c = 0; c < map.channels(); ++c) {
    if (options.pixel_type) {
      types[c] = *options.pixel_type;
    } else if (!map.file_pixel_types().empty() && format_stores(format, map.file_pixel_types()[c])) {
      types[c] = map.file_pixel_types()[c];
    } else {
      types[c] = format == "openexr" ? PixelType::kFloat
                 : format == "tiff"  ? PixelType::kUInt16
                                     : PixelType::kUInt8;
    }
  }
  if (options.pixel_type && !format_stores(format, *options.pixel_type)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: {} cannot store {} pixels (EXR: half or float; TIFF: any; PNG: uint8 or uint16; "
                    "JPEG: uint8)",
                    path.string(), format, pixel_type_name(*options.pixel_type)));
  }
  const bool mixed = std::any_of(types.begin(), types.end(), [&](PixelType t) { return t != types[0]; });
  if (mixed && !output.supports("channelformats")) std::fill(types.begin(), types.end(), types[0]);
  return types;
}

// The map's metadata as attributes (strings, and typed values whose size matches their type).
void add_metadata(OIIO::ImageSpec& spec, const Metadata& metadata) {
  for (const auto& [name, value] : metadata) {
    if (value.type == "string") {
      spec.attribute(name, std::string(value.bytes.begin(), value.bytes.end()));
      continue;
    }
    const OIIO::TypeDesc type(value.type);
    if (type.basetype == OIIO::TypeDesc::UNKNOWN || type.size() != value.bytes.size()) continue;
    spec.attribute(name, type, value.bytes.data());
  }
}

// OpenImageIO stamps the write time as DateTime when none is given; SOURCE_DATE_EPOCH (the
// reproducible-builds convention) fixes it, so reruns and farm tasks write byte-identical files. Fails
// when SOURCE_DATE_EPOCH is not whole seconds since 1970.
void add_date_time(OIIO::ImageSpec& spec, const fs::path& path) {
  if (spec.find_attribute("DateTime")) return;
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
  if (!epoch || !*epoch) return;
  char* end = nullptr;
  const long long seconds = std::strtoll(epoch, &end, 10);
  std::tm utc{};
  const std::time_t time = static_cast<std::time_t>(seconds);
  if (*end != '\0' || seconds < 0 || !gmtime_r(&time, &utc)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: SOURCE_DATE_EPOCH is \"{}\", expected seconds since 1970-01-01 UTC",
                            path.string(), epoch));
  }
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y:%m:%d %H:%M:%S", &utc);
  spec.attribute("DateTime", std::string(stamp));
}

// OpenImageIO's PNG writer reads "compression" as zlib's strategy and takes any other name as the default:
// refused here instead, so a misspelt strategy is not silently slower.
void check_png_strategy(const std::string& strategy, const fs::path& path) {
  for (const char* known : {"default", "filtered", "huffman", "rle", "fixed"})
    if (strategy == known) return;
  throw Error(
      ErrorCode::kInvalidArgument,
      fmt::format("{}: PNG compression \"{}\", expected a zlib strategy: default, filtered, huffman, rle "
                  "or fixed",
                  path.string(), strategy));
}

// The compression attributes for `format`: JPEG quality, the compression asked for (checked for EXR) or
// EXR's default zip, PNG's level (0 to 9).
void add_compression(OIIO::ImageSpec& spec, const std::string& format, const fs::path& path,
                     const WriteOptions& options) {
  if (format == "jpeg") {
    // "jpeg:Q" names the quality whatever "compression" the map's metadata carries from the file it was
    // read from: OpenImageIO's JPEG writer takes CompressionQuality only when the compression is "jpeg"
    // and otherwise writes at its default, 98 (a TIFF's "zip" made every quality the same).
    spec.attribute("compression", fmt::format("jpeg:{}", options.jpeg_quality));
    spec.attribute("CompressionQuality", options.jpeg_quality);
  } else if (!options.compression.empty()) {
    if (format == "openexr") check_exr_compression(options.compression, path.string(), false);
    if (format == "png") check_png_strategy(options.compression, path);
    spec.attribute("compression", options.compression);
  } else if (format == "openexr") {
    spec.attribute("compression", "zip");
  }
  if (format == "png" && options.png_compression_level >= 0) {
    if (options.png_compression_level > 9) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: PNG compression level {}, expected 0 to 9",
                                                           path.string(), options.png_compression_level));
    }
    spec.attribute("png:compressionLevel", options.png_compression_level);
  }
}

// The file's header: size, channels and their types, metadata, DateTime, channel order, colour space,
// unit and compression.
OIIO::ImageSpec file_spec(const Map& map, const fs::path& path, const WriteOptions& options,
                          const OIIO::ImageOutput& output, const std::vector<PixelType>& types) {
  OIIO::ImageSpec spec(map.width(), map.height(), map.channels(), to_oiio(types[0]));
  spec.channelnames = map.channel_names();
  const bool mixed = std::any_of(types.begin(), types.end(), [&](PixelType t) { return t != types[0]; });
  if (mixed && output.supports("channelformats")) {
    for (PixelType type : types)
      spec.channelformats.push_back(to_oiio(type));
  }
  add_metadata(spec, map.metadata());
  add_date_time(spec, path);
  if (const std::string order = channel_order_of(map.channel_names()); !order.empty())
    spec.attribute(kChannelOrderAttribute, order);
  spec.attribute(kColorSpaceAttribute, map.color_space());
  spec.attribute("oiio:ColorSpace", map.color_space());
  if (!map.unit().empty()) spec.attribute(kUnitAttribute, map.unit());
  add_compression(spec, output.format_name(), path, options);
  return spec;
}

// The planes interleaved for OpenImageIO (#pixels × #channels); empty for one plane, which is written as
// it is.
std::vector<float> interleaved_pixels(const Map& map) {
  const std::size_t pixel_count = map.pixel_count();
  const int nchannels = map.channels();
  std::vector<float> interleaved(nchannels == 1 ? 0 : pixel_count * nchannels);
  for (int c = 0; c < nchannels && nchannels > 1; ++c) {
    const float* plane = map.plane(c);
    for (std::size_t p = 0; p < pixel_count; ++p)
      interleaved[p * nchannels + c] = plane[p];
  }
  return interleaved;
}

}  // namespace

void write_map(const Map& map, const fs::path& path, const WriteOptions& options) {
  check_writable_map(map, path);
  sync_threads();
  const std::unique_ptr<OIIO::ImageOutput> output = create_output(map, path);
  const std::vector<PixelType> types = file_pixel_types(map, path, options, *output);
  const OIIO::ImageSpec spec = file_spec(map, path, options, *output, types);
  const std::vector<float> interleaved = interleaved_pixels(map);
  const float* pixels = map.channels() == 1 ? map.plane(0) : interleaved.data();

  write_atomically(path, [&](const fs::path& temporary) {
    if (!output->open(temporary.string(), spec)) {
      throw Error(ErrorCode::kFileWrite,
                  fmt::format("{}: cannot write: {}", path.string(), output->geterror()));
    }
    const bool written =
        output->write_image(OIIO::TypeDesc::FLOAT, pixels, OIIO::AutoStride, OIIO::AutoStride,
                            OIIO::AutoStride, report_progress, const_cast<ProgressStage*>(&options.progress));
    const bool closed = output->close();
    if (!written || !closed) {
      throw Error(ErrorCode::kFileWrite,
                  fmt::format("{}: cannot write: {}", path.string(), output->geterror()));
    }
  });
}

}  // namespace perfuse::image
