// The Finlayson–Hubel solver (docs/science.md §2.1, Eq 3.7 and 3.10) with uneven-illumination correction.
#include "perfuse/capture/spectral_calibration.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <Eigen/Dense>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/version.h"
#include "perfuse/capture/nnls.h"
#include "perfuse/capture/spring_interpolation.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::capture {

namespace {

const char* const kChannelNames[3] = {"R", "G", "B"};

// The regularised system of Eq 3.10 for one channel: data rows of `patches`, then σ' S, then α' M.
struct ChannelSystem {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};

ChannelSystem channel_system(const Eigen::MatrixXd& D, const Eigen::VectorXd& P, const std::vector<int>& rows,
                             double sigma, double alpha, const std::array<bool, 2>& free_end,
                             double row_norm) {
  const int l = static_cast<int>(D.cols());
  const int clamped = (free_end[0] ? 0 : 1) + (free_end[1] ? 0 : 1);
  const int n = static_cast<int>(rows.size());
  ChannelSystem system{Eigen::MatrixXd::Zero(n + (l - 2) + clamped, l),
                       Eigen::VectorXd::Zero(n + (l - 2) + clamped)};
  for (int i = 0; i < n; ++i) {
    system.A.row(i) = D.row(rows[i]);
    system.b[i] = P[rows[i]];
  }
  const double smooth = sigma * row_norm / std::sqrt(6.0);
  for (int k = 0; k < l - 2; ++k) {
    system.A(n + k, k) = smooth;
    system.A(n + k, k + 1) = -2 * smooth;
    system.A(n + k, k + 2) = smooth;
  }
  int row = n + l - 2;
  if (!free_end[0]) system.A(row++, 0) = alpha * row_norm;
  if (!free_end[1]) system.A(row++, l - 1) = alpha * row_norm;
  return system;
}

// The index of the last (largest σ, candidates ascending) score within (1 + slack) of the smallest.
int smoothest_within(const std::vector<double>& scores, double slack) {
  const double minimum = *std::min_element(scores.begin(), scores.end());
  int chosen = 0;
  for (int k = 0; k < static_cast<int>(scores.size()); ++k)
    if (scores[k] <= minimum * (1 + slack)) chosen = k;
  return chosen;
}

// Generalised cross-validation of Eq 3.10 without f ≥ 0: with X the data rows and A the whole system,
// f = (AᵀA)⁻¹ Xᵀ P, the influence matrix H = X (AᵀA)⁻¹ Xᵀ, GCV = (‖X f − P‖² / n) / (1 − tr H / n)².
double gcv_score(const Eigen::MatrixXd& D, const Eigen::VectorXd& P, const std::vector<int>& rows,
                 double sigma, double alpha, const std::array<bool, 2>& free_end, double row_norm) {
  const ChannelSystem system = channel_system(D, P, rows, sigma, alpha, free_end, row_norm);
  const int n = static_cast<int>(rows.size());
  const Eigen::MatrixXd X = system.A.topRows(n);
  const Eigen::VectorXd b = system.b.head(n);
  const Eigen::LDLT<Eigen::MatrixXd> normal(system.A.transpose() * system.A);
  const Eigen::VectorXd f = normal.solve(X.transpose() * b);
  const double trace = (X * normal.solve(X.transpose())).trace();
  const double denominator = std::pow(std::max(1 - trace / n, 1e-12), 2);
  return (X * f - b).squaredNorm() / n / denominator;
}

// −2 log of the marginal likelihood (the Bayesian evidence, MacKay 1992) of the patch values under the
// linear model P = X f + e, e ~ N(0, s² I), with the prior of Eq 3.10's penalty: f ~ exp(−fᵀ Q f / 2s²),
// Q = σ'² SᵀS + α'² MᵀM. Q's null space (a ramp where one end is free) has a flat prior, so the evidence is
// the restricted one: with H = XᵀX + Q, E = min_f ‖X f − P‖² + fᵀ Q f and m = l − rank Q,
// −2 log ev = (n − m) log(E / (n − m)) + log det H − log pdet Q + constants, the noise level s² profiled out
// (ŝ² = E / (n − m)).
// Also gives the profiled noise level ŝ² = E / (n − m): the patch noise the evidence reads into the fit.
struct Evidence {
  double minus_two_log = 0;
  double noise_variance = 0;  // ŝ², in the patch values' units squared
};

Evidence evidence_score(const Eigen::MatrixXd& D, const Eigen::VectorXd& P, const std::vector<int>& rows,
                        double sigma, double alpha, const std::array<bool, 2>& free_end, double row_norm) {
  const ChannelSystem system = channel_system(D, P, rows, sigma, alpha, free_end, row_norm);
  const int n = static_cast<int>(rows.size());
  const Eigen::MatrixXd X = system.A.topRows(n);
  const Eigen::MatrixXd penalty = system.A.bottomRows(system.A.rows() - n);
  const Eigen::MatrixXd Q = penalty.transpose() * penalty;
  const Eigen::LDLT<Eigen::MatrixXd> H(X.transpose() * X + Q);
  const Eigen::VectorXd f = H.solve(X.transpose() * system.b.head(n));
  const double energy = (X * f - system.b.head(n)).squaredNorm() + f.dot(Q * f);
  const Eigen::VectorXd q = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Q).eigenvalues();
  double log_pdet = 0;
  int rank = 0;
  for (int k = 0; k < q.size(); ++k)
    if (q[k] > 1e-10 * q.maxCoeff()) log_pdet += std::log(q[k]), ++rank;
  const int dof = n - (static_cast<int>(q.size()) - rank);
  double log_det = 0;
  for (int k = 0; k < H.vectorD().size(); ++k)
    log_det += std::log(std::max(H.vectorD()[k], 1e-300));
  return {dof * std::log(std::max(energy, 1e-300) / dof) + log_det - log_pdet, energy / dof};
}

// The learned prior's curve for one channel (docs/calibration.md, "A prior learned from measured cameras"),
// in the evidence's dimensionless units (X = the data rows over their RMS row norm, b = the patch values
// over their mean): f = κ μ + Σ a_k v_k with κ free (flat prior: the scale is unknown) and a_k ~ N(0, s²
// var_k / λ), so with Z = [X μ, X V] and R = diag(0, λ / var): θ = (ZᵀZ + R)⁻¹ Zᵀ b,
// E = ‖Z θ − b‖² + θᵀ R θ and −2 log ev = (n − 1) log(E / (n − 1)) + log det(ZᵀZ + R) − Σ log(λ / var_k),
// the restricted evidence of the smoothness prior's form, s² profiled. λ by that evidence over 10^(q/4),
// q = −20 … 8; the curve clipped at 0 (the sign constraint is not part of this prior).
struct LearnedFit {
  Eigen::VectorXd curve;
  double lambda = 0;
  double minus_two_log = 0;
};

