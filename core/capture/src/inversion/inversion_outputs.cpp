// inversion_outputs.cpp — the pixel type and compression of each inversion map (docs/inversion.md,
// "Outputs": the table these defaults come from).
#include "perfuse/capture/inversion_outputs.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

bool is_confidence(const std::string& channel) {
  return channel == "confidence";
}

void check_kind(const std::string& channel) {
  if (channel == "melanin" || channel == "haemoglobin" || channel == "shading" || channel == "irradiance" ||
      is_confidence(channel))
    return;
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("inversion map \"{}\": expected melanin, haemoglobin, shading, irradiance or "
                          "confidence",
                          channel));
}

}  // namespace

std::string inversion_compression(const std::string& channel) {
  check_kind(channel);
  // Measured (docs/inversion.md, "Outputs"): on noisy float maps zip saves under a tenth of the bytes
  // for several times the write; the confidence map's integer channels and half confidence shrink.
  return is_confidence(channel) ? "zips" : "none";
}

image::WriteOptions inversion_write_options(const std::string& channel, const std::string& compression,
                                            const std::string& what) {
  check_kind(channel);
  image::WriteOptions options;
  options.pixel_type = is_confidence(channel) ? image::PixelType::kHalf : image::PixelType::kFloat;
  if (compression.empty()) {
    options.compression = inversion_compression(channel);
  } else {
    image::check_exr_compression(compression, what, true);
    options.compression = compression;
  }
  return options;
}

}  // namespace perfuse::capture
