// Raw frame development: dark subtraction, data-number scaling, bilinear demosaicing (docs/science.md §2.2,
// §2.3).
#include "perfuse/capture/raw_development.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/capture/dark_current.h"

namespace perfuse::capture {

namespace {

// Channel of each pixel of the top-left 2 × 2 block, [pattern][y & 1][x & 1].
constexpr int kSites[5][2][2] = {
    {{0, 0}, {0, 0}},  // mono: unused
    {{0, 1}, {1, 2}},  // RGGB
    {{1, 0}, {2, 1}},  // GRBG
    {{1, 2}, {0, 1}},  // GBRG
    {{2, 1}, {1, 0}},  // BGGR
};

bool starts_with(const std::string& text, const char* prefix) {
  return text.rfind(prefix, 0) == 0;
}

}  // namespace

BayerPattern bayer_pattern(const std::string& pixel_format) {
  if (starts_with(pixel_format, "Mono")) return BayerPattern::kMono;
  if (starts_with(pixel_format, "BayerRG")) return BayerPattern::kRGGB;
  if (starts_with(pixel_format, "BayerGR")) return BayerPattern::kGRBG;
  if (starts_with(pixel_format, "BayerGB")) return BayerPattern::kGBRG;
  if (starts_with(pixel_format, "BayerBG")) return BayerPattern::kBGGR;
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("pixel format \"{}\" is not a raw format this develops (expected MonoN or "
                          "Bayer{{RG,GR,GB,BG}}N)",
                          pixel_format));
}

const char* bayer_pattern_name(BayerPattern pattern) {
  switch (pattern) {
    case BayerPattern::kMono:
      return "mono";
    case BayerPattern::kRGGB:
      return "RGGB";
    case BayerPattern::kGRBG:
      return "GRBG";
    case BayerPattern::kGBRG:
      return "GBRG";
    case BayerPattern::kBGGR:
      return "BGGR";
  }
  return "?";
}

int bayer_site_channel(BayerPattern pattern, int x, int y) {
  return kSites[static_cast<int>(pattern)][y & 1][x & 1];
}

namespace {

// A W x H mosaic's samples and its pattern's site channels ([y & 1][x & 1]).
struct MosaicView {
  const float* samples;
  int W, H;
  const int (*sites)[2];
};

// Channel c at any pixel: its own sample, else the mean of the 3 × 3 neighbours inside the frame that
// carry the channel (what the border gets).
float neighbour_mean(const MosaicView& m, int x, int y, int c) {
  if (m.sites[y & 1][x & 1] == c) return m.samples[std::size_t(y) * m.W + x];
  double sum = 0;
  int count = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= m.W || ny >= m.H || m.sites[ny & 1][nx & 1] != c) continue;
      sum += m.samples[std::size_t(ny) * m.W + nx], ++count;
    }
  return static_cast<float>(count ? sum / count : 0);
}

// Inside, a channel missing at a site comes from whole classes of neighbours that share a parity: the
// two horizontal ones, the two vertical ones or the four diagonal ones. Per site parity and channel,
// which classes: the same sums in double as neighbour_mean (exact for 2–4 floats unless their exponents
// are more than 29 binary orders apart), so the same bits.
enum : int { kOwn = 1, kHorizontal = 2, kVertical = 4, kDiagonal = 8 };

struct NeighbourClasses {
  int of[2][2][3];  // [y & 1][x & 1][channel]
};

NeighbourClasses neighbour_classes(const int (*sites)[2]) {
  NeighbourClasses classes;
  for (int py = 0; py < 2; ++py)
    for (int px = 0; px < 2; ++px)
      for (int c = 0; c < 3; ++c)
        classes.of[py][px][c] = sites[py][px] == c ? kOwn
                                                   : (sites[py][px ^ 1] == c ? kHorizontal : 0) |
                                                         (sites[py ^ 1][px] == c ? kVertical : 0) |
                                                         (sites[py ^ 1][px ^ 1] == c ? kDiagonal : 0);
  return classes;
}

