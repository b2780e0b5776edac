// perfuse/image/map.h — the planar float image every part of Perfuse passes around.
//
// A Map is W × H × C float32 values stored plane by plane (channel c, row y, column x at
// data()[(c * H + y) * W + x]), with a name per channel, a colour-space tag (an OpenColorIO space name,
// "Raw" for data such as melanin fractions), a unit tag ("volume fraction", "mm^-1", "" when none) and
// the file metadata it was read with. Views (MapView) address a region of interest without copying.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace perfuse::image {

// Pixel types of files; a Map is always float32 in memory.
enum class PixelType { kFloat, kHalf, kUInt16, kUInt8 };
const char* pixel_type_name(PixelType type);  // "float", "half", "uint16", "uint8"

// A half-open pixel rectangle [x_begin, x_end) × [y_begin, y_end). The default Roi means "the whole map".
struct Roi {
  int x_begin = 0, x_end = 0, y_begin = 0, y_end = 0;
  static Roi all() { return {}; }
  bool defined() const { return x_end > x_begin || y_end > y_begin; }
  int width() const { return x_end - x_begin; }
  int height() const { return y_end - y_begin; }
};

// One file attribute, kept with its OpenImageIO type name ("string", "float", "int", "matrix",
// "float[8]", ...) and its bytes, so metadata round-trips exactly. Strings hold their characters.
struct MetadataValue {
  std::string type;
  std::vector<unsigned char> bytes;

  static MetadataValue from_string(std::string_view text);
  static MetadataValue from_float(float value);
  static MetadataValue from_int(int value);
  std::string to_string() const;  // human-readable form of any type
};
using Metadata = std::map<std::string, MetadataValue>;

// A non-owning view of a region of a Map's planes; T is float or const float.
template <class T>
class BasicMapView {
 public:
  BasicMapView() = default;
  BasicMapView(T* origin, int width, int height, int channels, std::ptrdiff_t row_stride,
               std::ptrdiff_t plane_stride)
      : origin_(origin),
        width_(width),
        height_(height),
        channels_(channels),
        row_stride_(row_stride),
        plane_stride_(plane_stride) {}

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  T& at(int x, int y, int c) const { return origin_[c * plane_stride_ + y * row_stride_ + x]; }
  T* row(int y, int c) const { return origin_ + c * plane_stride_ + y * row_stride_; }
  // A sub-region, in this view's coordinates.
  BasicMapView sub(const Roi& roi) const {
    return BasicMapView(origin_ + roi.y_begin * row_stride_ + roi.x_begin, roi.width(), roi.height(),
                        channels_, row_stride_, plane_stride_);
  }

 private:
  T* origin_ = nullptr;
  int width_ = 0, height_ = 0, channels_ = 0;
  std::ptrdiff_t row_stride_ = 0, plane_stride_ = 0;
};
using MapView = BasicMapView<float>;
using ConstMapView = BasicMapView<const float>;

class Map {
 public:
  Map() = default;
  // A map filled with `fill`. Throws Error(kInvalidArgument) for a non-positive size, no channels,
  // or an empty or repeated channel name.
  Map(int width, int height, std::vector<std::string> channel_names, float fill = 0.0f);
  // A map whose pixels are left unset, for an op that writes every one of them (in parallel, so the
  // memory is first touched by the threads that fill it, not zeroed by one). Same checks as above.
  static Map uninitialised(int width, int height, std::vector<std::string> channel_names);

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return static_cast<int>(channel_names_.size()); }
  std::size_t pixel_count() const { return static_cast<std::size_t>(width_) * height_; }
  bool empty() const { return pixels_.empty(); }

  const std::vector<std::string>& channel_names() const { return channel_names_; }
  void set_channel_name(int channel, std::string name);
  // The index of a channel, or -1.
  int find_channel(std::string_view name) const;
  // The index of a channel; throws Error(kChannelNotFound) naming it and listing the map's channels.
  int channel(std::string_view name) const;

  const std::string& color_space() const { return color_space_; }
  void set_color_space(std::string color_space) { color_space_ = std::move(color_space); }
  const std::string& unit() const { return unit_; }
  void set_unit(std::string unit) { unit_ = std::move(unit); }
  Metadata& metadata() { return metadata_; }
  const Metadata& metadata() const { return metadata_; }
  // Per channel, the pixel type of the file this map was read from (empty for a map made in memory);
  // writers use it when no type is asked for, so read-then-write keeps half as half.
  const std::vector<PixelType>& file_pixel_types() const { return file_pixel_types_; }
  void set_file_pixel_types(std::vector<PixelType> types);

  float* data() { return pixels_.data(); }
  const float* data() const { return pixels_.data(); }
  float* plane(int channel) { return pixels_.data() + channel * pixel_count(); }
  const float* plane(int channel) const { return pixels_.data() + channel * pixel_count(); }
  float& at(int x, int y, int channel) { return pixels_[(channel * std::size_t(height_) + y) * width_ + x]; }
  float at(int x, int y, int channel) const {
    return pixels_[(channel * std::size_t(height_) + y) * width_ + x];
  }

  // Views of a region (the whole map by default). Throws Error(kInvalidArgument) for a region that is
  // not inside the map.
  MapView view(const Roi& roi = {});
  ConstMapView view(const Roi& roi = {}) const;
  // Copies of a region or a set of channels (in the order given), keeping tags and metadata.
  Map crop(const Roi& roi) const;
  Map select_channels(const std::vector<std::string>& names) const;

  // Resolves the default Roi to the whole map and validates any other.
  Roi resolve(const Roi& roi) const;

 private:
  int width_ = 0, height_ = 0;
  std::vector<std::string> channel_names_;
  // Value-initialising allocations are zero-filled, resize() of an uninitialised() map is not.
  template <class T>
  struct DefaultInitAllocator : std::allocator<T> {
    template <class U>
    struct rebind {
      using other = DefaultInitAllocator<U>;
    };
    using std::allocator<T>::allocator;
    template <class U>
    void construct(U* p) noexcept {
      ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
      ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
  };
  struct Unset {};
  Map(int width, int height, std::vector<std::string> channel_names, Unset);

  std::vector<float, DefaultInitAllocator<float>> pixels_;
  std::string color_space_ = "Raw";
  std::string unit_;
  Metadata metadata_;
  std::vector<PixelType> file_pixel_types_;
};

}  // namespace perfuse::image
