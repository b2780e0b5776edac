// perfuse/capture/spectral_calibration.h — the combined camera × light curves from chart observations:
// the Finlayson–Hubel solver (docs/science.md §2.1, Eq 3.7 and 3.10) with uneven-illumination correction
// (thesis §3.2.5).
//
// Per channel c: minimise ‖D f − P_c‖² + ‖σ' S f‖² + ‖α' M f‖² subject to f ≥ 0 (NNLS), where
// D = Rᵀ Δλ (n patches × l wavelengths), S the second-difference operator, M the rows of the clamped
// ends. The weights are made dimensionless: σ' = σ · d / √6 and α' = α · d, d the RMS row norm of D, so
// σ = 1 weighs a unit second difference as much as an average patch. The result is proportional to the
// true curves (the scale cancels in the normalisation of docs/science.md §3.2).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/capture/camera_prior.h"
#include "perfuse/capture/chart.h"
#include "perfuse/capture/chart_sampling.h"
#include "perfuse/spectral/camera_response.h"

namespace perfuse::capture {

// How the irradiance over the chart is found (docs/calibration.md, "Uneven illumination").
enum class IlluminationModel {
  // kSpring where the neutral patches surround the grid (in its first and last rows and columns), else
  // kSurface.
  kAuto,
  // docs/science.md §2.1: |RGB| / neutral reflectance at the neutral patches, spring-interpolated over the
  // grid (then
  // refined at the neutral patches with the curves found). Extrapolates badly from neutral patches in one
  // row (the ColorChecker 24).
  kSpring,
  // Self-calibrated: the irradiance is a quadratic surface in chart coordinates, fitted jointly with the
  // curves to every usable patch (each patch's three channels share one irradiance; all patch spectra are
  // known), normalised to mean 1 over the neutral patches.
  kSurface,
};

// How σ is chosen per channel when it is not given (docs/calibration.md, "Choosing σ").
enum class SigmaRule {
  // The larger of the choices of cross-validation over the patches and of GCV, each the largest σ within
  // `cross_validation_slack` of its smallest score (the rule before issue 23's noise-aware choice).
  kCrossValidationAndGcv,
  // Bayesian evidence (default): the σ of the largest marginal likelihood of the patches under the Gaussian
  // smoothness prior of Eq 3.10's penalty (without the sign constraint; the noise level profiled out).
  kEvidence,
};

struct CalibrationOptions {
  spectral::WavelengthGrid grid;  // must be the chart's grid
  std::optional<double> sigma;    // smoothness; unset: chosen per channel by `sigma_rule`
  double alpha = 1.0;             // end clamping weight
  // free_ends[c][0 / 1]: channel c (R, G, B) is not clamped at the first / last wavelength. Default: the
  // thesis' choice, red free at the long end.
  std::array<std::array<bool, 2>, 3> free_ends{{{false, true}, {false, false}, {false, false}}};
  bool correct_illumination = true;
  // The sampled values v are linearised as v^γ before anything else (Eq 3.11, g = i^γ). 1 (default): linear
  // asserted (what `perfuse evaluate calibration` needs to measure a gamma mismatch); unset: γ estimated
  // from the neutral patches (estimate_gamma; `perfuse calibrate`'s default).
  std::optional<double> gamma = 1.0;
  IlluminationModel illumination_model = IlluminationModel::kAuto;
  // Refinements of the neutral patches' irradiance with the curves found (0: docs/science.md §2.1's |RGB| /
  // mean neutral reflectance only). Each costs one solve (the last one with cross-validation).
  int illumination_iterations = 3;
  std::vector<double> sigma_candidates;  // empty: 1e-4 … 10 in steps of ×10^(1/4)
  // σ per channel (docs/calibration.md, "Choosing σ"): two criteria, each taking the largest candidate
  // whose score is within (1 + slack) of its smallest, and σ the larger of their two choices:
  // cross-validation over the patches (`folds` ≥ 2: patch i of the used ones held out in fold i mod folds;
  // 0: leave-one-out) and generalised cross-validation (GCV) of the same system without the sign constraint.
  int folds = 8;
  double cross_validation_slack = 0.05;
  bool generalised_cross_validation = true;  // false: cross-validation alone
  SigmaRule sigma_rule = SigmaRule::kEvidence;
  // SigmaChoice::chi_squared: each patch's uncertainty at least this fraction of the channel's mean
  // observation (a float photo's patches have none; the chart's tabulated reflectances are not exact).
  double uncertainty_floor = 1e-3;
  // The evidence's misfit check (SigmaRule::kEvidence; docs/calibration.md, "Choosing σ"): where the
  // profiled noise ŝ at the evidence's σ exceeds this many times the patches' measured noise (the RMS of
  // PatchSample::uncertainty over its irradiance, each at least `noise_check_floor` of the mean
  // observation), σ is the smaller of the evidence's and the cross-validation/GCV choice. 0 (default): the
  // ratio is reported only; 8 was measured to help under spiky LED light but to regress the spring model
  // under CIE A (docs/calibration.md, "Choosing σ").
  double evidence_noise_ratio_limit = 0;
  double noise_check_floor = 1e-5;
  // A prior learned from measured cameras × the chart's light (camera_prior.h; docs/calibration.md, "A prior
  // learned from measured cameras"): where σ is chosen (not given), each channel takes the learned prior's
  // curve instead of the smoothness prior's where the learned prior's evidence is larger (both in the
  // dimensionless units of the evidence: D over its RMS row norm, P over its mean). Unset (default): the
  // smoothness prior alone.
  std::optional<CameraPrior> prior;
  // The learned prior's misfit check: a channel keeps the smoothness prior, whatever the evidence, where the
  // learned curve's χ² per patch exceeds `prior_chi_squared_limit` (each patch's variance its uncertainty²
  // plus, with `prior_representation_error`, the prior's own representation error through the chart) and
  // its χ² against the uncertainties alone exceeds `prior_chi_squared_ratio` times the smoothness curve's —
  // the camera is not like the measured ones (measured: the analytic camera at 8 bit and JPEG, χ² 8–98 with
  // the representation error, 10–134 without, against the smoothness curve's 1–8).
  double prior_chi_squared_limit = 3;
  double prior_chi_squared_ratio = 5;
  // The representation error (SigmaChoice::prior_chi_squared_represented): per patch, the learned curve's
  // peak² times the mean over the training cameras of (D_p r)², r a camera's leave-one-out residual
  // (CameraPrior::held_out_residuals). The prior cannot represent a camera better than it represents the
  // measured ones left out one at a time, so a misfit of that size is no sign of an unlike camera; without
  // it a clean 16-bit patch's floor (0.1 % of the mean) refused the learned prior to the D850 and the Canon
  // 5D Mark III under the 4-LED light (docs/calibration.md, "The misfit check scaled to the prior's
  // representation error"). false: the uncertainties alone.
  bool prior_representation_error = true;
};

// How σ was chosen for one channel: per candidate the held-out patch RMS and the GCV score (both relative
// to the mean observation), and the indices each criterion chose.
struct SigmaChoice {
  std::vector<double> candidates;
  std::vector<double> held_out_rms;  // sqrt(mean over patches of the held-out e²) / mean observation
  std::vector<double> gcv_rms;       // sqrt(GCV) / mean observation; empty without GCV
  // Σ_p (D_p f − P_p)² / u_p² / n of the NNLS fit on every used patch, u_p the patch's uncertainty
  // (PatchSample::uncertainty over its irradiance, at least `uncertainty_floor` of the mean observation):
  // about 1 or less where the curves explain the patches to within their noise and rounding.
  std::vector<double> chi_squared;
  // −2 log marginal likelihood, in dimensionless units (D over its RMS row norm, P over its mean), minus
  // its smallest over the candidates; that smallest in `evidence_minimum`.
  std::vector<double> evidence;
  double evidence_minimum = 0;
  // The evidence's profiled noise ŝ = √(E / (n − m)) per candidate and the patches' measured noise (RMS
  // uncertainty over the irradiance, at least CalibrationOptions::noise_check_floor), both relative to the
  // mean observation; their ratio at the evidence's σ and whether it exceeded the limit (kEvidence only).
  std::vector<double> profiled_noise;
  double measured_noise = 0;
  double noise_ratio = 0;
  bool misfit_guard = false;
  int by_cross_validation = -1, by_gcv = -1, by_evidence = -1;
  // With CalibrationOptions::prior: whether the channel's curve is the learned prior's, its ridge weight λ
  // (chosen by its own evidence) and the margin (−2 log evidence of the smoothness prior at the chosen σ
  // minus the learned prior's; > 0: the learned prior chosen).
  bool learned_prior = false;
  double prior_lambda = 0;
  double prior_evidence_margin = 0;
  // The learned curve's χ² per patch against the patches' uncertainties (the smoothness curve's:
  // chi_squared[chosen]), and with the prior's representation error added to each patch's variance
  // (CalibrationOptions::prior_representation_error).
  double prior_chi_squared = 0;
  double prior_chi_squared_represented = 0;
  bool prior_misfit = false;  // the misfit check kept the smoothness prior
  int chosen = -1;            // indices into candidates
};

struct CalibrationResult {
  spectral::CameraResponse response;  // R, G, B curves on the grid (relative)
  std::array<double, 3> sigma{};      // per channel, given or chosen
  bool sigma_cross_validated = false;
  std::array<double, 3> cross_validation_rms{};  // held-out patch RMS / mean observation, at the chosen σ
  std::array<SigmaChoice, 3> sigma_choice;       // when cross-validated: the whole scan per channel
  std::string cross_validation_rule;             // e.g. "8-fold cross-validation and GCV, ..."
  std::array<double, 3> residual_rms{};          // fit RMS / mean observation, all used patches
  std::vector<int> used_patches;                 // 0-based
  std::vector<std::array<double, 3>> observed;   // per used patch, after illumination correction
  std::vector<std::array<double, 3>> predicted;  // per used patch, D f
  std::vector<double> irradiance;                // per chart patch (1 = mean over the neutral patches)
  IlluminationModel illumination_model = IlluminationModel::kSpring;  // the one used (never kAuto)
  // kSurface: irradiance(x, y) = Σ coefficients[k] · term k of {1, x, y, x², x y, y²} (the terms the grid
  // supports), x = (column + ½) / columns − ½, y = (row + ½) / rows − ½; empty for kSpring.
  std::vector<double> irradiance_surface;
  double gamma = 1;                   // the decoding exponent applied (given or estimated)
  bool gamma_estimated = false;       // from the neutral patches
  double gamma_fit_rms_log = 0;       // estimated: RMS residual of the log-space fit (natural log)
  int chart_rank = 0;                 // independent patch spectra among the used patches
  std::vector<std::string> warnings;  // excluded patches, resampling, rank
};

// Throws Error(kInvalidArgument) when the samples are not of this chart, fewer than 3 patches are usable,
// or σ = 0 is asked for with fewer independent patches than wavelengths (the message suggests σ).
CalibrationResult calibrate_camera(const Chart& chart, const ChartSamples& samples,
                                   const CalibrationOptions& options = {});

// camera.json (docs/calibration.md): curves on the grid, σ, residuals, provenance.
std::string calibration_json(const CalibrationResult& result, const Chart& chart, const ChartSamples& samples,
                             const CalibrationOptions& options);
// A camera file given as the CLI's --camera: camera.json (a calibration result) or a CSV
// `wavelength_nm,R,G,B` (spectral::read_camera_response), on `grid`.
spectral::CameraResponse read_camera(const std::string& path, const spectral::WavelengthGrid& grid);

// The gamma of the samples from the neutral patches: fits log v_pc = a_c + (1 / γ) · log(ρ_pc · E_p) by least
// squares over the usable neutral patches p and channels c (v = (k_c · E_p · ρ_pc)^(1/γ)), E_p `irradiance`
// (empty: 1), ρ_pc the patch's reflectance seen by channel c: its mean over the grid, or with `curves` its
// mean weighted by curve c (the ColorChecker's "neutral" patches are not flat: white is 0.41 at 400 nm and
// 0.88 at 700 nm, which biases γ by 1–2 % with the plain mean). A channel whose mean is within 3 pixel
// standard deviations of 0 is left out (noise clipped at black lifts it). Throws Error(kInvalidArgument)
// with fewer than two usable neutral patches of different reflectance.
struct GammaEstimate {
  double gamma = 1;
  double rms_log = 0;  // RMS residual of the fit (natural log)
  int patches = 0;
};
GammaEstimate estimate_gamma(const Chart& chart, const ChartSamples& samples,
                             const std::vector<double>& irradiance = {},
                             const spectral::CameraResponse* curves = nullptr);

// kSurface's irradiance at chart coordinates (column + ½ = x, row + ½ = y, in patches) from the coefficients.
double irradiance_at(const CalibrationResult& result, int rows, int columns, double x, double y);

// "auto", "spring", "surface" (else Error(kInvalidArgument) naming `option`).
IlluminationModel parse_illumination_model(const std::string& text, const std::string& option);
const char* illumination_model_name(IlluminationModel model);

// "R:long,B:short" → per-channel end flags; "" → all clamped.
std::array<std::array<bool, 2>, 3> parse_free_ends(const std::string& text);

}  // namespace perfuse::capture
