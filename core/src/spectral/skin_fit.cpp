// skin_fit.cpp — the skin model against measured spectra (docs/science.md §1.3); the contract is in
// perfuse/spectral/skin_fit.h.
#include "perfuse/spectral/skin_fit.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>

#include "perfuse/base/error.h"
#include "perfuse/spectral/absorption.h"
#include "perfuse/spectral/kubelka_munk.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/scattering.h"
#include "perfuse/spectral/tristimulus.h"

namespace perfuse::spectral {

namespace {

using Objective = std::function<double(const std::vector<double>&)>;

// Nelder–Mead (standard coefficients 1, 2, 0.5, 0.5) from `start` with initial steps `step`; stops after
// `max_evaluations` or when the simplex' values agree to `tolerance`. Returns the best point.
std::vector<double> nelder_mead(const Objective& f, std::vector<double> start,
                                const std::vector<double>& step, int max_evaluations, double tolerance,
                                double* best_value, int* evaluations) {
  const std::size_t n = start.size();
  std::vector<std::vector<double>> simplex(n + 1, start);
  std::vector<double> values(n + 1);
  for (std::size_t i = 0; i < n; ++i)
    simplex[i + 1][i] += step[i];
  int count = 0;
  for (std::size_t i = 0; i <= n; ++i, ++count)
    values[i] = f(simplex[i]);
  std::vector<std::size_t> order(n + 1);
  while (count < max_evaluations) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
    const std::size_t best = order[0], worst = order[n], second = order[n - 1];
    if (std::abs(values[worst] - values[best]) <= tolerance * (std::abs(values[best]) + 1e-30)) break;
    std::vector<double> centroid(n, 0.0);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t i = 0; i < n; ++i)
        centroid[i] += simplex[order[k]][i] / n;
    const auto along = [&](double t) {
      std::vector<double> p(n);
      for (std::size_t i = 0; i < n; ++i)
        p[i] = centroid[i] + t * (simplex[worst][i] - centroid[i]);
      return p;
    };
    const std::vector<double> reflected = along(-1.0);
    const double fr = f(reflected);
    ++count;
    if (fr < values[best]) {
      const std::vector<double> expanded = along(-2.0);
      const double fe = f(expanded);
      ++count;
      if (fe < fr) {
        simplex[worst] = expanded, values[worst] = fe;
      } else {
        simplex[worst] = reflected, values[worst] = fr;
      }
    } else if (fr < values[second]) {
      simplex[worst] = reflected, values[worst] = fr;
    } else {
      const std::vector<double> contracted = fr < values[worst] ? along(-0.5) : along(0.5);
      const double fc = f(contracted);
      ++count;
      if (fc < std::min(fr, values[worst])) {
        simplex[worst] = contracted, values[worst] = fc;
      } else {
        // Shrink towards the best point.
        for (std::size_t k = 1; k <= n; ++k) {
          std::vector<double>& p = simplex[order[k]];
          for (std::size_t i = 0; i < n; ++i)
            p[i] = simplex[best][i] + 0.5 * (p[i] - simplex[best][i]);
          values[order[k]] = f(p);
          ++count;
        }
      }
    }
  }
  const std::size_t best =
      static_cast<std::size_t>(std::min_element(values.begin(), values.end()) - values.begin());
  if (best_value) *best_value = values[best];
  if (evaluations) *evaluations = count;
  return simplex[best];
}

// The model f(λ) of one structure for any (Cm, Ch), on the fit grid.
class SkinModelEvaluator {
 public:
  virtual ~SkinModelEvaluator() = default;
  virtual void evaluate(double melanin, double blood, std::vector<double>& out) const = 0;
};

