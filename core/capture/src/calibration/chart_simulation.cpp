// A synthetic chart photo: Eq 3.6 per patch, a perspective, uneven illumination, Eq 3.12 noise, n bits.
#include "perfuse/capture/chart_simulation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <fmt/format.h>

#include "../photo_degradation.h"
#include "perfuse/base/error.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

namespace {

void check_options(const ChartPhotoOptions& o) {
  auto fail = [](const std::string& what) {
    throw Error(ErrorCode::kInvalidArgument, "simulate chart: " + what);
  };
  if (o.patch_pitch_px < 8) fail(fmt::format("patch pitch must be >= 8 pixels, got {}", o.patch_pitch_px));
  if (!(o.patch_fraction > 0 && o.patch_fraction <= 1)) fail("patch fraction must be in (0, 1]");
  if (!(o.perspective >= 0 && o.perspective < 0.8)) fail("perspective must be in [0, 0.8)");
  if (!(o.illumination_falloff >= 0 && o.illumination_falloff_vertical >= 0 &&
        o.illumination_falloff + o.illumination_falloff_vertical < 1))
    fail("illumination falloffs must be >= 0 with a sum below 1");
  if (!(o.exposure > 0)) fail("exposure must be > 0");
  if (o.bits < 1 || o.bits > 16) fail(fmt::format("bits must be 1..16, got {}", o.bits));
  if (!(o.noise_photon >= 0) || !(o.noise_thermal >= 0)) fail("noise sigmas must be >= 0");
}

// Patch RGB (Eq 3.6, #patches) and the surround's through camera x light, and the brightest channel of
// the brightest patch (the exposure's reference). Fails when the camera sees no patch.
struct ChartColours {
  std::vector<std::array<double, 3>> patch_rgb;
  double brightest = 0;
  std::array<double, 3> surround_rgb{};
};

ChartColours chart_colours(const Chart& chart, const spectral::CameraResponse& filters,
                           const ChartPhotoOptions& options) {
  ChartColours colours;
  for (const auto& reflectance : chart.reflectances) {
    colours.patch_rgb.push_back(spectral::camera_rgb(reflectance, filters));
    for (double v : colours.patch_rgb.back())
      colours.brightest = std::max(colours.brightest, v);
  }
  if (!(colours.brightest > 0))
    throw Error(ErrorCode::kInvalidArgument, "simulate chart: the camera sees no patch (all zero)");
  colours.surround_rgb =
      spectral::camera_rgb(spectral::Spectrum(chart.grid(), options.surround_reflectance), filters);
  return colours;
}

// The photo's size (pixels) and the board's corners (grid units, `border` patches round the patches) to
// the photo, the left edge shortened by the perspective; both ways.
struct ChartGeometry {
  int width = 0, height = 0;
  double border = 0.25;
  Homography to_photo, to_chart;
};

ChartGeometry chart_geometry(const Chart& chart, const ChartPhotoOptions& options) {
  ChartGeometry geometry;
  const int pitch = options.patch_pitch_px;
  const int width = (chart.columns + 2) * pitch, height = (chart.rows + 2) * pitch;
  const double border = geometry.border, inset = 0.5 * options.perspective * chart.rows * pitch;
  const std::array<Point2, 4> board = {Point2{-border, -border}, Point2{chart.columns + border, -border},
                                       Point2{chart.columns + border, chart.rows + border},
                                       Point2{-border, chart.rows + border}};
  const double left = pitch * (1 - border), right = width - pitch * (1 - border);
  const double top = pitch * (1 - border), bottom = height - pitch * (1 - border);
  const std::array<Point2, 4> photo_board = {Point2{left, top + inset}, Point2{right, top},
                                             Point2{right, bottom}, Point2{left, bottom - inset}};
  geometry.width = width, geometry.height = height;
  geometry.to_photo = homography(board, photo_board);
  geometry.to_chart = geometry.to_photo.inverse();
  return geometry;
}

// Irradiance at a photo position (pixels): a light to one side, quadratic falloff from an off-centre
// point (1 − falloff at the far edge), and optionally a vertical falloff (which a chart with neutral
// patches in one row cannot see).
struct ChartIrradiance {
  double cx, cy, x_far, y_far, falloff, falloff_vertical;

  double operator()(double x, double y) const {
    return 1 - falloff * std::pow((x - cx) / x_far, 2) - falloff_vertical * std::pow((y - cy) / y_far, 2);
  }
};

ChartIrradiance chart_irradiance(const ChartGeometry& geometry, const ChartPhotoOptions& options) {
  const double cx = 0.35 * geometry.width, cy = 0.4 * geometry.height;
  return {cx,
          cy,
          std::max(cx, geometry.width - cx),
          std::max(cy, geometry.height - cy),
          options.illumination_falloff,
          options.illumination_falloff_vertical};
}

// The noiseless photo (R, G, B, Raw): patches, the board's surround, half the surround off the board.
image::Map render_chart(const Chart& chart, const ChartColours& colours, const ChartGeometry& geometry,
                        const ChartIrradiance& irradiance, const ChartPhotoOptions& options) {
  const int width = geometry.width, height = geometry.height;
  const double border = geometry.border;
  image::Map image(width, height, {"R", "G", "B"});
  image.set_color_space("Raw");
  const double half_patch = 0.5 * options.patch_fraction;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const Point2 g = geometry.to_chart.apply({x + 0.5, y + 0.5});
      const int column = static_cast<int>(std::floor(g.x)), row = static_cast<int>(std::floor(g.y));
      const std::array<double, 3>* rgb = nullptr;
      if (column >= 0 && column < chart.columns && row >= 0 && row < chart.rows &&
          std::abs(g.x - column - 0.5) <= half_patch && std::abs(g.y - row - 0.5) <= half_patch)
        rgb = &colours.patch_rgb[row * chart.columns + column];
      const bool on_board =
          g.x >= -border && g.x <= chart.columns + border && g.y >= -border && g.y <= chart.rows + border;
      const double e = irradiance(x + 0.5, y + 0.5) * options.exposure / colours.brightest;
      for (int c = 0; c < 3; ++c) {
        const double value = (rgb        ? (*rgb)[c]
                              : on_board ? colours.surround_rgb[c]
                                         : 0.5 * colours.surround_rgb[c]) *
                             e;
        image.at(x, y, c) = static_cast<float>(value);
      }
    }
  return image;
}

