// perfuse/spectral/spectrum.h — values on an explicit wavelength grid (in the manner of pbrt-v4's
// util/spectrum.h): the grid travels with the values, and resampling is always explicit.
//
// Contract for the spectral module (core/spectral): wavelengths in nm, absorption and scattering
// coefficients in mm^-1, lengths in mm, fractions in [0, 1]. Bad input throws
// perfuse::Error(kInvalidArgument) naming the parameter and what was expected.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace perfuse::spectral {

// A regular grid of wavelengths: first_nm, first_nm + step_nm, ..., last_nm (docs/science.md §1: 400–700 nm
// at 10 nm by default; 5, 2 and 1 nm steps are allowed, as is any other range).
class WavelengthGrid {
 public:
  // 400:700:10.
  WavelengthGrid() = default;
  // Throws Error(kInvalidArgument) unless 0 < first_nm <= last_nm, step_nm > 0 and (last - first) is a
  // whole number of steps.
  WavelengthGrid(double first_nm, double last_nm, double step_nm);
  // "FIRST:LAST:STEP" in nm, for example "400:700:10". `parameter` names the option in errors.
  static WavelengthGrid parse(std::string_view text, std::string_view parameter = "wavelengths");

  double first_nm() const { return first_nm_; }
  double last_nm() const { return last_nm_; }
  double step_nm() const { return step_nm_; }
  int size() const { return count_; }
  double nm(int index) const { return first_nm_ + index * step_nm_; }
  std::vector<double> wavelengths_nm() const;
  std::string to_string() const;  // "400:700:10"

  bool operator==(const WavelengthGrid& other) const;
  bool operator!=(const WavelengthGrid& other) const { return !(*this == other); }

 private:
  double first_nm_ = 400, last_nm_ = 700, step_nm_ = 10;
  int count_ = 31;
};

// One value per grid wavelength. Arithmetic between spectra requires the same grid (throws otherwise).
class Spectrum {
 public:
  Spectrum() = default;
  // Constant `fill` on `grid`.
  explicit Spectrum(const WavelengthGrid& grid, double fill = 0.0);
  // `values` has grid.size() entries (throws otherwise).
  Spectrum(const WavelengthGrid& grid, std::vector<double> values);

  const WavelengthGrid& grid() const { return grid_; }
  int size() const { return static_cast<int>(values_.size()); }
  double operator[](int index) const { return values_[index]; }
  double& operator[](int index) { return values_[index]; }
  const std::vector<double>& values() const { return values_; }

  // Linear interpolation at any wavelength inside the grid; throws outside it.
  double at_nm(double wavelength_nm) const;
  // Linear interpolation onto another grid, which must lie inside this one (throws otherwise).
  Spectrum resampled(const WavelengthGrid& grid) const;

  Spectrum& operator*=(const Spectrum& other);
  Spectrum& operator*=(double scale);
  double max_value() const;

 private:
  WavelengthGrid grid_;
  std::vector<double> values_;
};

Spectrum operator*(Spectrum a, const Spectrum& b);
Spectrum operator*(Spectrum a, double scale);

// The camera integral of docs/science.md Eq 3.6: P = Σ_λ R(λ) · F(λ) · Δλ over the common grid (throws when
// the grids differ). `reflectance` is dimensionless; `filter` is a combined camera × light curve.
double camera_integral(const Spectrum& reflectance, const Spectrum& filter);

}  // namespace perfuse::spectral