// Exact Kubelka–Munk (docs/science.md §1.1) with the per-wavelength ingredients computed once.
class KubelkaMunkEvaluator final : public SkinModelEvaluator {
 public:
  KubelkaMunkEvaluator(const SkinParameters& skin, const WavelengthGrid& grid) : skin_(skin) {
    skin.validate();
    const int L = grid.size();
    const Spectrum oxy = oxyhaemoglobin_absorption_mm_inv(grid),
                   deoxy = deoxyhaemoglobin_absorption_mm_inv(grid);
    const Spectrum reduced = reduced_scattering_mm_inv(grid);
    melanin_.resize(L), blood_.resize(L), base_.resize(L), mus_epi_.resize(L), mus_derm_.resize(L);
    for (int i = 0; i < L; ++i) {
      const double nm = grid.nm(i);
      melanin_[i] = skin.eumelanin_share * eumelanin_absorption_mm_inv(nm) +
                    (1 - skin.eumelanin_share) * pheomelanin_absorption_mm_inv(nm);
      blood_[i] = skin.oxygen_saturation * oxy[i] + (1 - skin.oxygen_saturation) * deoxy[i];
      base_[i] = baseline_absorption_mm_inv(nm);
      mus_epi_[i] = skin.km_scattering_factor * reduced[i];
      mus_derm_[i] = skin.km_scattering_factor * skin.dermis_scattering_scale * reduced[i];
    }
    specular_ = surface_reflectance(skin.refractive_index);
  }
  void evaluate(double melanin, double blood, std::vector<double>& out) const override {
    out.resize(base_.size());
    for (std::size_t i = 0; i < base_.size(); ++i) {
      const double mua_epi = melanin * melanin_[i] + (1 - melanin) * base_[i];
      const double mua_derm = blood * blood_[i] + (1 - blood) * base_[i];
      const LayerReflectance epidermis =
          kubelka_munk_layer(mua_epi, mus_epi_[i], skin_.epidermis_thickness_mm);
      const LayerReflectance dermis{kubelka_munk_semi_infinite(mua_derm, mus_derm_[i]), 0.0};
      out[i] = specular_ + (1 - specular_) * kubelka_munk_two_layer(epidermis, dermis).reflectance;
    }
  }

 private:
  SkinParameters skin_;
  std::vector<double> melanin_, blood_, base_, mus_epi_, mus_derm_;
  double specular_ = 0;
};

// Monte Carlo through the white-Monte-Carlo table, bilinear in the axes' (log) positions.
class MonteCarloTableEvaluator final : public SkinModelEvaluator {
 public:
  MonteCarloTableEvaluator(const SkinParameters& skin, const SkinFitOptions& options) {
    SkinLutOptions lut;
    lut.model = SkinModel::kMonteCarlo;
    lut.melanin = options.melanin;
    lut.haemoglobin = options.haemoglobin;
    lut.grid = options.grid;
    lut.monte_carlo = options.monte_carlo;
    table_ = skin_reflectance_table(skin, lut);
    specular_ = surface_reflectance(skin.refractive_index);
  }
  void evaluate(double melanin, double blood, std::vector<double>& out) const override {
    const int M = table_.melanin.count, H = table_.haemoglobin.count, L = table_.grid.size();
    const double pm = table_.melanin.position(melanin), ph = table_.haemoglobin.position(blood);
    const int m0 = std::min(static_cast<int>(pm), M - 2), h0 = std::min(static_cast<int>(ph), H - 2);
    const double tm = pm - m0, th = ph - h0;
    const auto cell = [&](int m, int h) { return &table_.values[(std::size_t(h) * M + m) * L]; };
    const float *a = cell(m0, h0), *b = cell(m0 + 1, h0), *c = cell(m0, h0 + 1), *d = cell(m0 + 1, h0 + 1);
    out.resize(L);
    for (int l = 0; l < L; ++l)
      out[l] = specular_ + (1 - th) * ((1 - tm) * a[l] + tm * b[l]) + th * ((1 - tm) * c[l] + tm * d[l]);
  }

 private:
  SkinReflectanceTable table_;
  double specular_ = 0;
};

