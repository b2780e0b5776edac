// skin_lut.cpp — the RGB skin lookup table (docs/science.md §3); the contract is in
// perfuse/spectral/skin_lut.h.
#include "perfuse/spectral/skin_lut.h"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/version.h"
#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/monte_carlo_reflectance.h"
#include "perfuse/spectral/path_length_histogram.h"
#include "perfuse/spectral/scattering.h"

namespace perfuse::spectral {

SkinModel parse_skin_model(std::string_view text) {
  if (text == "km") return SkinModel::kKubelkaMunk;
  if (text == "mc") return SkinModel::kMonteCarlo;
  throw Error(ErrorCode::kInvalidArgument, fmt::format("--model must be km or mc, got \"{}\"", text));
}

const char* skin_model_name(SkinModel model) {
  return model == SkinModel::kKubelkaMunk ? "km" : "mc";
}

double LutAxis::value(int index) const {
  const double t = count > 1 ? static_cast<double>(index) / (count - 1) : 0.0;
  if (spacing == AxisSpacing::kLog) return index == count - 1 ? last : first * std::pow(last / first, t);
  return index == count - 1 ? last : first + (last - first) * t;
}

double LutAxis::position(double v) const {
  double t;
  if (spacing == AxisSpacing::kLog) {
    t = v > 0 ? std::log(v / first) / std::log(last / first) : 0.0;
  } else {
    t = (v - first) / (last - first);
  }
  return std::clamp(t, 0.0, 1.0) * (count - 1);
}

void LutAxis::validate(std::string_view parameter) const {
  if (count < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must have >= 2 values, got {}", parameter, count));
  }
  if (!(first >= 0 && first < last && last <= 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must satisfy 0 <= first < last <= 1, got {}:{}", parameter, first, last));
  }
  if (spacing == AxisSpacing::kLog && !(first > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must start above 0 for log spacing, got {}", parameter, first));
  }
}

LutAxis LutAxis::parse_range(std::string_view text, std::string_view parameter, int count,
                             AxisSpacing spacing) {
  const auto colon = text.find(':');
  const auto number = [&](std::string_view part) {
    const std::string s(part);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{} must be FIRST:LAST (for example 0.001:0.5), got \"{}\"", parameter, text));
    }
    return v;
  };
  if (colon == std::string_view::npos) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must be FIRST:LAST (for example 0.001:0.5), got \"{}\"", parameter, text));
  }
  LutAxis axis{number(text.substr(0, colon)), number(text.substr(colon + 1)), count, spacing};
  axis.validate(parameter);
  return axis;
}

std::string LutAxis::to_string() const {
  return fmt::format("{}:{} x{} {}", first, last, count, spacing == AxisSpacing::kLog ? "log" : "linear");
}

double LutAxis::value_at(double index) const {
  const double t = count > 1 ? std::clamp(index, 0.0, count - 1.0) / (count - 1) : 0.0;
  if (spacing == AxisSpacing::kLog) return first * std::pow(last / first, t);
  return first + (last - first) * t;
}

LutAxis LutAxis::parse(std::string_view text, std::string_view parameter) {
  // "FIRST:LAST xCOUNT SPACING"
  const std::string s(text);
  char range[128] = {}, spacing[16] = {};
  int count = 0;
  if (std::sscanf(s.c_str(), "%127s x%d %15s", range, &count, spacing) != 3 ||
      (std::string(spacing) != "log" && std::string(spacing) != "linear")) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must be \"FIRST:LAST xCOUNT log|linear\", got \"{}\"", parameter, text));
  }
  return parse_range(range, parameter, count,
                     std::string(spacing) == "log" ? AxisSpacing::kLog : AxisSpacing::kLinear);
}

SkinLutAxes skin_lut_axes(const image::Map& lut, std::string_view source) {
  const auto axis = [&](const char* key, int size, const char* dimension) {
    const auto it = lut.metadata().find(key);
    if (it == lut.metadata().end()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("{}: no {} metadata: not a skin LUT written by `perfuse lut build`", source, key));
    }
    const LutAxis out = LutAxis::parse(it->second.to_string(), fmt::format("{}: {}", source, key));
    if (out.count != size) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: {} has {} values but the image is {} pixels in {}", source, key, out.count,
                              size, dimension));
    }
    return out;
  };
  return {axis("perfuse:MelaninAxis", lut.width(), "x"), axis("perfuse:HaemoglobinAxis", lut.height(), "y")};
}