LearnedFit learned_prior_fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& b, const CameraPrior& prior,
                             int channel) {
  const int n = static_cast<int>(X.rows()), l = static_cast<int>(X.cols());
  const int k = static_cast<int>(prior.components[channel].size());
  Eigen::MatrixXd basis(l, k + 1);
  for (int j = 0; j < l; ++j) {
    basis(j, 0) = prior.mean[channel][j];
    for (int m = 0; m < k; ++m)
      basis(j, m + 1) = prior.components[channel][m][j];
  }
  const Eigen::MatrixXd Z = X * basis;
  LearnedFit best;
  best.minus_two_log = std::numeric_limits<double>::infinity();
  for (int q = -20; q <= 8; ++q) {
    const double lambda = std::pow(10.0, q / 4.0);
    Eigen::VectorXd weights = Eigen::VectorXd::Zero(k + 1);
    double log_prior = 0;
    for (int m = 0; m < k; ++m) {
      weights[m + 1] = lambda / prior.variances[channel][m];
      log_prior += std::log(weights[m + 1]);
    }
    const Eigen::MatrixXd H = Z.transpose() * Z + Eigen::MatrixXd(weights.asDiagonal());
    const Eigen::LDLT<Eigen::MatrixXd> factor(H);
    const Eigen::VectorXd theta = factor.solve(Z.transpose() * b);
    const double energy = (Z * theta - b).squaredNorm() + theta.dot(weights.cwiseProduct(theta));
    double log_det = 0;
    for (int m = 0; m < factor.vectorD().size(); ++m)
      log_det += std::log(std::max(factor.vectorD()[m], 1e-300));
    const double score = (n - 1) * std::log(std::max(energy, 1e-300) / (n - 1)) + log_det - log_prior;
    if (score < best.minus_two_log) {
      best.minus_two_log = score;
      best.lambda = lambda;
      best.curve = (basis * theta).cwiseMax(0.0);
    }
  }
  return best;
}

std::vector<double> default_sigma_candidates() {
  std::vector<double> candidates;
  for (int k = -16; k <= 4; ++k)
    candidates.push_back(std::pow(10.0, k / 4.0));
  return candidates;
}

// Irradiance per patch from the neutral patches (|rgb| / neutral reflectance), spring-interpolated.
std::vector<double> patch_irradiance(const Chart& chart, const ChartSamples& samples,
                                     const std::vector<bool>& usable, std::vector<std::string>& warnings) {
  const int count = chart.patch_count();
  std::vector<double> values(count, 0.0);
  std::vector<bool> known(count, false);
  double sum = 0;
  int knowns = 0;
  for (int patch : chart.neutral_patches) {
    if (!usable[patch]) continue;
    const auto& rgb = samples.patches[patch].rgb;
    const double length = std::sqrt(rgb[0] * rgb[0] + rgb[1] * rgb[1] + rgb[2] * rgb[2]);
    const double reflectance = chart.mean_reflectance(patch);
    if (length <= 0 || reflectance <= 0) continue;
    values[patch] = length / reflectance;
    known[patch] = true;
    sum += values[patch];
    ++knowns;
  }
  if (knowns == 0) {
    warnings.push_back("no usable neutral patch: uneven illumination not corrected");
    return std::vector<double>(count, 1.0);
  }
  for (int p = 0; p < count; ++p)
    if (known[p]) values[p] /= sum / knowns;
  return spring_interpolation(chart.rows, chart.columns, values, known);
}

// The quadratic surface's terms {1, x, y, x², x y, y²} at a patch grid position; a term the grid cannot
// resolve (x² with fewer than 3 columns, …) is 0.
std::array<double, 6> surface_terms(int rows, int columns, double x_patches, double y_patches) {
  const double x = x_patches / columns - 0.5, y = y_patches / rows - 0.5;
  return {1.0,
          columns >= 2 ? x : 0.0,
          rows >= 2 ? y : 0.0,
          columns >= 3 ? x * x : 0.0,
          rows >= 2 && columns >= 2 ? x * y : 0.0,
          rows >= 3 ? y * y : 0.0};
}

std::array<double, 6> patch_terms(const Chart& chart, int patch) {
  return surface_terms(chart.rows, chart.columns, patch % chart.columns + 0.5, patch / chart.columns + 0.5);
}

// Least squares with the unused (all-zero) columns dropped.
Eigen::VectorXd solve_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  return A.colPivHouseholderQr().solve(b);
}

int matrix_rank(const Eigen::MatrixXd& D, const std::vector<int>& rows) {
  Eigen::MatrixXd used(rows.size(), D.cols());
  for (std::size_t i = 0; i < rows.size(); ++i)
    used.row(i) = D.row(rows[i]);
  const Eigen::VectorXd singular = Eigen::JacobiSVD<Eigen::MatrixXd>(used).singularValues();
  int rank = 0;
  for (int k = 0; k < singular.size(); ++k)
    if (singular[k] > 1e-3 * singular[0]) ++rank;
  return rank;
}

// The problem calibrate_linear solves once its patches are chosen: the chart's spectra as D = Rᵀ Δλ (Eq 3.7;
// #patches by l, l wavelengths), which patches are usable, the scale of D's rows, the candidate σs and the
// cross-validation folds. Fixed for the whole calibration; the irradiance and the curves are in the result.
struct LinearProblem {
  LinearProblem(const Chart& chart_, const ChartSamples& samples_, const CalibrationOptions& options_)
      : chart(chart_), samples(samples_), options(options_) {}
  const Chart& chart;
  const ChartSamples& samples;
  const CalibrationOptions& options;
  std::vector<bool> usable;        // #patches: neither saturated nor empty
  int n = 0;                       // usable patches (result.used_patches.size())
  int l = 0;                       // wavelengths on the chart's grid
  Eigen::MatrixXd D;               // #patches by l
  double row_norm = 0;             // RMS norm of D's used rows: scales σ and α (Eq 3.10)
  std::vector<double> candidates;  // σ, ascending; one when given
  int folds = 0;                   // cross-validation folds (n: leave-one-out)
};

// The grid, the patch count and σ, α: fails with a message naming what does not match.
void check_calibration_inputs(const Chart& chart, const ChartSamples& samples,
                              const CalibrationOptions& options) {
  const spectral::WavelengthGrid& grid = chart.grid();
  if (grid != options.grid)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("calibration: the chart {} is on {} but the calibration grid is {}", chart.origin,
                            grid.to_string(), options.grid.to_string()));
  if (static_cast<int>(samples.patches.size()) != chart.patch_count())
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("calibration: the samples hold {} patches but the chart {} has {} ({} x {}): samples of "
                    "another chart?",
                    samples.patches.size(), chart.origin, chart.patch_count(), chart.rows, chart.columns));
  if (!(options.alpha >= 0) || (options.sigma && !(*options.sigma >= 0)))
    throw Error(ErrorCode::kInvalidArgument, "calibration: sigma and alpha must be >= 0");
}

// Which patches are usable (#patches): saturated or empty patches are excluded, never used silently; each
// exclusion is a warning in `result`, the usable ones go to result.used_patches. Fails below 3.
std::vector<bool> usable_patches(const Chart& chart, const ChartSamples& samples, CalibrationResult& result) {
  std::vector<bool> usable(chart.patch_count(), true);
  for (int p = 0; p < chart.patch_count(); ++p) {
    const PatchSample& sample = samples.patches[p];
    if (sample.saturated_pixels > 0) {
      usable[p] = false;
      result.warnings.push_back(fmt::format("patch {} ({}): {} of {} pixels saturated: excluded", p + 1,
                                            chart.patch_names[p], sample.saturated_pixels, sample.pixels));
    } else if (sample.pixels <= 0) {
      usable[p] = false;
      result.warnings.push_back(
          fmt::format("patch {} ({}): no pixels sampled: excluded", p + 1, chart.patch_names[p]));
    } else {
      result.used_patches.push_back(p);
    }
  }
  const int n = static_cast<int>(result.used_patches.size());
  if (n < 3)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("calibration: only {} usable patches (expected at least 3; saturated patches are "
                            "excluded: lower the exposure)",
                            n));
  return usable;
}

