// perfuse/capture/raw_development.h — a recorded raw frame to a linear image (docs/science.md §2.2, §2.3).
//
// The recorder stores the sensor's data numbers unscaled in 16-bit TIFFs (raw_tiff.h); image::read_map
// normalises them by 65535. Developing a frame: subtract the dark model of `perfuse dark fit`
// (dark_current.h; fitted from frames read the same way, so in the same DN / 65535 units) at the frame's
// sensor temperature, scale so that 2^significant_bits − 1 data numbers are 1, and demosaic a Bayer
// mosaic bilinearly (the pattern is named by the GenICam pixel format: BayerRG…, BayerGR…, BayerGB…,
// BayerBG…); a mono frame becomes one channel "Y". The result is linear camera RGB (colour space "Raw").
//
// Errors throw perfuse::Error naming `what` (the frame's file, usually) and what was expected.
#pragma once

#include <optional>
#include <string>

#include "perfuse/image/map.h"

namespace perfuse::capture {

// The colour filter layout of a sensor, named by its top-left 2 × 2 block read row by row.
enum class BayerPattern { kMono, kRGGB, kGRBG, kGBRG, kBGGR };

// "Mono8" … "Mono16" → kMono; "BayerRG12" → kRGGB, "BayerGR…" → kGRBG, "BayerGB…" → kGBRG,
// "BayerBG…" → kBGGR. Throws Error(kInvalidArgument) for any other format, listing those it knows.
BayerPattern bayer_pattern(const std::string& pixel_format);
const char* bayer_pattern_name(BayerPattern pattern);  // "mono", "RGGB", "GRBG", "GBRG", "BGGR"

// The channel (0 R, 1 G, 2 B) that mosaic pixel (x, y) samples under a Bayer `pattern` (not kMono).
int bayer_site_channel(BayerPattern pattern, int x, int y);

// Bilinear demosaicing of a one-channel W × H `mosaic` into channels R, G, B (W × H each). Each pixel
// keeps its own sample; each missing channel is the mean of the pixels of the 3 × 3 neighbourhood
// (inside the image) that sample it — 4 for G, 2 or 4 for R and B — summed in double precision. A field
// linear in x and y is therefore reproduced exactly away from the one-pixel border. The colour space and
// metadata of `mosaic` are kept. Throws Error(kInvalidArgument) for a map with more than one channel or
// for kMono.
image::Map demosaic_bilinear(const image::Map& mosaic, BayerPattern pattern, int nthreads = 0);

struct RawDevelopment {
  std::string pixel_format = "Mono16";  // GenICam name: the Bayer pattern, or mono
  int significant_bits = 16;            // 1 … 16: 2^bits − 1 data numbers develop to 1
  const image::Map* dark = nullptr;     // `perfuse dark fit`'s model (NAME.scale, NAME.bias), or none
  std::optional<double> temperature_c;  // the frame's sensor temperature, for the dark model
  int nthreads = 0;
};

// `raw`: one raw frame as image::read_map gives it (one channel, data numbers / 65535). Returns the
// developed linear frame: R, G, B (Bayer) or Y (mono), 1 = 2^significant_bits − 1 data numbers, colour
// space "Raw". Without a dark model the data numbers are taken as the integers they are stored as
// (round(65535 · value)), so a developed sample is exactly DN / (2^bits − 1) in float. With one, the
// frame is `subtract_dark_current(raw, dark, temperature)` (clamped at 0) before scaling; a frame
// without a temperature is an error unless every scale of the model is zero (an average dark frame).
// The file metadata of `raw` (TIFF tags) is not carried over: the caller names the source.
// Throws Error(kInvalidArgument) naming `what` for a frame with more than one channel, bits outside
// 1 … 16, an unknown pixel format, a dark model of another size, or the missing temperature.
image::Map develop_raw_frame(const image::Map& raw, const RawDevelopment& development,
                             const std::string& what);

}  // namespace perfuse::capture