// Least-squares gain within [gain_min, gain_max] and the residual RMS of measured against gain · model.
// The residual is a convex quadratic in the gain, so the bounded optimum is the free one clamped.
double gain_removed_rms(const std::vector<double>& measured, const std::vector<double>& model,
                        const SkinFitOptions& options, double* gain) {
  double mf = 0, ff = 0;
  for (std::size_t i = 0; i < measured.size(); ++i)
    mf += measured[i] * model[i], ff += model[i] * model[i];
  const double g = std::clamp(ff > 0 ? mf / ff : 0.0, options.gain_min, options.gain_max);
  double sum = 0;
  for (std::size_t i = 0; i < measured.size(); ++i)
    sum += (measured[i] - g * model[i]) * (measured[i] - g * model[i]);
  if (gain) *gain = g;
  return std::sqrt(sum / measured.size());
}

// The best (Cm, Ch) of one spectrum: coarse log grid, then Nelder–Mead in (ln Cm, ln Ch) inside bounds.
SpectrumFit fit_one(const SkinModelEvaluator& model, const Spectrum& measured,
                    const SkinFitOptions& options) {
  std::vector<double> f;
  const double lo_m = std::log(options.melanin.first), hi_m = std::log(options.melanin.last);
  const double lo_h = std::log(options.haemoglobin.first), hi_h = std::log(options.haemoglobin.last);
  const auto rms_at = [&](double log_m, double log_h) {
    model.evaluate(std::exp(std::clamp(log_m, lo_m, hi_m)), std::exp(std::clamp(log_h, lo_h, hi_h)), f);
    // Outside the bounds: the clamped value plus a penalty that leads back inside.
    const double outside =
        std::max({0.0, lo_m - log_m, log_m - hi_m}) + std::max({0.0, lo_h - log_h, log_h - hi_h});
    return gain_removed_rms(measured.values(), f, options, nullptr) + outside;
  };
  constexpr int kCoarse = 16;
  double best = std::numeric_limits<double>::infinity(), best_m = 0, best_h = 0;
  for (int i = 0; i < kCoarse; ++i)
    for (int j = 0; j < kCoarse; ++j) {
      const double log_m = lo_m + (hi_m - lo_m) * i / (kCoarse - 1);
      const double log_h = lo_h + (hi_h - lo_h) * j / (kCoarse - 1);
      const double value = rms_at(log_m, log_h);
      if (value < best) best = value, best_m = log_m, best_h = log_h;
    }
  const std::vector<double> step = {(hi_m - lo_m) / (kCoarse - 1), (hi_h - lo_h) / (kCoarse - 1)};
  const std::vector<double> x = nelder_mead([&](const std::vector<double>& p) { return rms_at(p[0], p[1]); },
                                            {best_m, best_h}, step, 300, 1e-10, nullptr, nullptr);
  SpectrumFit fit;
  fit.melanin_fraction = std::exp(std::clamp(x[0], lo_m, hi_m));
  fit.blood_fraction = std::exp(std::clamp(x[1], lo_h, hi_h));
  model.evaluate(fit.melanin_fraction, fit.blood_fraction, f);
  fit.rms = gain_removed_rms(measured.values(), f, options, &fit.gain);
  fit.measured = measured;
  fit.fitted = Spectrum(measured.grid(), f) * fit.gain;
  return fit;
}

std::unique_ptr<SkinModelEvaluator> make_evaluator(const SkinParameters& skin,
                                                   const SkinFitOptions& options) {
  if (options.model == SkinModel::kKubelkaMunk)
    return std::make_unique<KubelkaMunkEvaluator>(skin, options.grid);
  return std::make_unique<MonteCarloTableEvaluator>(skin, options);
}