// D = Rᵀ Δλ over all patches (#patches by #wavelengths) and the RMS norm of its used rows.
void build_spectra(LinearProblem& problem, const std::vector<int>& used_patches) {
  const Chart& chart = problem.chart;
  const spectral::WavelengthGrid& grid = chart.grid();
  problem.l = grid.size();
  problem.D.resize(chart.patch_count(), problem.l);
  for (int p = 0; p < chart.patch_count(); ++p)
    for (int k = 0; k < problem.l; ++k)
      problem.D(p, k) = chart.reflectances[p][k] * grid.step_nm();
  double row_norm = 0;
  for (int p : used_patches)
    row_norm += problem.D.row(p).squaredNorm();
  problem.row_norm = std::sqrt(row_norm / problem.n);
}

// result.chart_rank: independent spectra among the used patches. Below l the curves are shaped by σ: a
// warning, or an error when σ is given as 0.
void check_chart_rank(const LinearProblem& problem, CalibrationResult& result) {
  const CalibrationOptions& options = problem.options;
  result.chart_rank = matrix_rank(problem.D, result.used_patches);
  if (result.chart_rank >= problem.l) return;
  if (options.sigma && *options.sigma == 0)
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("calibration: the chart gives only {} independent patch spectra for {} wavelengths "
                    "({}): too few patches for this resolution; give sigma > 0 (for example 0.01, or "
                    "leave it out to cross-validate) or a coarser --wavelengths",
                    result.chart_rank, problem.l, problem.chart.grid().to_string()));
  result.warnings.push_back(
      fmt::format("the chart gives {} independent patch spectra for {} wavelengths: the "
                  "curves are shaped by the smoothness sigma",
                  result.chart_rank, problem.l));
}

// The σs to choose from (ascending): the one given, the caller's candidates, or 10^(k/4), k = −16 … 4.
std::vector<double> sigma_candidates(const CalibrationOptions& options) {
  return options.sigma
             ? std::vector<double>{*options.sigma}
             : (options.sigma_candidates.empty() ? default_sigma_candidates() : options.sigma_candidates);
}

// The number of cross-validation folds for n patches (n: leave-one-out); fails on folds 1 or < 0 and on a
// negative slack.
int fold_count(const CalibrationOptions& options, int n) {
  if (options.folds < 0 || options.folds == 1)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("calibration: folds must be 0 (leave-one-out) or >= 2, got {}", options.folds));
  if (!(options.cross_validation_slack >= 0))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("calibration: cross_validation_slack must be >= 0, got {}",
                            options.cross_validation_slack));
  return options.folds == 0 ? n : std::min(options.folds, n);
}

// The σ rule in words, for the report (CalibrationResult::cross_validation_rule).
std::string sigma_rule_text(const CalibrationOptions& options, int folds, int n) {
  const std::string folds_name = folds == n ? std::string("leave-one-out") : fmt::format("{}-fold", folds);
  std::string rule;
  switch (options.sigma_rule) {
    case SigmaRule::kCrossValidationAndGcv:
      rule = fmt::format(
          "the larger of the sigmas chosen by {} cross-validation over the patches{}, each the "
          "largest within {:g} % of its smallest score",
          folds_name, options.generalised_cross_validation ? " and by GCV" : "",
          100 * options.cross_validation_slack);
      break;
    case SigmaRule::kEvidence:
      rule =
          "Bayesian evidence: the sigma of the largest marginal likelihood of the patches under the "
          "smoothness prior (noise level profiled out)";
      break;
  }
  if (options.prior)
    rule += fmt::format("; per channel the prior learned from {} instead where its evidence is larger",
                        options.prior->description);
  return rule;
}

// One channel's patch values over the current irradiance, P (#patches, 0 at unused patches), and the mean
// |P| over the used patches (every relative score divides by it).
struct ChannelObservations {
  Eigen::VectorXd P;
  double mean = 0;
};

ChannelObservations channel_observations(const LinearProblem& problem, const CalibrationResult& result,
                                         int c) {
  ChannelObservations observations{Eigen::VectorXd::Zero(problem.chart.patch_count()), 0};
  for (int p : result.used_patches)
    observations.P[p] = problem.samples.patches[p].rgb[c] / result.irradiance[p];
  double mean_observation = 0;
  for (int p : result.used_patches)
    mean_observation += std::abs(observations.P[p]);
  observations.mean = std::max(mean_observation / problem.n, 1e-300);
  return observations;
}

// Each used patch's uncertainty u in channel c (in the order of result.used_patches): its sampled
// uncertainty over its irradiance, at least `floor` times the mean observation (SigmaChoice::chi_squared
// with CalibrationOptions::uncertainty_floor; the misfit check's measured noise with noise_check_floor).
std::vector<double> patch_uncertainties(const LinearProblem& problem, const CalibrationResult& result, int c,
                                        const ChannelObservations& observed, double floor) {
  std::vector<double> uncertainty;
  for (int p : result.used_patches)
    uncertainty.push_back(
        std::max(problem.samples.patches[p].uncertainty[c] / result.irradiance[p], floor * observed.mean));
  return uncertainty;
}

// Per used patch of channel c the χ² weight 1 / u² (#patches, patch_uncertainties); and in `choice` the
// measured noise (RMS u at least noise_check_floor, relative to the mean; 0 when no uncertainty was
// measured: no misfit check).
std::vector<double> patch_weights(const LinearProblem& problem, const CalibrationResult& result, int c,
                                  const ChannelObservations& observed, SigmaChoice& choice) {
  const CalibrationOptions& options = problem.options;
  bool measured = false;
  for (int p : result.used_patches)
    measured |= problem.samples.patches[p].uncertainty[c] > 0;
  double measured_variance = 0;
  for (double u : patch_uncertainties(problem, result, c, observed, options.noise_check_floor))
    measured_variance += u * u / problem.n;
  // No uncertainty measured at all (samples made by hand): no misfit check.
  choice.measured_noise = measured ? std::sqrt(measured_variance) / observed.mean : 0;
  std::vector<double> weight(problem.chart.patch_count(), 0.0);
  const std::vector<double> uncertainty =
      patch_uncertainties(problem, result, c, observed, options.uncertainty_floor);
  for (int i = 0; i < problem.n; ++i)
    weight[result.used_patches[i]] = 1 / (uncertainty[i] * uncertainty[i]);
  return weight;
}

// The learned prior's own representation error seen by used patch i of channel c, as a variance in the
// patch values' units: peak² · mean over the training cameras of (D_p r)², r a camera's leave-one-out
// residual (CameraPrior::held_out_residuals, unit peak) and peak the learned curve's.
std::vector<double> representation_variances(const LinearProblem& problem, const CalibrationResult& result,
                                             const CameraPrior& prior, int c, double peak) {
  std::vector<double> variance(problem.n, 0.0);
  const auto& residuals = prior.held_out_residuals[c];
  for (const std::vector<double>& residual : residuals) {
    const Eigen::Map<const Eigen::VectorXd> r(residual.data(), static_cast<Eigen::Index>(residual.size()));
    for (int i = 0; i < problem.n; ++i)
      variance[i] += std::pow(peak * problem.D.row(result.used_patches[i]).dot(r), 2) / residuals.size();
  }
  return variance;
}

