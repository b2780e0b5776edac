#include "photo_degradation.h"

#include <algorithm>
#include <cmath>

#include "perfuse/image/io.h"

namespace perfuse::capture::detail {

image::Map degrade_photo(image::Map photo, bool gamma, double gamma_delta, int bits, int jpeg_quality,
                         const std::filesystem::path& jpeg) {
  float* v = photo.data();
  const std::size_t n = photo.pixel_count() * photo.channels();
  if (gamma) {
    for (std::size_t i = 0; i < n; ++i)
      v[i] = static_cast<float>(std::pow(std::pow(std::max(v[i], 0.0f), 1 / 2.2), 2.2 + gamma_delta));
  }
  if (bits > 0) {
    const double levels = std::pow(2.0, bits) - 1;
    for (std::size_t i = 0; i < n; ++i)
      v[i] = static_cast<float>(std::round(std::clamp<double>(v[i], 0, 1) * levels) / levels);
  }
  if (jpeg_quality > 0) {
    image::WriteOptions options;
    options.jpeg_quality = jpeg_quality;
    options.pixel_type = image::PixelType::kUInt8;
    photo.metadata().clear();
    image::write_map(photo, jpeg, options);
    photo = image::read_map(jpeg);
  }
  return photo;
}

}  // namespace perfuse::capture::detail
