// spectrum.cpp — wavelength grids and spectra; the contract is in perfuse/spectral/spectrum.h.
#include "perfuse/spectral/spectrum.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "perfuse/base/error.h"

namespace perfuse::spectral {

namespace {

void require_same_grid(const WavelengthGrid& a, const WavelengthGrid& b, const char* what) {
  if (a != b) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: spectra on different wavelength grids ({} and {}): resample one first", what,
                            a.to_string(), b.to_string()));
  }
}

double parse_number(std::string_view text, std::string_view parameter, std::string_view whole) {
  const std::string s(text);
  char* end = nullptr;
  const double value = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(value)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must be FIRST:LAST:STEP in nm (for example 400:700:10), got \"{}\"",
                            parameter, whole));
  }
  return value;
}

}  // namespace

WavelengthGrid::WavelengthGrid(double first_nm, double last_nm, double step_nm) {
  if (!(first_nm > 0) || !std::isfinite(first_nm) || !(last_nm >= first_nm) || !std::isfinite(last_nm)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("wavelength range must satisfy 0 < first <= last nm, got {}:{}", first_nm, last_nm));
  }
  if (!(step_nm > 0) || !std::isfinite(step_nm)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("wavelength step must be > 0 nm, got {}", step_nm));
  }
  const double steps = (last_nm - first_nm) / step_nm;
  const double whole = std::round(steps);
  if (std::abs(steps - whole) > 1e-6 || whole > 1e6) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("wavelength range {}–{} nm is not a whole number of {} nm steps", first_nm,
                            last_nm, step_nm));
  }
  first_nm_ = first_nm;
  last_nm_ = last_nm;
  step_nm_ = step_nm;
  count_ = static_cast<int>(whole) + 1;
}

WavelengthGrid WavelengthGrid::parse(std::string_view text, std::string_view parameter) {
  const auto colon1 = text.find(':');
  const auto colon2 = colon1 == std::string_view::npos ? colon1 : text.find(':', colon1 + 1);
  if (colon2 == std::string_view::npos || text.find(':', colon2 + 1) != std::string_view::npos) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} must be FIRST:LAST:STEP in nm (for example 400:700:10), got \"{}\"",
                            parameter, text));
  }
  const double first = parse_number(text.substr(0, colon1), parameter, text);
  const double last = parse_number(text.substr(colon1 + 1, colon2 - colon1 - 1), parameter, text);
  const double step = parse_number(text.substr(colon2 + 1), parameter, text);
  try {
    return WavelengthGrid(first, last, step);
  } catch (const Error& error) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {}", parameter, error.what()));
  }
}

std::vector<double> WavelengthGrid::wavelengths_nm() const {
  std::vector<double> out(count_);
  for (int i = 0; i < count_; ++i)
    out[i] = nm(i);
  return out;
}

std::string WavelengthGrid::to_string() const {
  return fmt::format("{}:{}:{}", first_nm_, last_nm_, step_nm_);
}

bool WavelengthGrid::operator==(const WavelengthGrid& other) const {
  return count_ == other.count_ && std::abs(first_nm_ - other.first_nm_) < 1e-9 &&
         std::abs(step_nm_ - other.step_nm_) < 1e-9;
}

Spectrum::Spectrum(const WavelengthGrid& grid, double fill) : grid_(grid), values_(grid.size(), fill) {}

Spectrum::Spectrum(const WavelengthGrid& grid, std::vector<double> values)
    : grid_(grid), values_(std::move(values)) {
  if (static_cast<int>(values_.size()) != grid_.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("spectrum has {} values but its grid {} has {} wavelengths", values_.size(),
                            grid_.to_string(), grid_.size()));
  }
}

double Spectrum::at_nm(double wavelength_nm) const {
  const double position = (wavelength_nm - grid_.first_nm()) / grid_.step_nm();
  if (!(position >= -1e-9 && position <= size() - 1 + 1e-9)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("wavelength {} nm is outside the spectrum's grid {}",
                                                         wavelength_nm, grid_.to_string()));
  }
  const int below = std::clamp(static_cast<int>(std::floor(position)), 0, std::max(0, size() - 2));
  if (size() == 1) return values_[0];
  const double t = std::clamp(position - below, 0.0, 1.0);
  return values_[below] * (1 - t) + values_[below + 1] * t;
}

Spectrum Spectrum::resampled(const WavelengthGrid& grid) const {
  if (grid.first_nm() < grid_.first_nm() - 1e-9 || grid.last_nm() > grid_.last_nm() + 1e-9) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("cannot resample a spectrum on {} to {}: the new grid must lie inside the old",
                            grid_.to_string(), grid.to_string()));
  }
  Spectrum out(grid);
  for (int i = 0; i < grid.size(); ++i)
    out[i] = at_nm(grid.nm(i));
  return out;
}

Spectrum& Spectrum::operator*=(const Spectrum& other) {
  require_same_grid(grid_, other.grid_, "multiplying spectra");
  for (int i = 0; i < size(); ++i)
    values_[i] *= other.values_[i];
  return *this;
}

Spectrum& Spectrum::operator*=(double scale) {
  for (double& v : values_)
    v *= scale;
  return *this;
}

double Spectrum::max_value() const {
  return values_.empty() ? 0.0 : *std::max_element(values_.begin(), values_.end());
}

Spectrum operator*(Spectrum a, const Spectrum& b) {
  return a *= b;
}
Spectrum operator*(Spectrum a, double scale) {
  return a *= scale;
}

double camera_integral(const Spectrum& reflectance, const Spectrum& filter) {
  require_same_grid(reflectance.grid(), filter.grid(), "camera integral (Eq 3.6)");
  // Eq 3.6: P_c = Σ R(λ) F_c(λ) Δλ.
  double sum = 0;
  for (int i = 0; i < reflectance.size(); ++i)
    sum += reflectance[i] * filter[i];
  return sum * reflectance.grid().step_nm();
}

}  // namespace perfuse::spectral