// CalibrationOptions::prior for channel c: the learned prior against the smoothness prior at its chosen σ
// (whose evidence choose_sigma computed in the same dimensionless units; docs/calibration.md, "A prior
// learned from measured cameras"); `curve` (the smoothness prior's) is replaced where the learned prior's
// evidence is larger, unless the learned curve misfits the patches — a camera unlike the measured ones: its
// χ² per patch against each patch's uncertainty with the prior's own representation error added
// (CalibrationOptions::prior_representation_error) over prior_chi_squared_limit, and its χ² against the
// uncertainties alone over prior_chi_squared_ratio times the smoothness curve's.
void choose_learned_prior(const LinearProblem& problem, const ChannelObservations& observed,
                          CalibrationResult& result, int c, Eigen::VectorXd& curve) {
  const CalibrationOptions& options = problem.options;
  const std::vector<int>& rows = result.used_patches;
  SigmaChoice& choice = result.sigma_choice[c];
  const int n = problem.n;
  Eigen::MatrixXd X(n, problem.l);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    X.row(i) = problem.D.row(rows[i]) / problem.row_norm;
    b[i] = observed.P[rows[i]] / observed.mean;
  }
  const double smooth = choice.evidence[choice.chosen] + choice.evidence_minimum;
  const LearnedFit learned = learned_prior_fit(X, b, *options.prior, c);
  choice.prior_lambda = learned.lambda;
  choice.prior_evidence_margin = smooth - learned.minus_two_log;
  const Eigen::VectorXd learned_curve = learned.curve * (observed.mean / problem.row_norm);
  const std::vector<double> uncertainty =
      patch_uncertainties(problem, result, c, observed, options.uncertainty_floor);
  const std::vector<double> representation =
      options.prior_representation_error
          ? representation_variances(problem, result, *options.prior, c, learned_curve.maxCoeff())
          : std::vector<double>(n, 0.0);
  double chi = 0, chi_represented = 0;
  for (int i = 0; i < n; ++i) {
    const double squared = std::pow(problem.D.row(rows[i]).dot(learned_curve) - observed.P[rows[i]], 2);
    chi += squared / (uncertainty[i] * uncertainty[i]) / n;
    chi_represented += squared / (uncertainty[i] * uncertainty[i] + representation[i]) / n;
  }
  choice.prior_chi_squared = chi;
  choice.prior_chi_squared_represented = chi_represented;
  // The limit asks whether the misfit exceeds what the photo's noise and the prior's own representation
  // error allow; the ratio compares the two curves against the same patch uncertainties.
  const double smooth_chi = choice.chi_squared.empty() ? 0 : choice.chi_squared[choice.chosen];
  choice.prior_misfit =
      chi_represented > options.prior_chi_squared_limit && chi > options.prior_chi_squared_ratio * smooth_chi;
  choice.learned_prior = choice.prior_evidence_margin > 0 && !choice.prior_misfit;
  if (choice.learned_prior) curve = learned_curve;
}

// Every candidate σ's scores for channel c into `choice`: χ² and the evidence of the fit on all used
// patches, the held-out RMS of the cross-validation folds and, when asked, GCV (all relative to the mean).
void score_sigma_candidates(const LinearProblem& problem, const CalibrationResult& result, int c,
                            const ChannelObservations& observed, const std::vector<double>& weight,
                            SigmaChoice& choice) {
  const CalibrationOptions& options = problem.options;
  const Eigen::MatrixXd& D = problem.D;
  const Eigen::VectorXd& P = observed.P;
  const std::vector<int>& used = result.used_patches;
  const int n = problem.n;
  // The evidence in dimensionless units (D over its RMS row norm, P over its mean), so that it compares
  // with the learned prior's (choose_learned_prior); a constant per channel against D and P themselves.
  const Eigen::MatrixXd X = D / problem.row_norm;
  const Eigen::VectorXd b = P / observed.mean;
  for (double sigma : problem.candidates) {
    {
      const ChannelSystem system =
          channel_system(D, P, used, sigma, options.alpha, options.free_ends[c], problem.row_norm);
      const Eigen::VectorXd f = nnls(system.A, system.b);
      double chi = 0;
      for (int p : used)
        chi += std::pow(D.row(p).dot(f) - P[p], 2) * weight[p];
      choice.chi_squared.push_back(chi / n);
      const Evidence evidence = evidence_score(X, b, used, sigma, options.alpha, options.free_ends[c], 1.0);
      choice.evidence.push_back(evidence.minus_two_log);
      choice.profiled_noise.push_back(std::sqrt(evidence.noise_variance));
    }
    double squared = 0;
    for (int fold = 0; fold < problem.folds; ++fold) {
      std::vector<int> train, held_out;
      for (int i = 0; i < n; ++i)
        (i % problem.folds == fold ? held_out : train).push_back(used[i]);
      const ChannelSystem system =
          channel_system(D, P, train, sigma, options.alpha, options.free_ends[c], problem.row_norm);
      const Eigen::VectorXd f = nnls(system.A, system.b);
      for (int p : held_out)
        squared += std::pow(D.row(p).dot(f) - P[p], 2);
    }
    choice.held_out_rms.push_back(std::sqrt(squared / n) / observed.mean);
    if (options.generalised_cross_validation)
      choice.gcv_rms.push_back(
          std::sqrt(gcv_score(D, P, used, sigma, options.alpha, options.free_ends[c], problem.row_norm)) /
          observed.mean);
  }
}

// choice.by_* and choice.chosen from the scores, by options.sigma_rule (the evidence rebased to its least).
void pick_sigma(const CalibrationOptions& options, SigmaChoice& choice) {
  // Cross-validation and GCV: the smoothest σ whose score is within `cross_validation_slack` of its
  // best (with 24 patches the scores are flat over decades of σ, and the smallest σ there over-fits).
  // The evidence has no flat stretch: its Occam factor (log det H − log pdet Q) grows with every
  // direction the data are allowed to fit, so it takes its maximum (docs/calibration.md, "Choosing σ").
  choice.by_cross_validation = smoothest_within(choice.held_out_rms, options.cross_validation_slack);
  if (options.generalised_cross_validation)
    choice.by_gcv = smoothest_within(choice.gcv_rms, options.cross_validation_slack);
  const double least_evidence = *std::min_element(choice.evidence.begin(), choice.evidence.end());
  for (double& e : choice.evidence)
    e -= least_evidence;
  choice.evidence_minimum = least_evidence;
  choice.by_evidence = static_cast<int>(std::min_element(choice.evidence.begin(), choice.evidence.end()) -
                                        choice.evidence.begin());
  switch (options.sigma_rule) {
    case SigmaRule::kCrossValidationAndGcv:
      choice.chosen = std::max(choice.by_cross_validation, choice.by_gcv);
      break;
    case SigmaRule::kEvidence:
      // The misfit check: where the evidence's profiled noise is several times what the patches'
      // measured uncertainties say, the residual is the model's (a spiky camera x light curve the
      // smoothness prior cannot follow, an irradiance misfit), not noise, and the evidence, reading
      // it as noise, smooths too much; its σ is then an upper bound and cross-validation, which
      // measures the prediction error whatever its cause, decides below it.
      choice.noise_ratio =
          choice.measured_noise > 0 ? choice.profiled_noise[choice.by_evidence] / choice.measured_noise : 0;
      choice.misfit_guard =
          options.evidence_noise_ratio_limit > 0 && choice.noise_ratio > options.evidence_noise_ratio_limit;
      choice.chosen = choice.misfit_guard
                          ? std::min(choice.by_evidence, std::max(choice.by_cross_validation, choice.by_gcv))
                          : choice.by_evidence;
      break;
  }
}