// Channel c of interior row y (0 < y < H − 1, W >= 3) into `out` (W values): the two end pixels by
// neighbour_mean; columns of one parity share their classes, one branch-free loop (stride 2) per parity.
void demosaic_interior_row(const MosaicView& m, const NeighbourClasses& classes, int y, int c, float* out) {
  const int W = m.W;
  const float* up = m.samples + std::size_t(y - 1) * W;
  const float* row = up + W;
  const float* down = row + W;
  out[0] = neighbour_mean(m, 0, y, c);
  out[W - 1] = neighbour_mean(m, W - 1, y, c);
  for (int parity = 0; parity < 2; ++parity) {
    const int k = classes.of[y & 1][parity][c];
    const int first = parity == 1 ? 1 : 2;
    if (k == kOwn) {
      for (int x = first; x < W - 1; x += 2)
        out[x] = row[x];
    } else if (k == kDiagonal) {
      for (int x = first; x < W - 1; x += 2)
        out[x] = static_cast<float>((double(up[x - 1]) + up[x + 1] + down[x - 1] + down[x + 1]) / 4);
    } else if (k == kVertical) {
      for (int x = first; x < W - 1; x += 2)
        out[x] = static_cast<float>((double(up[x]) + down[x]) / 2);
    } else if (k == kHorizontal) {
      for (int x = first; x < W - 1; x += 2)
        out[x] = static_cast<float>((double(row[x - 1]) + row[x + 1]) / 2);
    } else if (k == (kHorizontal | kVertical)) {  // green at a red or blue site
      for (int x = first; x < W - 1; x += 2)
        out[x] = static_cast<float>((double(up[x]) + down[x] + row[x - 1] + row[x + 1]) / 4);
    } else {  // no Bayer pattern gives another set; kept general all the same
      for (int x = first; x < W - 1; x += 2)
        out[x] = neighbour_mean(m, x, y, c);
    }
  }
}

}  // namespace

image::Map demosaic_bilinear(const image::Map& mosaic, BayerPattern pattern, int nthreads) {
  if (mosaic.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("demosaic: the mosaic has {} channels, expected one", mosaic.channels()));
  }
  if (pattern == BayerPattern::kMono)
    throw Error(ErrorCode::kInvalidArgument, "demosaic: a mono frame has no colour pattern");
  const int W = mosaic.width(), H = mosaic.height();
  image::Map rgb = image::Map::uninitialised(W, H, {"R", "G", "B"});  // every pixel is written below
  rgb.set_color_space(mosaic.color_space());
  rgb.metadata() = mosaic.metadata();
  const MosaicView view{mosaic.data(), W, H, kSites[static_cast<int>(pattern)]};
  const NeighbourClasses classes = neighbour_classes(view.sites);
  parallel_chunks(H, 16, nthreads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      if (y == 0 || y == H - 1 || W < 3) {  // the first and last rows (and narrow frames): all by neighbours
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c)
            rgb.at(x, y, c) = neighbour_mean(view, x, y, c);
        continue;
      }
      for (int c = 0; c < 3; ++c)
        demosaic_interior_row(view, classes, y, c, rgb.plane(c) + std::size_t(y) * W);
    }
  });
  return rgb;
}

image::Map develop_raw_frame(const image::Map& raw, const RawDevelopment& development,
                             const std::string& what) {
  if (raw.channels() != 1) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: {} channels, expected one (a raw frame: data numbers, mono or a Bayer mosaic)", what,
                    raw.channels()));
  }
  if (development.significant_bits < 1 || development.significant_bits > 16) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: significant_bits is {}, expected 1 … 16", what,
                                                         development.significant_bits));
  }
  BayerPattern pattern;
  try {
    pattern = bayer_pattern(development.pixel_format);
  } catch (const Error& error) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {}", what, error.what()));
  }
  const double levels = std::ldexp(1.0, development.significant_bits) - 1;
  image::Map frame(raw.width(), raw.height(), {"Y"});
  if (development.dark) {
    const image::Map& dark = *development.dark;
    if (dark.width() != raw.width() || dark.height() != raw.height()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{} is {} x {}, but its dark model is {} x {} (expected a model fitted from "
                              "frames of this camera and region)",
                              what, raw.width(), raw.height(), dark.width(), dark.height()));
    }
    double temperature = 0;
    if (development.temperature_c) {
      temperature = *development.temperature_c;
    } else {
      // Without a temperature only a temperature-independent model (S = 0) can be evaluated.
      for (int c = 0; c < dark.channels(); ++c) {
        const std::string& name = dark.channel_names()[c];
        if (name.size() < 6 || name.compare(name.size() - 6, 6, ".scale") != 0) continue;
        const float* scale = dark.plane(c);
        if (std::any_of(scale, scale + dark.pixel_count(), [](float s) { return s != 0.0f; })) {
          throw Error(ErrorCode::kInvalidArgument,
                      fmt::format("{}: the frame has no sensor temperature, but the dark model depends on it "
                                  "(its {} is not zero; expected a temperature in the manifest, or an "
                                  "average dark frame)",
                                  what, name));
        }
      }
    }
    const image::Map clean = subtract_dark_current(raw, dark, temperature);
    const float* in = clean.data();
    float* out = frame.data();
    for (std::size_t i = 0; i < frame.pixel_count(); ++i)
      out[i] = static_cast<float>(in[i] * 65535.0 / levels);
  } else {
    const float* in = raw.data();
    float* out = frame.data();
    for (std::size_t i = 0; i < frame.pixel_count(); ++i)
      out[i] = static_cast<float>(std::round(in[i] * 65535.0) / levels);
  }
  frame.set_color_space("Raw");
  if (pattern == BayerPattern::kMono) return frame;
  return demosaic_bilinear(frame, pattern, development.nthreads);
}

}  // namespace perfuse::capture