Spectrum SkinReflectanceTable::spectrum(int melanin_index, int haemoglobin_index) const {
  Spectrum out(grid);
  const std::size_t base = (std::size_t(haemoglobin_index) * melanin.count + melanin_index) * grid.size();
  for (int l = 0; l < grid.size(); ++l)
    out[l] = values[base + l];
  return out;
}

namespace {

template <class Body>
void parallel_range(int count, int nthreads, const Body& body) {
  const auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, count), [&](const tbb::blocked_range<int>& r) {
      for (int i = r.begin(); i < r.end(); ++i)
        body(i);
    });
  };
  if (nthreads == 1) {
    for (int i = 0; i < count; ++i)
      body(i);
  } else if (nthreads > 1) {
    tbb::task_arena(nthreads).execute(run);
  } else {
    run();
  }
}

void fill_kubelka_munk(SkinReflectanceTable& table, int nthreads) {
  const SkinParameters& skin = table.skin;
  const WavelengthGrid& grid = table.grid;
  const int L = grid.size(), M = table.melanin.count, H = table.haemoglobin.count;
  const Spectrum mus_epi = reduced_scattering_mm_inv(grid, skin.km_scattering_factor);
  const Spectrum mus_derm =
      reduced_scattering_mm_inv(grid, skin.km_scattering_factor * skin.dermis_scattering_scale);
  // The epidermis depends on melanin only and the dermis on haemoglobin only: evaluate each once.
  std::vector<LayerReflectance> epidermis(std::size_t(M) * L);
  std::vector<double> dermis(std::size_t(H) * L);
  parallel_range(M, nthreads, [&](int m) {
    const Spectrum mua = epidermis_absorption_mm_inv(table.melanin.value(m), skin.eumelanin_share, grid);
    for (int l = 0; l < L; ++l)
      epidermis[std::size_t(m) * L + l] = kubelka_munk_layer(mua[l], mus_epi[l], skin.epidermis_thickness_mm);
  });
  parallel_range(H, nthreads, [&](int h) {
    const Spectrum mua = dermis_absorption_mm_inv(table.haemoglobin.value(h), skin.oxygen_saturation, grid);
    for (int l = 0; l < L; ++l)
      dermis[std::size_t(h) * L + l] = kubelka_munk_semi_infinite(mua[l], mus_derm[l]);
  });
  parallel_range(H, nthreads, [&](int h) {
    for (int m = 0; m < M; ++m)
      for (int l = 0; l < L; ++l) {
        const LayerReflectance two =
            kubelka_munk_two_layer(epidermis[std::size_t(m) * L + l], {dermis[std::size_t(h) * L + l], 0.0});
        table.values[(std::size_t(h) * M + m) * L + l] = static_cast<float>(two.reflectance);
      }
  });
}

void fill_monte_carlo(SkinReflectanceTable& table, const MonteCarloOptions& options) {
  const SkinParameters& skin = table.skin;
  const WavelengthGrid& grid = table.grid;
  const int L = grid.size(), M = table.melanin.count, H = table.haemoglobin.count;
  // Absorption per axis value and wavelength; the white run uses the smallest of each (docs/science.md §3 via
  // the issue: "run with the smallest absorption in the table's range and reweight only the excess").
  std::vector<Spectrum> mua_epi(M), mua_derm(H);
  for (int m = 0; m < M; ++m)
    mua_epi[m] = epidermis_absorption_mm_inv(table.melanin.value(m), skin.eumelanin_share, grid);
  for (int h = 0; h < H; ++h)
    mua_derm[h] = dermis_absorption_mm_inv(table.haemoglobin.value(h), skin.oxygen_saturation, grid);
  SkinParameters base = skin;
  base.melanin_fraction = table.melanin.first;
  base.blood_fraction = table.haemoglobin.first;
  const std::vector<LayeredSlab> slabs = skin_slabs(base, grid);
  for (int l = 0; l < L; ++l) {
    std::vector<double> top(M), bottom(H);
    for (int m = 0; m < M; ++m)
      top[m] = std::max(mua_epi[m][l], slabs[l].layers[0].absorption_mm_inv);
    for (int h = 0; h < H; ++h)
      bottom[h] = std::max(mua_derm[h][l], slabs[l].layers[1].absorption_mm_inv);
    MonteCarloOptions run = options;
    run.seed = options.seed + static_cast<std::uint64_t>(l);
    const PathLengthHistogram histogram = path_length_histogram(slabs[l], run);
    const std::vector<double> rd = reweighted_reflectance(histogram, top, bottom);
    for (int h = 0; h < H; ++h)
      for (int m = 0; m < M; ++m)
        table.values[(std::size_t(h) * M + m) * L + l] = static_cast<float>(rd[std::size_t(h) * M + m]);
  }
}

}  // namespace