std::vector<SpectrumFit> fit_all(const std::vector<Spectrum>& measured, const std::vector<std::string>& names,
                                 const SkinParameters& skin, const SkinFitOptions& options) {
  const std::unique_ptr<SkinModelEvaluator> model = make_evaluator(skin, options);
  std::vector<SpectrumFit> fits;
  for (std::size_t s = 0; s < measured.size(); ++s) {
    fits.push_back(fit_one(*model, measured[s], options));
    fits.back().name = names[s];
  }
  return fits;
}

// The free parameters in an unbounded space: ln for the positive ones, logit for the fractions.
double& structural(SkinParameters& skin, FreeParameter p) {
  switch (p) {
    case FreeParameter::kEpidermisThickness:
      return skin.epidermis_thickness_mm;
    case FreeParameter::kScatteringScale:
      return skin.km_scattering_factor;
    case FreeParameter::kDermisScatteringScale:
      return skin.dermis_scattering_scale;
    case FreeParameter::kEumelaninShare:
      return skin.eumelanin_share;
    case FreeParameter::kOxygenSaturation:
      return skin.oxygen_saturation;
  }
  return skin.epidermis_thickness_mm;
}
bool is_fraction(FreeParameter p) {
  return p == FreeParameter::kEumelaninShare || p == FreeParameter::kOxygenSaturation;
}
double to_unbounded(FreeParameter p, double v) {
  if (!is_fraction(p)) return std::log(v);
  const double c = std::clamp(v, 1e-4, 1 - 1e-4);
  return std::log(c / (1 - c));
}
double from_unbounded(FreeParameter p, double u) {
  if (!is_fraction(p)) return std::exp(std::clamp(u, -12.0, 5.0));
  return 1 / (1 + std::exp(-u));
}

const struct {
  FreeParameter parameter;
  const char* name;
} kFreeNames[] = {{FreeParameter::kEpidermisThickness, "epidermis_thickness"},
                  {FreeParameter::kScatteringScale, "scattering_scale"},
                  {FreeParameter::kDermisScatteringScale, "dermis_scattering_scale"},
                  {FreeParameter::kEumelaninShare, "eumelanin_share"},
                  {FreeParameter::kOxygenSaturation, "oxygen_saturation"}};

}  // namespace

double surface_reflectance(double refractive_index) {
  if (!(refractive_index >= 1) || !std::isfinite(refractive_index)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("refractive index must be >= 1, got {}", refractive_index));
  }
  const double r = (refractive_index - 1) / (refractive_index + 1);
  return r * r;
}

void validate_measured_spectra(const SpectralTable& table) {
  if (table.column_names.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no spectrum columns after wavelength_nm", table.origin));
  }
  for (std::size_t i = 1; i < table.wavelengths_nm.size(); ++i) {
    if (!(table.wavelengths_nm[i] > table.wavelengths_nm[i - 1])) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: wavelengths must increase strictly, got {} after {} nm", table.origin,
                              table.wavelengths_nm[i], table.wavelengths_nm[i - 1]));
    }
  }
  for (std::size_t c = 0; c < table.columns.size(); ++c)
    for (std::size_t i = 0; i < table.columns[c].size(); ++i) {
      const double v = table.columns[c][i];
      if (!(v >= 0 && v <= 1)) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: column \"{}\" at {} nm: reflectance must be in [0, 1], got {}",
                                table.origin, table.column_names[c], table.wavelengths_nm[i], v));
      }
    }
}

SpectralTable read_measured_spectra(const std::filesystem::path& path) {
  SpectralTable table = read_spectral_table(path);
  validate_measured_spectra(table);
  return table;
}

