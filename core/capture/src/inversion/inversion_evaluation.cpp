// inversion_evaluation.cpp — supersampled skin images, camera effects and error statistics for the
// inversion evaluation (docs/science.md §3, §2.2); the contract is in perfuse/capture/inversion_evaluation.h.
#include "perfuse/capture/inversion_evaluation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "../photo_degradation.h"
#include "perfuse/base/error.h"
#include "perfuse/base/quantile.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

SupersampledSkinImage supersampled_skin_image(const spectral::SkinLutAxes& axes, spectral::SkinModel model,
                                              const spectral::SkinParameters& skin,
                                              const spectral::CameraResponse& filters, int factor) {
  if (factor < 1)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--supersample must be >= 1, got {}", factor));
  spectral::SkinLutOptions options;
  options.model = model;
  options.melanin = axes.melanin, options.haemoglobin = axes.haemoglobin;
  options.melanin.count = factor * (axes.melanin.count - 1) + 1;
  options.haemoglobin.count = factor * (axes.haemoglobin.count - 1) + 1;
  options.grid = filters.curves[0].grid();
  const spectral::SkinReflectanceTable table = spectral::skin_reflectance_table(skin, options);
  SupersampledSkinImage out;
  out.photo = spectral::skin_lut(table, filters, filters.origin, "");
  out.photo.metadata().clear();
  out.melanin_axis = options.melanin, out.haemoglobin_axis = options.haemoglobin;
  const int W = out.photo.width(), H = out.photo.height();
  out.melanin = image::Map(W, H, {"melanin"});
  out.haemoglobin = image::Map(W, H, {"haemoglobin"});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      out.melanin.at(x, y, 0) = static_cast<float>(options.melanin.value(x));
      out.haemoglobin.at(x, y, 0) = static_cast<float>(options.haemoglobin.value(y));
    }
  return out;
}

namespace {

// Eq 3.12 noise on the RGGB mosaic of `photo` (R, G, B first), then bilinear demosaicing.
void mosaic_noise(image::Map& photo, double sigma_photon, double sigma_thermal, std::uint64_t seed) {
  const int W = photo.width(), H = photo.height();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  image::Map mosaic(W, H, {"raw"});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double i = photo.at(x, y, bayer_site_channel(BayerPattern::kRGGB, x, y));
      mosaic.at(x, y, 0) = static_cast<float>(i + sigma_photon * std::sqrt(std::max(i, 0.0)) * normal(rng) +
                                              sigma_thermal * normal(rng));
    }
  const image::Map rgb = demosaic_bilinear(mosaic, BayerPattern::kRGGB);
  std::copy(rgb.data(), rgb.data() + 3 * rgb.pixel_count(), photo.data());
}

}  // namespace

image::Map apply_camera_effect(const image::Map& photo, const CameraEffect& effect, double exposure,
                               const std::string& scratch) {
  if (!(exposure > 0))
    throw Error(ErrorCode::kInvalidArgument, fmt::format("exposure must be > 0, got {}", exposure));
  image::Map out = photo;
  const std::size_t n = out.pixel_count() * out.channels();
  float* v = out.data();
  for (std::size_t i = 0; i < n; ++i)
    v[i] = static_cast<float>(v[i] * exposure);
  if (effect.noise_photon > 0 || effect.noise_thermal > 0)
    mosaic_noise(out, effect.noise_photon, effect.noise_thermal, effect.seed);
  // Rounded to the photo's bit depth (8 under a JPEG), 16 bits included.
  out = detail::degrade_photo(std::move(out), effect.gamma, effect.gamma_delta,
                              effect.jpeg_quality > 0 ? 8 : std::max(effect.bits, 0), effect.jpeg_quality,
                              scratch);
  v = out.data();
  for (std::size_t i = 0; i < n; ++i)
    v[i] = static_cast<float>(v[i] / exposure);
  return out;
}

InversionErrors inversion_errors(const InversionMaps& maps, const image::Map& melanin_truth,
                                 const image::Map& haemoglobin_truth) {
  const int W = maps.melanin.width(), H = maps.melanin.height();
  if (melanin_truth.width() != W || melanin_truth.height() != H || haemoglobin_truth.width() != W ||
      haemoglobin_truth.height() != H)
    throw Error(ErrorCode::kInvalidArgument, "inversion_errors: truth maps of another size than the result");
  InversionErrors out;
  out.melanin = image::Map(W, H, {"melanin_error"}, NAN);
  out.haemoglobin = image::Map(W, H, {"haemoglobin_error"}, NAN);
  std::vector<double> m, h;
  std::size_t with_truth = 0, flagged = 0;
  for (std::size_t p = 0; p < maps.melanin.pixel_count(); ++p) {
    const double mt = melanin_truth.data()[p], ht = haemoglobin_truth.data()[p];
    if (!(mt > 0) || !(ht > 0)) continue;
    ++with_truth;
    if (maps.confidence.data()[p] < 1) {
      ++flagged;
      continue;
    }
    const double em = std::abs(maps.melanin.data()[p] - mt) / mt,
                 eh = std::abs(maps.haemoglobin.data()[p] - ht) / ht;
    out.melanin.data()[p] = static_cast<float>(em);
    out.haemoglobin.data()[p] = static_cast<float>(eh);
    m.push_back(em), h.push_back(eh);
  }
  out.melanin_median = quantile(m, 0.5), out.melanin_p95 = quantile(m, 0.95);
  out.haemoglobin_median = quantile(h, 0.5), out.haemoglobin_p95 = quantile(h, 0.95);
  out.flagged_fraction = with_truth ? static_cast<double>(flagged) / with_truth : 0;
  return out;
}

}  // namespace perfuse::capture
