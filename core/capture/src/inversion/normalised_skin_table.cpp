// normalised_skin_table.cpp — the skin LUT in normalised colour coordinates (docs/science.md §3); the
// contract is in perfuse/capture/skin_inversion.h.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/capture/skin_inversion.h"

namespace perfuse::capture {

Normalisation parse_normalisation(std::string_view text) {
  if (text == "spherical") return Normalisation::kSpherical;
  if (text == "cotton") return Normalisation::kCotton;
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("--normalise must be spherical or cotton, got \"{}\"", text));
}

InversionMethod parse_inversion_method(std::string_view text) {
  if (text == "mesh") return InversionMethod::kMesh;
  if (text == "natural") return InversionMethod::kNatural;
  if (text == "nearest") return InversionMethod::kNearest;
  if (text == "bilinear") return InversionMethod::kBilinear;
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("--method must be mesh, natural, nearest or bilinear, got \"{}\"", text));
}

const char* normalisation_name(Normalisation normalisation) {
  return normalisation == Normalisation::kSpherical ? "spherical" : "cotton";
}

const char* inversion_method_name(InversionMethod method) {
  switch (method) {
    case InversionMethod::kMesh:
      return "mesh";
    case InversionMethod::kNatural:
      return "natural";
    case InversionMethod::kNearest:
      return "nearest";
    case InversionMethod::kBilinear:
      return "bilinear";
  }
  return "?";
}

namespace {

std::array<double, 3> normalised(std::array<double, 3> v) {
  const double length = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / length, v[1] / length, v[2] / length};
}

std::string metadata_string(const image::Map& map, const char* key) {
  const auto it = map.metadata().find(key);
  return it == map.metadata().end() ? std::string() : it->second.to_string();
}

}  // namespace

NormalisedSkinTable::NormalisedSkinTable(const image::Map& lut, Normalisation normalisation,
                                         std::string_view source)
    : normalisation_(normalisation), axes_(spectral::skin_lut_axes(lut, source)) {
  std::array<int, 3> channel{};
  const char* names[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c) {
    channel[c] = lut.find_channel(names[c]);
    if (channel[c] < 0) {
      throw Error(ErrorCode::kChannelNotFound,
                  fmt::format("{}: no channel {} (a skin LUT has R, G, B)", source, names[c]));
    }
  }
  camera_ = metadata_string(lut, "perfuse:Camera");
  light_ = metadata_string(lut, "perfuse:Light");
  const int M = lut.width(), H = lut.height();
  rgb_.resize(std::size_t(M) * H);
  std::array<double, 3> mean{};
  for (int h = 0; h < H; ++h)
    for (int m = 0; m < M; ++m) {
      auto& k = rgb_[std::size_t(h) * M + m];
      for (int c = 0; c < 3; ++c) {
        k[c] = lut.at(m, h, channel[c]);
        if (!std::isfinite(k[c]) || k[c] < 0) {
          throw Error(ErrorCode::kInvalidArgument,
                      fmt::format("{}: cell (melanin {}, haemoglobin {}) channel {} is {}: expected a finite "
                                  "value >= 0",
                                  source, m, h, names[c], k[c]));
        }
      }
      const auto u = normalised({k[0], k[1], k[2]});
      for (int c = 0; c < 3; ++c)
        mean[c] += std::isfinite(u[c]) ? u[c] : 0;
    }
  if (normalisation == Normalisation::kSpherical) {
    // Tangent plane at the table's mean direction: x towards blue, y = centre × x.
    centre_ = normalised(mean);
    std::array<double, 3> towards = {0, 0, 1};
    if (centre_[2] > 0.95) towards = {1, 0, 0};
    const double along = towards[0] * centre_[0] + towards[1] * centre_[1] + towards[2] * centre_[2];
    axis_x_ = normalised(
        {towards[0] - along * centre_[0], towards[1] - along * centre_[1], towards[2] - along * centre_[2]});
    axis_y_ = {centre_[1] * axis_x_[2] - centre_[2] * axis_x_[1],
               centre_[2] * axis_x_[0] - centre_[0] * axis_x_[2],
               centre_[0] * axis_x_[1] - centre_[1] * axis_x_[0]};
  }
  points_.resize(rgb_.size());
  for (int h = 0; h < H; ++h)
    for (int m = 0; m < M; ++m) {
      const auto& k = rgb_[std::size_t(h) * M + m];
      auto& p = points_[std::size_t(h) * M + m];
      if (!normalise(k[0], k[1], k[2], &p[0], &p[1])) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: cell (melanin {}, haemoglobin {}) has no {} colour (RGB {}, {}, {})",
                                source, m, h, normalisation_name(normalisation), k[0], k[1], k[2]));
      }
    }
}

std::array<double, 3> NormalisedSkinTable::rgb(double melanin_index, double haemoglobin_index) const {
  const int M = melanin_count(), H = haemoglobin_count();
  const double x = std::clamp(melanin_index, 0.0, M - 1.0), y = std::clamp(haemoglobin_index, 0.0, H - 1.0);
  const int i = std::min(static_cast<int>(x), M - 2), j = std::min(static_cast<int>(y), H - 2);
  const double s = x - i, t = y - j;
  const auto& a = rgb_[std::size_t(j) * M + i];
  const auto& b = rgb_[std::size_t(j) * M + i + 1];
  const auto& c = rgb_[std::size_t(j + 1) * M + i];
  const auto& d = rgb_[std::size_t(j + 1) * M + i + 1];
  std::array<double, 3> out{};
  for (int k = 0; k < 3; ++k)
    out[k] = (1 - s) * (1 - t) * a[k] + s * (1 - t) * b[k] + (1 - s) * t * c[k] + s * t * d[k];
  return out;
}

double NormalisedSkinTable::rgb_length(double melanin_index, double haemoglobin_index) const {
  const auto k = rgb(melanin_index, haemoglobin_index);
  return std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
}

}  // namespace perfuse::capture