// Channel c's σ from the candidates (Eq 3.10 scored by cross-validation over the patches, GCV and the
// evidence): the whole scan, with the chosen index.
SigmaChoice choose_sigma(const LinearProblem& problem, const CalibrationResult& result, int c,
                         const ChannelObservations& observed) {
  SigmaChoice choice;
  choice.candidates = problem.candidates;
  const std::vector<double> weight = patch_weights(problem, result, c, observed, choice);
  score_sigma_candidates(problem, result, c, observed, weight, choice);
  pick_sigma(problem.options, choice);
  return choice;
}

// Channel c's curve for the current irradiance (NNLS of Eq 3.10), σ chosen first when `choose`; sets the
// channel's σ, scan, curve and residual in `result` and its observations in P.
void solve_channel(const LinearProblem& problem, CalibrationResult& result, int c, bool choose,
                   Eigen::VectorXd& P) {
  const CalibrationOptions& options = problem.options;
  const ChannelObservations observed = channel_observations(problem, result, c);
  P = observed.P;
  if (choose) {
    SigmaChoice choice = choose_sigma(problem, result, c, observed);
    result.cross_validation_rms[c] = choice.held_out_rms[choice.chosen];
    result.sigma[c] = problem.candidates[choice.chosen];
    result.sigma_choice[c] = std::move(choice);
  } else if (problem.candidates.size() == 1) {
    result.sigma[c] = problem.candidates.front();
  }
  const ChannelSystem system = channel_system(problem.D, P, result.used_patches, result.sigma[c],
                                              options.alpha, options.free_ends[c], problem.row_norm);
  Eigen::VectorXd f = nnls(system.A, system.b);
  if (choose && options.prior) choose_learned_prior(problem, observed, result, c, f);
  result.response.curves[c] =
      spectral::Spectrum(problem.chart.grid(), std::vector<double>(f.data(), f.data() + problem.l));
  double squared = 0;
  for (int p : result.used_patches)
    squared += std::pow(problem.D.row(p).dot(f) - P[p], 2);
  result.residual_rms[c] = std::sqrt(squared / problem.n) / observed.mean;
}

// Every channel's curve for the current irradiance (solve_channel); P: the three channels' observations.
void solve_channels(const LinearProblem& problem, CalibrationResult& result, bool choose,
                    std::array<Eigen::VectorXd, 3>& P) {
  for (int c = 0; c < 3; ++c)
    solve_channel(problem, result, c, choose, P[c]);
}

// The illumination model to use (never kAuto): kSpring without illumination correction.
IlluminationModel illumination_model(const LinearProblem& problem) {
  const CalibrationOptions& options = problem.options;
  const Chart& chart = problem.chart;
  if (!options.correct_illumination) return IlluminationModel::kSpring;
  if (options.illumination_model != IlluminationModel::kAuto) return options.illumination_model;
  // Spring interpolation interpolates well only inside the neutral patches' span: it needs them in the
  // first and last rows and columns (the thesis' ColorChecker DC has white patches round its border).
  bool top = false, bottom = false, left = false, right = false;
  for (int p : chart.neutral_patches) {
    if (!problem.usable[p]) continue;
    top |= p / chart.columns == 0, bottom |= p / chart.columns == chart.rows - 1;
    left |= p % chart.columns == 0, right |= p % chart.columns == chart.columns - 1;
  }
  return (top && bottom && left && right) || problem.n < 12 ? IlluminationModel::kSpring
                                                            : IlluminationModel::kSurface;
}

constexpr int kSurfaceTerms = 6;  // {1, x, y, x², x y, y²}

// What the surface fit weighs and normalises by: per channel 1 / mean |observation|, and the patches whose
// mean irradiance is 1 (the usable neutral ones, else every used patch).
struct SurfaceFit {
  std::array<double, 3> weight{};
  std::vector<int> normalising;
};

SurfaceFit surface_fit(const LinearProblem& problem, const CalibrationResult& result) {
  SurfaceFit fit;
  for (int c = 0; c < 3; ++c) {
    double mean = 0;
    for (int p : result.used_patches)
      mean += std::abs(problem.samples.patches[p].rgb[c]);
    fit.weight[c] = 1 / std::max(mean / problem.n, 1e-300);
  }
  for (int p : problem.chart.neutral_patches)
    if (problem.usable[p]) fit.normalising.push_back(p);
  if (fit.normalising.empty()) fit.normalising = result.used_patches;
  return fit;
}

// The linear joint solve in w = 1 / e and the three curves (w · observed = D f, f unconstrained, the
// regulariser of Eq 3.10 at result.sigma, mean w 1 over the normalising patches as a heavy row); sets
// result.irradiance = 1 / w per patch. Returns whether w > 0 at every patch (where not, irradiance 1).
bool joint_irradiance(const LinearProblem& problem, CalibrationResult& result, const SurfaceFit& fit,
                      const std::array<Eigen::VectorXd, 3>& P) {
  const CalibrationOptions& options = problem.options;
  const Chart& chart = problem.chart;
  const int l = problem.l;
  int equations = 3 * problem.n + 1;
  for (int c = 0; c < 3; ++c)
    equations += (l - 2) + (options.free_ends[c][0] ? 0 : 1) + (options.free_ends[c][1] ? 0 : 1);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(equations, 3 * l + kSurfaceTerms);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(equations);
  int row = 0;
  for (int c = 0; c < 3; ++c) {
    for (int p : result.used_patches) {
      const std::array<double, 6> terms = patch_terms(chart, p);
      A.block(row, c * l, 1, l) = fit.weight[c] * problem.D.row(p);
      for (int t = 0; t < kSurfaceTerms; ++t)
        A(row, 3 * l + t) = -fit.weight[c] * problem.samples.patches[p].rgb[c] * terms[t];
      ++row;
    }
    const ChannelSystem regulariser = channel_system(problem.D, P[c], {}, result.sigma[c], options.alpha,
                                                     options.free_ends[c], problem.row_norm);
    A.block(row, c * l, regulariser.A.rows(), l) = fit.weight[c] * regulariser.A;
    row += static_cast<int>(regulariser.A.rows());
  }
  const double anchor = 1e3 * A.norm() / std::sqrt(static_cast<double>(equations));
  for (int p : fit.normalising) {
    const std::array<double, 6> terms = patch_terms(chart, p);
    for (int t = 0; t < kSurfaceTerms; ++t)
      A(row, 3 * l + t) += anchor * terms[t] / fit.normalising.size();
  }
  b[row] = anchor;
  const Eigen::VectorXd joint = solve_least_squares(A, b);
  bool positive = true;
  for (int p = 0; p < chart.patch_count(); ++p) {
    const std::array<double, 6> terms = patch_terms(chart, p);
    double w = 0;
    for (int t = 0; t < kSurfaceTerms; ++t)
      w += joint[3 * l + t] * terms[t];
    positive &= w > 0;
    result.irradiance[p] = w > 0 ? 1 / w : 1.0;
  }
  return positive;
}

