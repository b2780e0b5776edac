// perfuse/spectral/skin_fit.h — the skin model against measured skin spectra (docs/science.md §1.3): per
// spectrum the best (melanin, haemoglobin) with a free gain and the surface reflection added, and optionally
// the structural parameters shared by the whole set.
//
// Model of a measurement m(λ) (directional-hemispherical, surface reflection included):
//   f(λ) = Rsp + (1 − Rsp) · Rd_KM(λ)     (Kubelka–Munk; Rsp = ((n − 1) / (n + 1))², 0.0278 at n = 1.4)
//   f(λ) = Rsp + Rd_MC(λ)                 (Monte Carlo: Rd already carries the 1 − Rsp of the entry)
//   m(λ) ≈ gain · f(λ)
// The gain is eliminated in closed form (least squares: gain = Σ m f / Σ f²); the residual RMS is
// sqrt(mean((m − gain · f)²)) over the fit grid (450–680 nm at 5 nm by default). (Cm, Ch) are found by a
// coarse logarithmic grid, then Nelder–Mead in (ln Cm, ln Ch) inside the bounds. Shared structural
// parameters (`free`) are fitted by an outer Nelder–Mead minimising the mean squared RMS over the set.
// Kubelka–Munk is evaluated exactly; Monte Carlo through a white-Monte-Carlo table (skin_lut.h,
// path_length_histogram.h) interpolated bilinearly in (ln Cm, ln Ch).
#pragma once

#include <array>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_parameters.h"
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

// Specular (Fresnel, normal incidence) reflectance of a surface of index n against air: ((n−1)/(n+1))².
double surface_reflectance(double refractive_index);

// Measured spectra: the table format of spectral_table.h (`wavelength_nm` then one column per spectrum,
// `#` comments), every reflectance in [0, 1]. Throws Error(kInvalidArgument) naming the file, line and
// column for NaN, values outside [0, 1] or wavelengths that do not increase strictly.
SpectralTable read_measured_spectra(const std::filesystem::path& path);
// The same checks on a table already parsed (for text made in memory).
void validate_measured_spectra(const SpectralTable& table);

// Structural parameters that can be fitted over a set: names as on the command line.
enum class FreeParameter {
  kEpidermisThickness,     // "epidermis_thickness" → epidermis_thickness_mm
  kScatteringScale,        // "scattering_scale" → km_scattering_factor (both layers; Kubelka–Munk only)
  kDermisScatteringScale,  // "dermis_scattering_scale" → dermis_scattering_scale
  kEumelaninShare,         // "eumelanin_share"
  kOxygenSaturation,       // "oxygen_saturation"
};
// Comma-separated names ("" gives none). Throws Error(kInvalidArgument) naming an unknown one and
// listing the known names.
std::vector<FreeParameter> parse_free_parameters(std::string_view list);
const char* free_parameter_name(FreeParameter parameter);

struct SkinFitOptions {
  SkinModel model = SkinModel::kKubelkaMunk;
  WavelengthGrid grid{450, 680, 5};  // the fit range (docs/science.md §1.3: 450–680 nm)
  std::vector<FreeParameter> free;   // shared structural parameters to fit (none: per spectrum only)
  // Bounds of the per-spectrum search (and, for Monte Carlo, the table's axes).
  LutAxis melanin{0.001, 0.6, 48, AxisSpacing::kLog};
  LutAxis haemoglobin{0.001, 0.3, 48, AxisSpacing::kLog};
  MonteCarloOptions monte_carlo{20000, 1, 0, nullptr};  // the white Monte Carlo runs (Monte Carlo only)
  int max_outer_evaluations = 400;                      // outer Nelder–Mead budget (with `free`)
  // Bounds of the per-spectrum gain (the least-squares gain clamped into them, which is exact for one
  // scale factor): [0, ∞) by default, a free gain; [1, 1] for an absolutely calibrated instrument, when the
  // brightness itself is information (see docs/skin_fit.md on the melanin order).
  double gain_min = 0, gain_max = std::numeric_limits<double>::infinity();
};

struct SpectrumFit {
  std::string name;
  double melanin_fraction = 0, blood_fraction = 0, gain = 0;
  double rms = 0;     // residual RMS reflectance, after the (bounded) gain
  Spectrum measured;  // on the fit grid
  Spectrum fitted;    // gain · f(λ) on the fit grid
  // ITA° of the measured spectrum (measured_ita_degrees below; NaN where the table is too narrow).
  double ita_degrees = std::numeric_limits<double>::quiet_NaN();
};

struct SkinFitResult {
  SkinParameters skin;  // the structural parameters used (fitted where `free` said so)
  std::vector<SpectrumFit> spectra;
  double median_rms = 0, p90_rms = 0, mean_rms = 0, max_rms = 0;
  int outer_evaluations = 0;  // objective evaluations of the outer fit (0 without `free`)
  // Spearman rank correlation of the fitted melanin with each measured spectrum's individual typology
  // angle (ITA°, below; NaN for fewer than 3 spectra or when the spectra do not cover 400–700 nm): −1 when
  // melanin is ordered exactly like the skin's lightness and yellowness, the darkest skin the most melanin.
  double melanin_order_spearman = std::numeric_limits<double>::quiet_NaN();
};

// CIE 1976 L*a*b* of a reflectance under CIE D65 with the CIE 1931 2° observer, the white point that of a
// perfect reflector under the same light (so the illuminant's own grid and scale cancel). `reflectance`
// on a grid inside 360–830 nm; Error(kInvalidArgument) otherwise (from tristimulus_xyz).
std::array<double, 3> cielab_d65(const Spectrum& reflectance);

// Individual typology angle (Chardon, Cretois & Hourseau 1991), the usual colorimetric skin-type scale:
//   ITA° = atan2(L* − 50, b*) · 180 / π          (L*, b* from cielab_d65)
// above 55° very light, 41–55 light, 28–41 intermediate, 10–28 tan, −30–10 brown, below −30 dark.
double individual_typology_angle_degrees(const Spectrum& reflectance);

// The ITA° of a measured spectrum: resampled onto 380–780 nm at 5 nm where the table covers it (the CIE
// observer's range; the observer is below 0.4 % of its peak outside it), NaN when the table does not
// cover at least 400–700 nm.
double measured_ita_degrees(const SpectralTable& measured, const std::string& column);

// Spearman's rank correlation of two equally long samples (average ranks for ties); NaN for fewer than 3
// values or a constant sample.
double spearman_rank_correlation(const std::vector<double>& a, const std::vector<double>& b);

// Fits every column of `measured` (validated; must cover options.grid). `start` gives the structural
// parameters (and the start of the outer fit). Throws Error(kInvalidArgument) naming the file when the
// spectra do not cover the fit range, or when a free parameter does not apply to the model.
SkinFitResult fit_skin_spectra(const SpectralTable& measured, const SkinParameters& start,
                               const SkinFitOptions& options);

// The model's spectrum as a measurement sees it, f(λ) above (gain 1), for `skin`'s fractions, on `grid`:
// exact Kubelka–Munk (Monte Carlo spectra come from the table inside fit_skin_spectra).
Spectrum kubelka_munk_measured_reflectance(const SkinParameters& skin, const WavelengthGrid& grid);

// 90th percentile etc.: linear interpolation between order statistics (q in [0, 1]).
double quantile(std::vector<double> values, double q);

}  // namespace perfuse::spectral