std::vector<FreeParameter> parse_free_parameters(std::string_view list) {
  std::vector<FreeParameter> out;
  std::size_t begin = 0;
  while (begin <= list.size()) {
    std::size_t end = list.find(',', begin);
    if (end == std::string_view::npos) end = list.size();
    std::string_view name = list.substr(begin, end - begin);
    while (!name.empty() && name.front() == ' ')
      name.remove_prefix(1);
    while (!name.empty() && name.back() == ' ')
      name.remove_suffix(1);
    if (!name.empty()) {
      bool found = false;
      for (const auto& entry : kFreeNames) {
        if (name == entry.name) {
          if (std::find(out.begin(), out.end(), entry.parameter) == out.end()) out.push_back(entry.parameter);
          found = true;
        }
      }
      if (!found) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("--free: unknown parameter \"{}\" (expected a comma-separated list of "
                                "epidermis_thickness, scattering_scale, dermis_scattering_scale, "
                                "eumelanin_share, oxygen_saturation)",
                                name));
      }
    }
    begin = end + 1;
  }
  return out;
}

const char* free_parameter_name(FreeParameter parameter) {
  for (const auto& entry : kFreeNames)
    if (entry.parameter == parameter) return entry.name;
  return "?";
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double position = std::clamp(q, 0.0, 1.0) * (values.size() - 1);
  const std::size_t below = static_cast<std::size_t>(position);
  if (below + 1 >= values.size()) return values.back();
  const double t = position - below;
  return values[below] * (1 - t) + values[below + 1] * t;
}

Spectrum kubelka_munk_measured_reflectance(const SkinParameters& skin, const WavelengthGrid& grid) {
  std::vector<double> out;
  KubelkaMunkEvaluator(skin, grid).evaluate(skin.melanin_fraction, skin.blood_fraction, out);
  return Spectrum(grid, out);
}

SkinFitResult fit_skin_spectra(const SpectralTable& measured, const SkinParameters& start,
                               const SkinFitOptions& options) {
  validate_measured_spectra(measured);
  start.validate();
  options.melanin.validate("melanin bounds");
  options.haemoglobin.validate("haemoglobin bounds");
  if (!(std::isfinite(options.gain_min) && options.gain_min >= 0 && options.gain_max >= options.gain_min &&
        options.gain_max > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--gain-range: expected 0 <= MIN <= MAX and MAX > 0, got {}:{}", options.gain_min,
                            options.gain_max));
  }
  const WavelengthGrid& grid = options.grid;
  if (grid.first_nm() < measured.wavelengths_nm.front() - 1e-9 ||
      grid.last_nm() > measured.wavelengths_nm.back() + 1e-9) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: spectra cover {}–{} nm, which does not cover the fit range {}–{} nm",
                            measured.origin, measured.wavelengths_nm.front(), measured.wavelengths_nm.back(),
                            grid.first_nm(), grid.last_nm()));
  }
  for (FreeParameter p : options.free) {
    if (p == FreeParameter::kScatteringScale && options.model != SkinModel::kKubelkaMunk) {
      throw Error(ErrorCode::kInvalidArgument,
                  "--free: scattering_scale (the two-flux scattering factor) applies to --model km only");
    }
  }
  std::vector<Spectrum> spectra;
  for (const std::string& name : measured.column_names)
    spectra.push_back(measured.resampled(name, grid));

  SkinFitResult result;
  result.skin = start;
  if (!options.free.empty()) {
    // Outer fit: the shared structure minimising the mean squared RMS over the set.
    const auto structure_at = [&](const std::vector<double>& u) {
      SkinParameters skin = start;
      for (std::size_t k = 0; k < options.free.size(); ++k)
        structural(skin, options.free[k]) = from_unbounded(options.free[k], u[k]);
      return skin;
    };
    const Objective objective = [&](const std::vector<double>& u) {
      const std::vector<SpectrumFit> fits = fit_all(spectra, measured.column_names, structure_at(u), options);
      double sum = 0;
      for (const SpectrumFit& fit : fits)
        sum += fit.rms * fit.rms;
      return sum / fits.size();
    };
    std::vector<double> u0, step;
    for (FreeParameter p : options.free) {
      u0.push_back(to_unbounded(p, structural(result.skin, p)));
      step.push_back(is_fraction(p) ? 0.8 : 0.4);
    }
    const std::vector<double> u = nelder_mead(objective, u0, step, options.max_outer_evaluations, 1e-6,
                                              nullptr, &result.outer_evaluations);
    result.skin = structure_at(u);
  }
  result.spectra = fit_all(spectra, measured.column_names, result.skin, options);
  std::vector<double> rms;
  for (const SpectrumFit& fit : result.spectra)
    rms.push_back(fit.rms);
  result.median_rms = quantile(rms, 0.5);
  result.p90_rms = quantile(rms, 0.9);
  result.mean_rms = std::accumulate(rms.begin(), rms.end(), 0.0) / rms.size();
  result.max_rms = *std::max_element(rms.begin(), rms.end());
  // The melanin order against the skin's colour: ITA° of each measured spectrum over the visible range
  // (not R(650) of the fit grid: with a free gain the brightness at one wavelength is half the gain's).
  std::vector<double> melanin, ita;
  for (SpectrumFit& fit : result.spectra) {
    fit.ita_degrees = measured_ita_degrees(measured, fit.name);
    melanin.push_back(fit.melanin_fraction), ita.push_back(fit.ita_degrees);
  }
  const bool every_ita = std::all_of(ita.begin(), ita.end(), [](double a) { return std::isfinite(a); });
  if (every_ita) result.melanin_order_spearman = spearman_rank_correlation(melanin, ita);
  return result;
}