// One alternation step: e's coefficients fitted to the observations against the current curves'
// predictions at unit irradiance (mean 1 over the normalising patches as a heavy row); sets
// result.irradiance_surface and result.irradiance.
void fit_irradiance_surface(const LinearProblem& problem, CalibrationResult& result, const SurfaceFit& fit) {
  const Chart& chart = problem.chart;
  const int n = problem.n;
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(3 * n + 1, kSurfaceTerms);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(3 * n + 1);
  int r = 0;
  for (int c = 0; c < 3; ++c) {
    const Eigen::Map<const Eigen::VectorXd> f(result.response.curves[c].values().data(), problem.l);
    for (int p : result.used_patches) {
      const std::array<double, 6> terms = patch_terms(chart, p);
      const double unit = problem.D.row(p).dot(f);
      for (int t = 0; t < kSurfaceTerms; ++t)
        E(r, t) = fit.weight[c] * unit * terms[t];
      y[r++] = fit.weight[c] * problem.samples.patches[p].rgb[c];
    }
  }
  // Overall scale: mean 1 over the normalising patches (a soft, heavily weighted row).
  const double heavy = 1e3 * E.norm() / std::sqrt(3.0 * n);
  for (int p : fit.normalising) {
    const std::array<double, 6> terms = patch_terms(chart, p);
    for (int t = 0; t < kSurfaceTerms; ++t)
      E(r, t) += heavy * terms[t] / fit.normalising.size();
  }
  y[r] = heavy;
  const Eigen::VectorXd coefficients = solve_least_squares(E, y);
  result.irradiance_surface.assign(coefficients.data(), coefficients.data() + kSurfaceTerms);
  for (int p = 0; p < chart.patch_count(); ++p)
    result.irradiance[p] =
        irradiance_at(result, chart.rows, chart.columns, p % chart.columns + 0.5, p / chart.columns + 0.5);
}

// Back to the spring interpolation from the neutral patches, with the warning, when the surface is not
// positive everywhere.
void fall_back_to_spring(const LinearProblem& problem, CalibrationResult& result) {
  result.warnings.push_back(
      "uneven illumination: the self-calibrated irradiance surface is not positive everywhere: kept the "
      "spring interpolation from the neutral patches");
  result.illumination_model = IlluminationModel::kSpring;
  result.irradiance_surface.clear();
  result.irradiance = patch_irradiance(problem.chart, problem.samples, problem.usable, result.warnings);
}

// Self-calibration (IlluminationModel::kSurface): every patch's three channels share one irradiance
// e(x, y), a quadratic surface. First a linear joint solve in w = 1 / e, then alternate: fit e's
// coefficients to the observations against the curves' predictions at unit irradiance, re-solve the
// curves (NNLS) with that e. Ends with the curves solved (σ chosen when `choose`) for the final e.
void self_calibrate_surface(const LinearProblem& problem, CalibrationResult& result, bool choose,
                            std::array<Eigen::VectorXd, 3>& P) {
  // A tenth of the σ found so far during the irradiance fit: the curves then follow the patches closely,
  // so their misfit does not leak into the irradiance (decision, measured: under even light the surface
  // is then flat to 0.02 %, against 0.1–0.3 % with the full σ; docs/calibration.md).
  const std::array<double, 3> saved_sigma = result.sigma;
  for (double& sigma : result.sigma)
    sigma *= 0.1;
  const SurfaceFit fit = surface_fit(problem, result);
  if (!joint_irradiance(problem, result, fit, P)) {
    fall_back_to_spring(problem, result);
    return;
  }
  const int rounds = std::max(1, problem.options.illumination_iterations);
  for (int iteration = 0; iteration < rounds; ++iteration) {
    solve_channels(problem, result, false, P);
    fit_irradiance_surface(problem, result, fit);
  }
  result.sigma = saved_sigma;
  if (*std::min_element(result.irradiance.begin(), result.irradiance.end()) <= 0)
    fall_back_to_spring(problem, result);
  solve_channels(problem, result, choose, P);
}

// The neutral patches are not perfectly flat: refine their irradiance as |observed| / |predicted at unit
// irradiance| with the curves just found, spring-interpolate again and re-solve (a fixed point,
// options.illumination_iterations rounds; σ chosen in the last when `choose`).
void refine_spring_irradiance(const LinearProblem& problem, CalibrationResult& result, bool choose,
                              std::array<Eigen::VectorXd, 3>& P) {
  const Chart& chart = problem.chart;
  const int iterations = problem.options.illumination_iterations;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    std::vector<double> values(chart.patch_count(), 0.0);
    std::vector<bool> known(chart.patch_count(), false);
    double sum = 0;
    int knowns = 0;
    for (int p : chart.neutral_patches) {
      if (!problem.usable[p]) continue;
      double observed = 0, predicted = 0;
      for (int c = 0; c < 3; ++c) {
        const double unit = problem.D.row(p).dot(
            Eigen::Map<const Eigen::VectorXd>(result.response.curves[c].values().data(), problem.l));
        observed += std::pow(problem.samples.patches[p].rgb[c], 2);
        predicted += unit * unit;
      }
      if (!(predicted > 0) || !(observed > 0)) continue;
      values[p] = std::sqrt(observed / predicted);
      known[p] = true;
      sum += values[p];
      ++knowns;
    }
    if (knowns == 0) break;
    for (int p = 0; p < chart.patch_count(); ++p)
      if (known[p]) values[p] /= sum / knowns;
    result.irradiance = spring_interpolation(chart.rows, chart.columns, values, known);
    solve_channels(problem, result, choose && iteration + 1 == iterations, P);
  }
}

// result.observed and result.predicted per used patch (after illumination correction; D f), and the
// response's origin.
void report_fit(const LinearProblem& problem, CalibrationResult& result,
                const std::array<Eigen::VectorXd, 3>& P) {
  for (int p : result.used_patches) {
    std::array<double, 3> observed{}, predicted{};
    for (int c = 0; c < 3; ++c) {
      observed[c] = P[c][p];
      predicted[c] = problem.D.row(p).dot(
          Eigen::Map<const Eigen::VectorXd>(result.response.curves[c].values().data(), problem.l));
    }
    result.observed.push_back(observed);
    result.predicted.push_back(predicted);
  }
  const std::string& photo = problem.samples.photo;
  result.response.origin = "calibration from " + (photo.empty() ? std::string("samples") : photo);
}

}  // namespace

// calibrate_camera on samples already linear: validate, choose the patches, build D, solve the channels
// (σ chosen when there are candidates), correct the illumination, report the fit.
CalibrationResult calibrate_linear(const Chart& chart, const ChartSamples& samples,
                                   const CalibrationOptions& options) {
  check_calibration_inputs(chart, samples, options);
  CalibrationResult result;
  if (!chart.resampling_note.empty()) result.warnings.push_back(chart.resampling_note);
  LinearProblem problem{chart, samples, options};
  problem.usable = usable_patches(chart, samples, result);
  problem.n = static_cast<int>(result.used_patches.size());
  result.irradiance = options.correct_illumination
                          ? patch_irradiance(chart, samples, problem.usable, result.warnings)
                          : std::vector<double>(chart.patch_count(), 1.0);
  build_spectra(problem, result.used_patches);
  check_chart_rank(problem, result);
  problem.candidates = sigma_candidates(options);
  result.sigma_cross_validated = !options.sigma;
  problem.folds = fold_count(options, problem.n);
  result.cross_validation_rule = sigma_rule_text(options, problem.folds, problem.n);

  const bool choose = problem.candidates.size() > 1;
  std::array<Eigen::VectorXd, 3> P;
  solve_channels(problem, result, choose, P);
  result.illumination_model = illumination_model(problem);
  if (options.correct_illumination && result.illumination_model == IlluminationModel::kSurface)
    self_calibrate_surface(problem, result, choose, P);
  if (options.correct_illumination && result.illumination_model == IlluminationModel::kSpring &&
      !result.irradiance.empty())
    refine_spring_irradiance(problem, result, choose, P);
  report_fit(problem, result, P);
  return result;
}

