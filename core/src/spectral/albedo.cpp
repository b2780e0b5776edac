// albedo.cpp — forward albedo for lookdev; the contract is in perfuse/spectral/albedo.h.
#include "perfuse/spectral/albedo.h"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/spectral/tristimulus.h"

namespace perfuse::spectral {

namespace {

// The white of the config's "CIE XYZ D65": Rec.709 (1, 1, 1) through IEC 61966-2-1's matrix.
constexpr double kD65WhiteXyz[3] = {0.950455927, 1.0, 1.089057751};

}  // namespace

image::Map albedo_lut(const SkinReflectanceTable& table, std::string_view working_space,
                      const color::Config& config) {
  const std::string space = config.resolve(working_space);
  if (config.is_data(space)) {
    throw Error(
        ErrorCode::kColorSpace,
        fmt::format("--space \"{}\" is a data space; albedo needs a colour working space", working_space));
  }
  const WavelengthGrid& grid = table.grid;
  const Spectrum d65 = light_spectrum("D65", grid);
  const SpectralTable& observer = builtin_spectral_table("cie1931_2deg_observer");
  const Spectrum cmf[3] = {observer.resampled("xbar", grid), observer.resampled("ybar", grid),
                           observer.resampled("zbar", grid)};
  // Per channel: weights L x̄ / Σ L ȳ, scaled so a white reflector lands on the D65 white exactly.
  const std::array<double, 3> white = tristimulus_xyz(Spectrum(grid, 1.0), d65);
  std::vector<double> weight[3];
  double white_y = 0;
  for (int l = 0; l < grid.size(); ++l)
    white_y += d65[l] * cmf[1][l];
  for (int c = 0; c < 3; ++c) {
    weight[c].resize(grid.size());
    for (int l = 0; l < grid.size(); ++l)
      weight[c][l] = d65[l] * cmf[c][l] / white_y * (kD65WhiteXyz[c] / white[c]);
  }
  image::Map map = project_table(table, {weight[0].data(), weight[1].data(), weight[2].data()}, 1.0);
  map.set_color_space(config.resolve("CIE XYZ D65"));
  color::transform(map, "", space, config);
  map.set_unit("albedo (diffuse reflectance)");
  image::Metadata& meta = map.metadata();
  // What the file is (perfuse/base/file_kind.h): `rig build --albedo-lut` takes only this kind.
  meta["perfuse:Kind"] = image::MetadataValue::from_string("albedo_lut");
  meta["perfuse:Model"] = image::MetadataValue::from_string(skin_model_name(table.model));
  meta["perfuse:SkinParameters"] = image::MetadataValue::from_string(table.skin.to_string(false));
  meta["perfuse:MelaninAxis"] = image::MetadataValue::from_string(table.melanin.to_string());
  meta["perfuse:HaemoglobinAxis"] = image::MetadataValue::from_string(table.haemoglobin.to_string());
  meta["perfuse:Wavelengths"] = image::MetadataValue::from_string(grid.to_string() + " nm");
  meta["perfuse:Illuminant"] =
      image::MetadataValue::from_string("D65 (CIE 015:2018), CIE 1931 2-degree observer");
  return map;
}

image::Map albedo(const image::Map& melanin, const image::Map& haemoglobin, const image::Map& lut,
                  const LutAxis& melanin_axis, const LutAxis& haemoglobin_axis, int nthreads) {
  if (melanin.channels() != 1 || haemoglobin.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                "albedo: melanin and haemoglobin maps must have one channel each");
  }
  if (melanin.width() != haemoglobin.width() || melanin.height() != haemoglobin.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("albedo: melanin map is {} x {} but haemoglobin map is {} x {}", melanin.width(),
                            melanin.height(), haemoglobin.width(), haemoglobin.height()));
  }
  if (lut.width() != melanin_axis.count || lut.height() != haemoglobin_axis.count || lut.channels() != 3) {
    throw Error(ErrorCode::kInvalidArgument, "albedo: LUT size does not match its axes");
  }
  const int W = melanin.width(), H = melanin.height();
  image::Map out(W, H, {"R", "G", "B"});
  out.set_color_space(lut.color_space());
  out.set_unit("albedo (diffuse reflectance)");
  out.metadata() = lut.metadata();
  out.metadata()["perfuse:Kind"] = image::MetadataValue::from_string("albedo");
  const auto body = [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        const float m = melanin.at(x, y, 0), h = haemoglobin.at(x, y, 0);
        if (!(m >= 0 && m <= 1)) {
          throw Error(
              ErrorCode::kInvalidArgument,
              fmt::format("melanin map: texel ({}, {}) must be a fraction in [0, 1], got {}", x, y, m));
        }
        if (!(h >= 0 && h <= 1)) {
          throw Error(
              ErrorCode::kInvalidArgument,
              fmt::format("haemoglobin map: texel ({}, {}) must be a fraction in [0, 1], got {}", x, y, h));
        }
        const double pm = melanin_axis.position(m), ph = haemoglobin_axis.position(h);
        const int m0 = std::min(static_cast<int>(pm), lut.width() - 2);
        const int h0 = std::min(static_cast<int>(ph), lut.height() - 2);
        const double tm = pm - m0, th = ph - h0;
        for (int c = 0; c < 3; ++c) {
          const double top = lut.at(m0, h0, c) * (1 - tm) + lut.at(m0 + 1, h0, c) * tm;
          const double bottom = lut.at(m0, h0 + 1, c) * (1 - tm) + lut.at(m0 + 1, h0 + 1, c) * tm;
          out.at(x, y, c) = static_cast<float>(top * (1 - th) + bottom * th);
        }
      }
  };
  const tbb::blocked_range<int> rows(0, H);
  if (nthreads == 1) {
    body(rows);
  } else if (nthreads > 1) {
    tbb::task_arena(nthreads).execute([&] { tbb::parallel_for(rows, body); });
  } else {
    tbb::parallel_for(rows, body);
  }
  return out;
}

}  // namespace perfuse::spectral