// Eq 3.12 noise, n = N(0, σp) · sqrt(i) + N(0, σt), on each RGB sample or on the RGGB mosaic (then
// demosaiced), and quantisation to options.bits. Returns the SNR, 20 log10(mean signal / std noise) over
// the samples that got noise (infinite without noise).
double add_sensor_noise(image::Map& image, const ChartPhotoOptions& options) {
  const int width = image.width(), height = image.height();
  std::mt19937_64 random(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double levels = std::pow(2.0, options.bits) - 1;
  const bool noisy = options.noise_photon > 0 || options.noise_thermal > 0;
  double signal_sum = 0, noise_squares = 0;
  std::int64_t samples = 0;
  auto sensor_value = [&](double value) {
    if (noisy) {
      const double noise = normal(random) * options.noise_photon * std::sqrt(std::max(value, 0.0)) +
                           normal(random) * options.noise_thermal;
      signal_sum += value, noise_squares += noise * noise, ++samples;
      value += noise;
    }
    return std::round(std::clamp(value, 0.0, 1.0) * levels) / levels;
  };
  if (!options.bayer) {
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
          image.at(x, y, c) = static_cast<float>(sensor_value(image.at(x, y, c)));
  } else {
    image::Map mosaic(width, height, {"raw"});
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        mosaic.at(x, y, 0) =
            static_cast<float>(sensor_value(image.at(x, y, bayer_site_channel(BayerPattern::kRGGB, x, y))));
    const image::Map rgb = demosaic_bilinear(mosaic, BayerPattern::kRGGB);
    std::copy(rgb.data(), rgb.data() + 3 * rgb.pixel_count(), image.data());
  }
  return samples > 0 && noise_squares > 0
             ? 20 * std::log10((signal_sum / samples) / std::sqrt(noise_squares / samples))
             : std::numeric_limits<double>::infinity();
}

}  // namespace

ChartPhoto simulate_chart_photo(const Chart& chart, const spectral::CameraResponse& filters,
                                const ChartPhotoOptions& options) {
  check_options(options);
  if (filters.curves[0].grid() != chart.grid())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("simulate chart: the camera is on {} but the chart on {}",
                            filters.curves[0].grid().to_string(), chart.grid().to_string()));
  const ChartColours colours = chart_colours(chart, filters, options);
  const ChartGeometry geometry = chart_geometry(chart, options);
  const ChartIrradiance irradiance = chart_irradiance(geometry, options);
  ChartPhoto photo;
  photo.image = render_chart(chart, colours, geometry, irradiance, options);
  photo.snr_db = add_sensor_noise(photo.image, options);
  // Where the four corner patches' centres and every patch's irradiance are in the photo.
  const std::array<Point2, 4> corners = {Point2{0.5, 0.5}, Point2{chart.columns - 0.5, 0.5},
                                         Point2{chart.columns - 0.5, chart.rows - 0.5},
                                         Point2{0.5, chart.rows - 0.5}};
  for (int i = 0; i < 4; ++i)
    photo.corner_centres[i] = geometry.to_photo.apply(corners[i]);
  for (int r = 0; r < chart.rows; ++r)
    for (int c = 0; c < chart.columns; ++c) {
      const Point2 centre = geometry.to_photo.apply({c + 0.5, r + 0.5});
      photo.irradiance.push_back(irradiance(centre.x, centre.y));
    }
  return photo;
}

image::Map degrade_chart_photo(const image::Map& photo, const ChartDegradation& degradation,
                               const std::filesystem::path& jpeg) {
  const int bits = degradation.jpeg_quality > 0 ? 8 : degradation.bits;
  if (bits < 1 || bits > 16)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("chart degradation: bits must be 1..16, got {}", degradation.bits));
  if (degradation.jpeg_quality < 0 || degradation.jpeg_quality > 100)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("chart degradation: JPEG quality must be 1..100 (0: none), got {}",
                            degradation.jpeg_quality));
  if (degradation.jpeg_quality > 0 && jpeg.empty())
    throw Error(ErrorCode::kInvalidArgument, "chart degradation: a JPEG round trip needs a file path");
  // 16 bits is the photo as simulated (no rounding); a JPEG is 8 bit.
  return detail::degrade_photo(photo, degradation.gamma, degradation.gamma_delta, bits < 16 ? bits : 0,
                               degradation.jpeg_quality, jpeg);
}

}  // namespace perfuse::capture