namespace {

ChartSamples linearised(const ChartSamples& samples, double gamma) {
  ChartSamples out = samples;
  for (PatchSample& patch : out.patches)
    for (int c = 0; c < 3; ++c) {
      const double v = std::max(patch.rgb[c], 0.0);
      const double linear = std::pow(v, gamma);
      // The spread and the uncertainty through the derivative of v^γ.
      patch.spread[c] = v > 0 ? patch.spread[c] * gamma * linear / v : patch.spread[c];
      patch.uncertainty[c] = v > 0 ? patch.uncertainty[c] * gamma * linear / v : patch.uncertainty[c];
      patch.rgb[c] = linear;
    }
  return out;
}

}  // namespace

GammaEstimate estimate_gamma(const Chart& chart, const ChartSamples& samples,
                             const std::vector<double>& irradiance, const spectral::CameraResponse* curves) {
  auto seen = [&](int p, int c) {
    if (!curves) return chart.mean_reflectance(p);
    double weighted = 0, total = 0;
    for (int k = 0; k < chart.grid().size(); ++k) {
      const double w = std::max(curves->curves[c][k], 0.0);
      weighted += w * chart.reflectances[p][k], total += w;
    }
    return total > 0 ? weighted / total : chart.mean_reflectance(p);
  };
  std::vector<int> used;
  for (int p : chart.neutral_patches) {
    const PatchSample& sample = samples.patches.at(p);
    const bool positive = sample.rgb[0] > 0 && sample.rgb[1] > 0 && sample.rgb[2] > 0;
    if (sample.saturated_pixels == 0 && sample.pixels > 0 && positive && chart.mean_reflectance(p) > 0 &&
        (irradiance.empty() || irradiance[p] > 0))
      used.push_back(p);
  }
  double low = 1e300, high = 0;
  for (int p : used)
    low = std::min(low, chart.mean_reflectance(p)), high = std::max(high, chart.mean_reflectance(p));
  if (used.size() < 2 || !(high > 1.05 * low))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("gamma: the chart {} has {} usable neutral patches of different reflectance "
                            "(expected at least 2, unsaturated): give the gamma (--gamma G) or assert linear "
                            "values (--assume-linear)",
                            chart.origin, used.size()));
  // Unknowns a_R, a_G, a_B, s = 1 / γ.
  const int m = static_cast<int>(used.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * m, 4);
  Eigen::VectorXd b(3 * m);
  for (int i = 0; i < m; ++i) {
    const int p = used[i];
    const double e = irradiance.empty() ? 1.0 : irradiance[p];
    for (int c = 0; c < 3; ++c) {
      A(3 * i + c, c) = 1;
      A(3 * i + c, 3) = std::log(std::max(seen(p, c), 1e-12) * e);
      b[3 * i + c] = std::log(samples.patches[p].rgb[c]);
    }
  }
  // A channel whose mean is within 3 pixel standard deviations of black is left out: noise clipped at 0
  // lifts its mean and bends the fit (σt = 0.03 on the black patch gave γ = 1.07–1.26 for linear photos).
  for (int i = 0; i < m; ++i)
    for (int c = 0; c < 3; ++c) {
      const PatchSample& sample = samples.patches[used[i]];
      if (sample.rgb[c] <= 3 * sample.spread[c]) A.row(3 * i + c).setZero(), b[3 * i + c] = 0;
    }
  const Eigen::VectorXd solution = A.colPivHouseholderQr().solve(b);
  if (!(solution[3] > 0))
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("gamma: the neutral patches of {} do not get brighter with their reflectance (fit "
                    "slope {:.3g}): wrong chart, points or patch order?",
                    chart.origin, solution[3]));
  GammaEstimate estimate;
  estimate.gamma = 1 / solution[3];
  int rows = 0;
  for (int r = 0; r < 3 * m; ++r)
    rows += A.row(r).squaredNorm() > 0 ? 1 : 0;
  estimate.rms_log = std::sqrt((A * solution - b).squaredNorm() / std::max(rows, 1));
  estimate.patches = m;
  return estimate;
}

CalibrationResult calibrate_camera(const Chart& chart, const ChartSamples& samples,
                                   const CalibrationOptions& options) {
  if (options.gamma && !(*options.gamma > 0))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("calibration: gamma must be > 0, got {}", *options.gamma));
  if (static_cast<int>(samples.patches.size()) != chart.patch_count())
    return calibrate_linear(chart, samples, options);  // the error names both
  if (options.gamma) {
    CalibrationResult result = *options.gamma == 1
                                   ? calibrate_linear(chart, samples, options)
                                   : calibrate_linear(chart, linearised(samples, *options.gamma), options);
    result.gamma = *options.gamma;
    return result;
  }
  // Estimated: from the neutral patches at even irradiance and their mean reflectances, then again with
  // the irradiance and the curves the first calibration found (uneven light along the neutral row and the
  // neutral patches' tilt otherwise bias the slope).
  GammaEstimate estimate = estimate_gamma(chart, samples);
  CalibrationResult result = calibrate_linear(chart, linearised(samples, estimate.gamma), options);
  // A fixed point, approached slowly (each pass removes about half of the bias): up to 12 passes, until γ
  // moves by less than 1e-4.
  // The passes choose σ only among the values the first pass chose; the last one among all candidates.
  CalibrationOptions passes = options;
  if (!options.sigma) {
    passes.sigma_candidates.assign(result.sigma.begin(), result.sigma.end());
    std::sort(passes.sigma_candidates.begin(), passes.sigma_candidates.end());
    passes.sigma_candidates.erase(std::unique(passes.sigma_candidates.begin(), passes.sigma_candidates.end()),
                                  passes.sigma_candidates.end());
  }
  for (int pass = 0; pass < 12; ++pass) {
    const double previous = estimate.gamma;
    estimate = estimate_gamma(chart, samples, result.irradiance, &result.response);
    result = calibrate_linear(chart, linearised(samples, estimate.gamma), passes);
    if (std::abs(estimate.gamma - previous) < 1e-4) break;
  }
  if (!options.sigma) result = calibrate_linear(chart, linearised(samples, estimate.gamma), options);
  result.gamma = estimate.gamma;
  result.gamma_estimated = true;
  result.gamma_fit_rms_log = estimate.rms_log;
  return result;
}

namespace {

// camera.json's `sigma_choice.channels.C.learned_prior` (docs/calibration.md, "A prior learned from measured
// cameras").
nlohmann::json learned_prior_json(const SigmaChoice& choice) {
  return {{"chosen", choice.learned_prior},
          {"lambda", choice.prior_lambda},
          {"evidence_margin", choice.prior_evidence_margin},
          {"chi_squared_per_patch", choice.prior_chi_squared},
          {"chi_squared_per_patch_with_representation_error", choice.prior_chi_squared_represented},
          {"misfit", choice.prior_misfit}};
}

}  // namespace