SkinReflectanceTable skin_reflectance_table(const SkinParameters& skin, const SkinLutOptions& options) {
  options.melanin.validate("melanin axis");
  options.haemoglobin.validate("haemoglobin axis");
  SkinReflectanceTable table;
  table.model = options.model;
  table.skin = skin;
  table.skin.melanin_fraction = options.melanin.first;
  table.skin.blood_fraction = options.haemoglobin.first;
  table.skin.validate();
  table.melanin = options.melanin;
  table.haemoglobin = options.haemoglobin;
  table.grid = options.grid;
  table.values.assign(std::size_t(options.melanin.count) * options.haemoglobin.count * options.grid.size(),
                      0.0f);
  if (options.model == SkinModel::kKubelkaMunk) {
    fill_kubelka_munk(table, options.monte_carlo.nthreads);
  } else {
    fill_monte_carlo(table, options.monte_carlo);
  }
  return table;
}

image::Map project_table(const SkinReflectanceTable& table, const std::array<const double*, 3>& weights,
                         double scale) {
  const int M = table.melanin.count, H = table.haemoglobin.count, L = table.grid.size();
  image::Map map(M, H, {"R", "G", "B"});
  for (int h = 0; h < H; ++h)
    for (int m = 0; m < M; ++m) {
      const float* r = &table.values[(std::size_t(h) * M + m) * L];
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        for (int l = 0; l < L; ++l)
          sum += r[l] * weights[c][l];
        map.at(m, h, c) = static_cast<float>(sum * scale);
      }
    }
  return map;
}

image::Map skin_lut(const SkinReflectanceTable& table, const CameraResponse& filters,
                    const std::string& camera, const std::string& light) {
  for (const Spectrum& curve : filters.curves) {
    if (curve.grid() != table.grid) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("skin LUT: camera curves on {} but the table on {}", curve.grid().to_string(),
                              table.grid.to_string()));
    }
  }
  // Scale: a perfect white diffuser gives G = 1.
  const double white_g = camera_integral(Spectrum(table.grid, 1.0), filters.curves[1]);
  if (!(white_g > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("skin LUT: camera {} × light {} has no green response on {}", camera, light,
                            table.grid.to_string()));
  }
  image::Map map = project_table(table,
                                 {filters.curves[0].values().data(), filters.curves[1].values().data(),
                                  filters.curves[2].values().data()},
                                 table.grid.step_nm() / white_g);
  map.set_color_space("Raw");
  map.set_unit("camera RGB (white diffuser G = 1)");
  image::Metadata& meta = map.metadata();
  // What the file is (perfuse/base/file_kind.h): `invert` and `session project` take only this kind.
  meta["perfuse:Kind"] = image::MetadataValue::from_string("skin_table");
  meta["perfuse:Model"] = image::MetadataValue::from_string(
      table.model == SkinModel::kKubelkaMunk
          ? "km (Kubelka-Munk two-layer, docs/science.md §1.1)"
          : "mc (Monte Carlo two-layer, white Monte Carlo reweighting, docs/science.md §1.2)");
  meta["perfuse:SkinParameters"] = image::MetadataValue::from_string(table.skin.to_string(false));
  meta["perfuse:MelaninAxis"] =
      image::MetadataValue::from_string(table.melanin.to_string() + " (x, volume fraction)");
  meta["perfuse:HaemoglobinAxis"] =
      image::MetadataValue::from_string(table.haemoglobin.to_string() + " (y, blood volume fraction)");
  meta["perfuse:Wavelengths"] = image::MetadataValue::from_string(table.grid.to_string() + " nm");
  meta["perfuse:Camera"] = image::MetadataValue::from_string(camera);
  meta["perfuse:Light"] = image::MetadataValue::from_string(light);
  meta["perfuse:Units"] = image::MetadataValue::from_string(
      "RGB = sum R(l) F_c(l) dl (Eq 3.6) / white diffuser G; lengths mm, coefficients mm^-1, wavelengths nm");
  meta["perfuse:ToolVersion"] = image::MetadataValue::from_string(std::string("perfuse ") + version_string());
  return map;
}

}  // namespace perfuse::spectral
