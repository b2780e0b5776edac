// perfuse/spectral/skin_lut.h — the RGB skin lookup table of docs/science.md §3: for a grid of melanin Cm and
// haemoglobin Ch, the skin model's reflectance pushed through Eq 3.6 with camera × light curves.
//
// The table is a Map of melanin-count × haemoglobin-count pixels (x = melanin index, y = haemoglobin
// index) with channels R, G, B, colour space "Raw" (camera RGB) and metadata (perfuse:*) naming the
// model, skin parameters, axes, wavelength grid, camera, light, units and tool version. Values are
// scaled so that a perfect white diffuser gives G = 1 (the scale cancels in docs/science.md §3's
// normalisation).
//
// Kubelka–Munk evaluates every cell; Monte Carlo runs one white Monte Carlo per wavelength
// (path_length_histogram.h) and reweights it for every cell.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/image/map.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/monte_carlo.h"
#include "perfuse/spectral/skin_parameters.h"
#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

enum class SkinModel { kKubelkaMunk, kMonteCarlo };
SkinModel parse_skin_model(std::string_view text);  // "km" or "mc"
const char* skin_model_name(SkinModel model);       // "km", "mc"

enum class AxisSpacing { kLinear, kLog };

// `count` values from `first` to `last` (both included), linear or logarithmic (then first > 0).
struct LutAxis {
  double first = 0.001, last = 0.5;
  int count = 256;
  AxisSpacing spacing = AxisSpacing::kLog;

  double value(int index) const;
  // The continuous index of `v` (clamped to [0, count − 1]).
  double position(double v) const;
  // Throws Error(kInvalidArgument) naming `parameter`: count >= 2, 0 <= first < last <= 1, first > 0
  // for log spacing.
  void validate(std::string_view parameter) const;
  // "a:b" for the CLI's --melanin-range; keeps count and spacing.
  static LutAxis parse_range(std::string_view text, std::string_view parameter, int count,
                             AxisSpacing spacing);
  std::string to_string() const;  // "0.001:0.5 x256 log"
  // The value at a continuous index in [0, count − 1] (linear or logarithmic between grid values), for
  // inverse lookups that land between cells.
  double value_at(double index) const;
  // Parses to_string()'s form ("0.001:0.5 x256 log"; text after it is ignored) and validates it.
  static LutAxis parse(std::string_view text, std::string_view parameter);
};

// The axes of a skin LUT read back from its metadata (perfuse:MelaninAxis, perfuse:HaemoglobinAxis), as
// skin_lut() writes them. Throws Error(kInvalidArgument) naming `source` when either is missing or
// malformed, or their counts differ from the map's width (melanin) and height (haemoglobin).
struct SkinLutAxes {
  LutAxis melanin, haemoglobin;
};
SkinLutAxes skin_lut_axes(const image::Map& lut, std::string_view source);

struct SkinLutOptions {
  SkinModel model = SkinModel::kKubelkaMunk;
  LutAxis melanin{0.001, 0.5, 256, AxisSpacing::kLog};      // docs/science.md §3 default range
  LutAxis haemoglobin{0.001, 0.1, 256, AxisSpacing::kLog};  // docs/science.md §3 default range
  WavelengthGrid grid;
  MonteCarloOptions monte_carlo{1000000, 1, 0, nullptr};  // photons per wavelength (Monte Carlo only)
};

// Diffuse reflectance of every cell: values[(h * M + m) * L + l] for haemoglobin index h, melanin
// index m and wavelength l (M = melanin.count, L = grid.size()).
struct SkinReflectanceTable {
  SkinModel model = SkinModel::kKubelkaMunk;
  SkinParameters skin;
  LutAxis melanin, haemoglobin;
  WavelengthGrid grid;
  std::vector<float> values;

  Spectrum spectrum(int melanin_index, int haemoglobin_index) const;
};

// Computes the table; `skin`'s melanin and blood fractions are ignored (the axes give them).
SkinReflectanceTable skin_reflectance_table(const SkinParameters& skin, const SkinLutOptions& options);

// Every cell's spectrum projected on three weight spectra on the table's grid:
//   map(m, h, c) = scale · Σ_l values(m, h, l) · weights[c][l]
// (an M × H map with channels R, G, B and no metadata; the sum in double, stored as float).
image::Map project_table(const SkinReflectanceTable& table, const std::array<const double*, 3>& weights,
                         double scale);

// The RGB table under `filters` (camera × light on the table's grid). `camera`, `light` describe them in
// the metadata.
image::Map skin_lut(const SkinReflectanceTable& table, const CameraResponse& filters,
                    const std::string& camera, const std::string& light);

}  // namespace perfuse::spectral
