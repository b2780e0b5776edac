// A synthetic skin photo: exact Kubelka–Munk per pixel, Eq 3.6, shading, Eq 3.12 noise, n bits.
#include "perfuse/capture/skin_photo_simulation.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/spectral/kubelka_munk.h"

namespace perfuse::capture {

namespace {

void check_map(const image::Map& map, const image::Map& reference, const char* name) {
  if (map.channels() != 1) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("simulate skin: the {} map must have one channel, it has {}", name, map.channels()));
  }
  if (map.width() != reference.width() || map.height() != reference.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("simulate skin: the {} map is {} x {}, the melanin map {} x {}", name,
                            map.width(), map.height(), reference.width(), reference.height()));
  }
}

}  // namespace

image::Map simulate_skin_photo(const image::Map& melanin, const image::Map& haemoglobin,
                               const image::Map* shading, const spectral::SkinParameters& skin,
                               const spectral::CameraResponse& filters, const SkinPhotoOptions& options,
                               int nthreads) {
  check_map(melanin, melanin, "melanin");
  check_map(haemoglobin, melanin, "haemoglobin");
  if (shading) check_map(*shading, melanin, "shading");
  if (options.bits < 1 || options.bits > 16) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("simulate skin: bits must be 1…16, got {}", options.bits));
  }
  if (!(options.exposure > 0) || !(options.noise_photon >= 0) || !(options.noise_thermal >= 0)) {
    throw Error(ErrorCode::kInvalidArgument, "simulate skin: exposure must be > 0 and noise sigmas >= 0");
  }
  skin.validate();
  const int W = melanin.width(), H = melanin.height();
  const std::size_t pixels = melanin.pixel_count();
  for (std::size_t p = 0; p < pixels; ++p) {
    for (const auto& [map, name] : {std::pair{&melanin, "melanin"}, std::pair{&haemoglobin, "haemoglobin"}}) {
      const float v = map->data()[p];
      if (!std::isnan(v) && !(v >= 0 && v <= 1)) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("simulate skin: {} at pixel ({}, {}) is {}, expected a fraction in [0, 1]",
                                name, p % W, p / W, v));
      }
    }
  }
  const spectral::WavelengthGrid grid = filters.curves[1].grid();
  // White diffuser's G: the scale of the skin LUT.
  double white = 0;
  for (int l = 0; l < grid.size(); ++l)
    white += filters.curves[1][l] * grid.step_nm();
  if (!(white > 0)) throw Error(ErrorCode::kInvalidArgument, "simulate skin: the green filter curve is zero");

  image::Map photo(W, H, {"R", "G", "B"});
  photo.set_color_space("Raw");
  parallel_chunks(H, 4, nthreads, [&](int y0, int y1) {
    spectral::SkinParameters params = skin;
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t p = std::size_t(y) * W + x;
        const float m = melanin.data()[p], h = haemoglobin.data()[p];
        if (std::isnan(m) || std::isnan(h)) continue;  // outside the subject: black
        params.melanin_fraction = m;
        params.blood_fraction = h;
        const spectral::Spectrum r = spectral::kubelka_munk_reflectance(params, grid);
        const std::array<double, 3> rgb = spectral::camera_rgb(r, filters);
        const double s = options.exposure * (shading ? shading->data()[p] : 1.0) / white;
        for (int c = 0; c < 3; ++c)
          photo.plane(c)[p] = static_cast<float>(rgb[c] * s);
      }
  });
  // Eq 3.12 noise per sample (sequential: one seed gives one photo whatever the threads), then n bits.
  std::mt19937_64 random(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const bool noisy = options.noise_photon > 0 || options.noise_thermal > 0;
  const double levels = double((1u << options.bits) - 1);
  for (std::size_t i = 0; i < pixels * 3; ++i) {
    double value = photo.data()[i];
    if (noisy) {
      value += normal(random) * options.noise_photon * std::sqrt(std::max(value, 0.0)) +
               normal(random) * options.noise_thermal;
    }
    photo.data()[i] = static_cast<float>(std::round(std::clamp(value, 0.0, 1.0) * levels) / levels);
  }
  photo.metadata()["perfuse:Kind"] = image::MetadataValue::from_string("skin_photo");  // base/file_kind.h
  photo.metadata()["perfuse:SkinParameters"] = image::MetadataValue::from_string(skin.to_string(false));
  return photo;
}

}  // namespace perfuse::capture
