#include "perfuse/image/map.h"

#include <algorithm>
#include <cstring>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/error.h"

namespace perfuse::image {

const char* pixel_type_name(PixelType type) {
  switch (type) {
    case PixelType::kFloat:
      return "float";
    case PixelType::kHalf:
      return "half";
    case PixelType::kUInt16:
      return "uint16";
    case PixelType::kUInt8:
      return "uint8";
  }
  return "unknown";
}

MetadataValue MetadataValue::from_string(std::string_view text) {
  return {"string", std::vector<unsigned char>(text.begin(), text.end())};
}

MetadataValue MetadataValue::from_float(float value) {
  MetadataValue result{"float", std::vector<unsigned char>(sizeof(float))};
  std::memcpy(result.bytes.data(), &value, sizeof(float));
  return result;
}

MetadataValue MetadataValue::from_int(int value) {
  MetadataValue result{"int", std::vector<unsigned char>(sizeof(int))};
  std::memcpy(result.bytes.data(), &value, sizeof(int));
  return result;
}

std::string MetadataValue::to_string() const {
  if (type == "string") return std::string(bytes.begin(), bytes.end());
  if (type == "int" && bytes.size() == sizeof(int)) {
    int value;
    std::memcpy(&value, bytes.data(), sizeof(int));
    return std::to_string(value);
  }
  if (type.rfind("float", 0) == 0 || type == "matrix" || type == "matrix33" || type.rfind("vector", 0) == 0) {
    std::vector<float> values(bytes.size() / sizeof(float));
    std::memcpy(values.data(), bytes.data(), values.size() * sizeof(float));
    return values.size() == 1 ? fmt::format("{}", values[0]) : fmt::format("{}", fmt::join(values, " "));
  }
  return fmt::format("<{}, {} bytes>", type, bytes.size());
}

Map::Map(int width, int height, std::vector<std::string> channel_names, float fill)
    : Map(width, height, std::move(channel_names), Unset{}) {
  std::fill(pixels_.begin(), pixels_.end(), fill);
}

Map Map::uninitialised(int width, int height, std::vector<std::string> channel_names) {
  return Map(width, height, std::move(channel_names), Unset{});
}

Map::Map(int width, int height, std::vector<std::string> channel_names, Unset)
    : width_(width), height_(height), channel_names_(std::move(channel_names)) {
  if (width <= 0 || height <= 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("map size must be positive, got {} x {}", width, height));
  }
  if (channel_names_.empty()) throw Error(ErrorCode::kInvalidArgument, "a map needs at least one channel");
  std::set<std::string> seen;
  for (const auto& name : channel_names_) {
    if (name.empty()) throw Error(ErrorCode::kInvalidArgument, "channel names must not be empty");
    if (!seen.insert(name).second) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("channel name \"{}\" appears twice", name));
    }
  }
  pixels_.resize(pixel_count() * channel_names_.size());
}

void Map::set_channel_name(int channel, std::string name) {
  if (channel < 0 || channel >= channels()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("channel index {} is out of range (the map has {})", channel, channels()));
  }
  if (name.empty()) throw Error(ErrorCode::kInvalidArgument, "channel names must not be empty");
  const int existing = find_channel(name);
  if (existing >= 0 && existing != channel) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("channel name \"{}\" is already used", name));
  }
  channel_names_[channel] = std::move(name);
}

int Map::find_channel(std::string_view name) const {
  const auto it = std::find(channel_names_.begin(), channel_names_.end(), name);
  return it == channel_names_.end() ? -1 : static_cast<int>(it - channel_names_.begin());
}

int Map::channel(std::string_view name) const {
  const int index = find_channel(name);
  if (index < 0) {
    throw Error(ErrorCode::kChannelNotFound,
                fmt::format("no channel \"{}\" (the map has: {})", name, fmt::join(channel_names_, ", ")));
  }
  return index;
}

void Map::set_file_pixel_types(std::vector<PixelType> types) {
  if (!types.empty() && types.size() != channel_names_.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} file pixel types for {} channels", types.size(), channel_names_.size()));
  }
  file_pixel_types_ = std::move(types);
}

Roi Map::resolve(const Roi& roi) const {
  if (!roi.defined()) return Roi{0, width_, 0, height_};
  if (roi.x_begin < 0 || roi.y_begin < 0 || roi.x_end > width_ || roi.y_end > height_ || roi.width() <= 0 ||
      roi.height() <= 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("region x {}..{}, y {}..{} is not inside the {} x {} map", roi.x_begin, roi.x_end,
                            roi.y_begin, roi.y_end, width_, height_));
  }
  return roi;
}

MapView Map::view(const Roi& roi) {
  const Roi r = resolve(roi);
  return MapView(data() + std::size_t(r.y_begin) * width_ + r.x_begin, r.width(), r.height(), channels(),
                 width_, static_cast<std::ptrdiff_t>(pixel_count()));
}

ConstMapView Map::view(const Roi& roi) const {
  const Roi r = resolve(roi);
  return ConstMapView(data() + std::size_t(r.y_begin) * width_ + r.x_begin, r.width(), r.height(), channels(),
                      width_, static_cast<std::ptrdiff_t>(pixel_count()));
}

Map Map::crop(const Roi& roi) const {
  const Roi r = resolve(roi);
  Map result(r.width(), r.height(), channel_names_);
  result.color_space_ = color_space_;
  result.unit_ = unit_;
  result.metadata_ = metadata_;
  result.file_pixel_types_ = file_pixel_types_;
  const ConstMapView source = view(r);
  for (int c = 0; c < channels(); ++c) {
    for (int y = 0; y < r.height(); ++y) {
      std::copy_n(source.row(y, c), r.width(), &result.at(0, y, c));
    }
  }
  return result;
}

Map Map::select_channels(const std::vector<std::string>& names) const {
  std::vector<int> indices;
  for (const auto& name : names)
    indices.push_back(channel(name));
  Map result(width_, height_, names);
  result.color_space_ = color_space_;
  result.unit_ = unit_;
  result.metadata_ = metadata_;
  for (std::size_t i = 0; i < indices.size(); ++i) {
    std::copy_n(plane(indices[i]), pixel_count(), result.plane(static_cast<int>(i)));
    if (!file_pixel_types_.empty()) result.file_pixel_types_.push_back(file_pixel_types_[indices[i]]);
  }
  return result;
}

}  // namespace perfuse::image