std::string calibration_json(const CalibrationResult& result, const Chart& chart, const ChartSamples& samples,
                             const CalibrationOptions& options) {
  nlohmann::json out;
  out["format"] = "perfuse camera 1";
  out["kind"] = "camera x light (relative)";
  out["grid"] = chart.grid().to_string();
  out["wavelengths_nm"] = chart.grid().wavelengths_nm();
  nlohmann::json curves, sigma, cv, residual, ends;
  for (int c = 0; c < 3; ++c) {
    curves[kChannelNames[c]] = result.response.curves[c].values();
    sigma[kChannelNames[c]] = result.sigma[c];
    cv[kChannelNames[c]] = result.cross_validation_rms[c];
    residual[kChannelNames[c]] = result.residual_rms[c];
    ends[kChannelNames[c]] = {{"first_free", options.free_ends[c][0]},
                              {"last_free", options.free_ends[c][1]}};
  }
  out["curves"] = curves;
  out["sigma"] = sigma;
  out["sigma_cross_validated"] = result.sigma_cross_validated;
  out["alpha"] = options.alpha;
  out["end_flags"] = ends;
  out["residual_rms_relative"] = residual;
  if (result.sigma_cross_validated) {
    out["cross_validation_rms_relative"] = cv;
    nlohmann::json choice;
    for (int c = 0; c < 3; ++c) {
      const SigmaChoice& s = result.sigma_choice[c];
      if (s.candidates.empty()) continue;
      choice[kChannelNames[c]] = {{"candidates", s.candidates},
                                  {"held_out_rms_relative", s.held_out_rms},
                                  {"sigma_by_cross_validation", s.candidates[s.by_cross_validation]},
                                  {"sigma_chosen", s.candidates[s.chosen]}};
      if (!s.gcv_rms.empty()) {
        choice[kChannelNames[c]]["gcv_rms_relative"] = s.gcv_rms;
        choice[kChannelNames[c]]["sigma_by_gcv"] = s.candidates[s.by_gcv];
      }
      choice[kChannelNames[c]]["chi_squared_per_patch"] = s.chi_squared;
      if (options.prior) choice[kChannelNames[c]]["learned_prior"] = learned_prior_json(s);
      choice[kChannelNames[c]]["minus_two_log_evidence"] = s.evidence;
      choice[kChannelNames[c]]["sigma_by_evidence"] = s.candidates[s.by_evidence];
      choice[kChannelNames[c]]["profiled_noise_relative"] = s.profiled_noise;
      choice[kChannelNames[c]]["measured_noise_relative"] = s.measured_noise;
      if (s.misfit_guard || s.noise_ratio > 0)
        choice[kChannelNames[c]]["misfit_guard"] = {{"noise_ratio", s.noise_ratio},
                                                    {"limit", options.evidence_noise_ratio_limit},
                                                    {"fired", s.misfit_guard}};
    }
    out["sigma_choice"] = {{"rule", result.cross_validation_rule}, {"channels", choice}};
    if (options.prior) out["sigma_choice"]["learned_prior"] = options.prior->description;
  }
  nlohmann::json patches = nlohmann::json::array();
  for (std::size_t i = 0; i < result.used_patches.size(); ++i) {
    const int p = result.used_patches[i];
    patches.push_back({{"patch", p + 1},
                       {"name", chart.patch_names[p]},
                       {"irradiance", result.irradiance[p]},
                       {"observed", result.observed[i]},
                       {"predicted", result.predicted[i]}});
  }
  out["patches"] = patches;
  if (!result.irradiance_surface.empty()) out["irradiance_surface"] = result.irradiance_surface;
  out["chart_rank"] = result.chart_rank;
  out["gamma"] = result.gamma;
  out["gamma_estimated"] = result.gamma_estimated;
  if (result.gamma_estimated) out["gamma_fit_rms_log"] = result.gamma_fit_rms_log;
  out["warnings"] = result.warnings;
  out["provenance"] = {{"chart", chart.origin},
                       {"chart_source", chart.source},
                       {"photo", samples.photo},
                       {"points",
                        {samples.points[0].x, samples.points[0].y, samples.points[1].x, samples.points[1].y,
                         samples.points[2].x, samples.points[2].y, samples.points[3].x, samples.points[3].y}},
                       {"illumination_corrected", options.correct_illumination},
                       {"illumination_model", illumination_model_name(result.illumination_model)},
                       {"perfuse_version", version_string()}};
  return out.dump(2) + "\n";
}

spectral::CameraResponse read_camera(const std::string& path, const spectral::WavelengthGrid& grid) {
  const std::filesystem::path file(path);
  if (file.extension() != ".json") return spectral::read_camera_response(file, grid);
  check_json_file_size(file);
  std::ifstream stream(file);
  if (!stream) throw Error(ErrorCode::kFileNotFound, fmt::format("camera '{}': no such file", path));
  nlohmann::json in;
  try {
    stream >> in;
  } catch (const std::exception& e) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: not valid JSON ({})", path, e.what()));
  }
  // is_object first: value() of a number or an array throws nlohmann's type_error, and so does
  // value("format", "") of a "format" that is not a string: compare the JSON value (tests/fuzz/camera_json).
  if (!in.is_object() || in.value("format", nlohmann::json()) != "perfuse camera 1" ||
      !in.contains("curves") || !in.contains("wavelengths_nm"))
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: expected a camera.json written by 'perfuse calibrate' (format 'perfuse camera 1')",
                    path));
  spectral::SpectralTable table;
  table.origin = path;
  // nlohmann's own errors (a missing curve, a string for a number) named as this file's
  // (tests/fuzz/camera_json).
  try {
    table.wavelengths_nm = in["wavelengths_nm"].get<std::vector<double>>();
    for (const char* name : kChannelNames)
      table.columns.push_back(in["curves"].at(name).get<std::vector<double>>());
  } catch (const nlohmann::json::exception& e) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: expected \"wavelengths_nm\" and \"curves\" {{R, G, B}} as arrays of numbers ({})",
                    path, e.what()));
  }
  for (std::size_t c = 0; c < 3; ++c) {
    const char* name = kChannelNames[c];
    table.column_names.push_back(name);
    if (table.columns[c].size() != table.wavelengths_nm.size())
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: curve {} has {} values for {} wavelengths", path, name,
                              table.columns[c].size(), table.wavelengths_nm.size()));
  }
  spectral::CameraResponse response;
  for (int c = 0; c < 3; ++c)
    response.curves[c] = table.resampled(kChannelNames[c], grid);
  response.origin = path;
  response.resampling_note = table.resampling_note(grid);
  return response;
}

double irradiance_at(const CalibrationResult& result, int rows, int columns, double x, double y) {
  if (result.irradiance_surface.size() != 6) return 1.0;
  const std::array<double, 6> terms = surface_terms(rows, columns, x, y);
  double value = 0;
  for (int t = 0; t < 6; ++t)
    value += result.irradiance_surface[t] * terms[t];
  return value;
}

IlluminationModel parse_illumination_model(const std::string& text, const std::string& option) {
  if (text == "auto") return IlluminationModel::kAuto;
  if (text == "spring") return IlluminationModel::kSpring;
  if (text == "surface") return IlluminationModel::kSurface;
  throw Error(
      ErrorCode::kInvalidArgument,
      fmt::format("{}: '{}' is not an illumination model (expected auto, spring or surface)", option, text));
}

const char* illumination_model_name(IlluminationModel model) {
  switch (model) {
    case IlluminationModel::kAuto:
      return "auto";
    case IlluminationModel::kSpring:
      return "spring";
    case IlluminationModel::kSurface:
      return "surface";
  }
  return "auto";
}

std::array<std::array<bool, 2>, 3> parse_free_ends(const std::string& text) {
  std::array<std::array<bool, 2>, 3> ends{};
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    if (item.empty()) continue;
    const std::size_t colon = item.find(':');
    const std::string channel = item.substr(0, colon);
    const std::string end = colon == std::string::npos ? "" : item.substr(colon + 1);
    const int c = channel == "R" ? 0 : channel == "G" ? 1 : channel == "B" ? 2 : -1;
    const int e = end == "short" ? 0 : end == "long" ? 1 : -1;
    if (c < 0 || e < 0)
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("--free-ends: '{}' is not CHANNEL:END (expected R, G or B, then short or long, e.g. "
                      "R:long,B:short)",
                      item));
    ends[c][e] = true;
  }
  return ends;
}

}  // namespace perfuse::capture