namespace {

std::vector<double> average_ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> ranks(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && values[order[j + 1]] == values[order[i]])
      ++j;
    for (std::size_t k = i; k <= j; ++k)
      ranks[order[k]] = 0.5 * double(i + j);  // ties share their average rank
    i = j + 1;
  }
  return ranks;
}

}  // namespace

std::array<double, 3> cielab_d65(const Spectrum& reflectance) {
  const WavelengthGrid& grid = reflectance.grid();
  const Spectrum d65 = light_spectrum("D65", grid);
  const std::array<double, 3> xyz = tristimulus_xyz(reflectance, d65);
  const std::array<double, 3> white = tristimulus_xyz(Spectrum(grid, 1.0), d65);
  // CIE 015:2018 Eq 8.1–8.4: the cube root, with its linear segment below (6/29)³.
  const auto f = [](double t) {
    constexpr double delta = 6.0 / 29.0;
    return t > delta * delta * delta ? std::cbrt(t) : t / (3 * delta * delta) + 4.0 / 29.0;
  };
  const double fx = f(xyz[0] / white[0]), fy = f(xyz[1] / white[1]), fz = f(xyz[2] / white[2]);
  return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

double individual_typology_angle_degrees(const Spectrum& reflectance) {
  const std::array<double, 3> lab = cielab_d65(reflectance);
  constexpr double kDegreesPerRadian = 57.295779513082320876;
  return std::atan2(lab[0] - 50, lab[2]) * kDegreesPerRadian;
}

double measured_ita_degrees(const SpectralTable& measured, const std::string& column) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (measured.wavelengths_nm.empty()) return nan;
  const double first = std::max(380.0, 5 * std::ceil(measured.wavelengths_nm.front() / 5 - 1e-9));
  const double last = std::min(780.0, 5 * std::floor(measured.wavelengths_nm.back() / 5 + 1e-9));
  if (first > 400 || last < 700) return nan;
  return individual_typology_angle_degrees(measured.resampled(column, WavelengthGrid(first, last, 5)));
}

double spearman_rank_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("spearman_rank_correlation: {} and {} values", a.size(), b.size()));
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (a.size() < 3) return nan;
  const std::vector<double> ra = average_ranks(a), rb = average_ranks(b);
  const double mean = 0.5 * double(a.size() - 1);
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    ab += (ra[i] - mean) * (rb[i] - mean), aa += (ra[i] - mean) * (ra[i] - mean),
        bb += (rb[i] - mean) * (rb[i] - mean);
  return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : nan;
}

}  // namespace perfuse::spectral
