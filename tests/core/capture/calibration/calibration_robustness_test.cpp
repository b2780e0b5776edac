// Issue 23: the calibration under the degradations a studio meets. The JPEG condition honours its quality
// (against an independent OpenImageIO round trip), σ's cross-validation equals a brute-force scan (with a
// brute-force NNLS), σ's evidence equals a marginal likelihood computed in the space of the patch values, and
// on the analytic camera (core/data/cameras, ours) under 8 bit and JPEG q80 the true curves fit the 24
// rounded patches no better than the curves the library chooses.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <Eigen/Dense>

#include "calibration_fixture.h"
#include "perfuse/capture/chart_simulation.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/light_spectrum.h"
#include "scratch_folder.h"

namespace perfuse::capture {
namespace {

using spectral::CameraResponse;
using spectral::WavelengthGrid;

using testing::gaussian;

// The analytic camera's formula (its CSV's header), computed here independently of the file.
std::array<double, 3> analytic_camera(double nm) {
  return {0.9 * gaussian(nm, 600, 22) + 0.3 * gaussian(nm, 445, 18), gaussian(nm, 530, 45),
          0.8 * gaussian(nm, 455, 16)};
}

TEST(AnalyticCamera, FileHoldsItsFormula) {
  const WavelengthGrid grid(380, 780, 5);
  const CameraResponse camera = spectral::read_camera_response(testing::analytic_camera_file(), grid);
  for (int k = 0; k < grid.size(); ++k) {
    const auto expected = analytic_camera(grid.nm(k));
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(camera.curves[c][k], expected[c], 1e-8) << grid.nm(k) << " nm, channel " << c;
  }
}

// 8-bit map → JPEG through OpenImageIO's own API (not perfuse::image) → float map.
image::Map independent_jpeg_round_trip(const image::Map& map, int quality,
                                       const std::filesystem::path& path) {
  const int width = map.width(), height = map.height();
  std::vector<unsigned char> pixels(static_cast<std::size_t>(width) * height * 3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c)
        pixels[(static_cast<std::size_t>(y) * width + x) * 3 + c] =
            static_cast<unsigned char>(std::lround(std::clamp(map.at(x, y, c), 0.0f, 1.0f) * 255));
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Compression", "jpeg:" + std::to_string(quality));
  auto out = OIIO::ImageOutput::create(path.string());
  EXPECT_TRUE(out && out->open(path.string(), spec));
  EXPECT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, pixels.data()));
  out->close();
  auto in = OIIO::ImageInput::open(path.string());
  EXPECT_TRUE(in);
  std::vector<float> read(pixels.size());
  EXPECT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, read.data()));
  image::Map result(width, height, {"R", "G", "B"});
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c)
        result.at(x, y, c) = read[(static_cast<std::size_t>(y) * width + x) * 3 + c];
  return result;
}

double max_difference(const image::Map& a, const image::Map& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.pixel_count() * a.channels(); ++i)
    worst = std::max(worst, static_cast<double>(std::abs(a.data()[i] - b.data()[i])));
  return worst;
}

TEST(ChartDegradation, JpegHonoursItsQuality) {
  const testing::ScratchFolder folder;
  const WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  const CameraResponse filters =
      spectral::combined_with_light(read_camera(testing::analytic_camera_file().string(), grid),
                                    spectral::light_spectrum("blackbody:3150", grid));
  ChartPhotoOptions photo_options;
  photo_options.illumination_falloff = 0;
  const ChartPhoto photo = simulate_chart_photo(chart, filters, photo_options);
  const image::Map eight_bit = degrade_chart_photo(photo.image, {8});
  std::array<ChartSamples, 2> samples;
  std::array<image::Map, 2> degraded;
  const int qualities[2] = {80, 100};
  for (int i = 0; i < 2; ++i) {
    degraded[i] = degrade_chart_photo(photo.image, {8, qualities[i]},
                                      folder.path() / ("chart_q" + std::to_string(qualities[i]) + ".jpg"));
    const image::Map independent = independent_jpeg_round_trip(
        eight_bit, qualities[i], folder.path() / ("independent_q" + std::to_string(qualities[i]) + ".jpg"));
    EXPECT_LT(max_difference(degraded[i], independent), 1e-6) << "quality " << qualities[i];
    samples[i] = sample_chart(degraded[i], chart, photo.corner_centres);
  }
  // The qualities give different photos, and the patch values see it (the sampler used to keep only each
  // patch's most common value, the same for q80, q90 and q100).
  EXPECT_GT(max_difference(degraded[0], degraded[1]), 2.0 / 255);
  double patch_difference = 0;
  for (int p = 0; p < chart.patch_count(); ++p)
    for (int c = 0; c < 3; ++c)
      patch_difference =
          std::max(patch_difference, std::abs(samples[0].patches[p].rgb[c] - samples[1].patches[p].rgb[c]));
  EXPECT_GT(patch_difference, 1e-4);

  // A map read from a TIFF carries its "compression" (zip): the JPEG quality must still hold.
  image::Map tagged = eight_bit;
  tagged.metadata()["compression"] = image::MetadataValue::from_string("zip");
  image::WriteOptions low, high;
  low.jpeg_quality = 50, high.jpeg_quality = 100;
  image::write_map(tagged, folder.path() / "tagged_q50.jpg", low);
  image::write_map(tagged, folder.path() / "tagged_q100.jpg", high);
  EXPECT_GT(max_difference(image::read_map(folder.path() / "tagged_q50.jpg"),
                           image::read_map(folder.path() / "tagged_q100.jpg")),
            2.0 / 255);
}

// Non-negative least squares by enumerating every set of free variables (unconstrained least squares on
// them, the rest 0) and keeping the best feasible one: exact, and independent of Lawson–Hanson.
Eigen::VectorXd brute_force_nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const int l = static_cast<int>(A.cols());
  Eigen::VectorXd best = Eigen::VectorXd::Zero(l);
  double best_cost = b.squaredNorm();
  for (int mask = 1; mask < (1 << l); ++mask) {
    std::vector<int> free;
    for (int k = 0; k < l; ++k)
      if (mask & (1 << k)) free.push_back(k);
    Eigen::MatrixXd sub(A.rows(), free.size());
    for (std::size_t j = 0; j < free.size(); ++j)
      sub.col(j) = A.col(free[j]);
    const Eigen::VectorXd x = sub.colPivHouseholderQr().solve(b);
    if (x.minCoeff() < -1e-12) continue;
    Eigen::VectorXd full = Eigen::VectorXd::Zero(l);
    for (std::size_t j = 0; j < free.size(); ++j)
      full[free[j]] = std::max(x[j], 0.0);
    const double cost = (A * full - b).squaredNorm();
    if (cost < best_cost) best_cost = cost, best = full;
  }
  return best;
}

TEST(SigmaCrossValidation, ChoiceEqualsABruteForceScan) {
  // A small case: the ColorChecker on 8 wavelengths (400:680:40), a smooth positive curve, its patch values
  // perturbed by a fixed pseudo-random ±1 % (so that the held-out error depends on σ), even light.
  const WavelengthGrid grid(400, 680, 40);
  const Chart chart = read_chart("colorchecker24", grid);
  const int l = grid.size(), n = chart.patch_count();
  Eigen::MatrixXd D(n, l);
  for (int p = 0; p < n; ++p)
    for (int k = 0; k < l; ++k)
      D(p, k) = chart.reflectances[p][k] * grid.step_nm();
  std::array<Eigen::VectorXd, 3> truth;
  for (int c = 0; c < 3; ++c) {
    truth[c] = Eigen::VectorXd(l);
    for (int k = 0; k < l; ++k)
      truth[c][k] = analytic_camera(grid.nm(k))[c];
  }
  ChartSamples samples;
  unsigned state = 12345;
  auto uniform = [&] {
    state = state * 1103515245u + 12345u;
    return ((state >> 8) & 0xffff) / 65535.0 * 2 - 1;
  };
  for (int p = 0; p < n; ++p) {
    PatchSample patch;
    patch.patch = p, patch.name = chart.patch_names[p], patch.pixels = 100;
    for (int c = 0; c < 3; ++c)
      patch.rgb[c] = D.row(p).dot(truth[c]) * (1 + 0.01 * uniform());
    samples.patches.push_back(patch);
  }
  CalibrationOptions options;
  options.grid = grid;
  options.correct_illumination = false;
  options.sigma_candidates = {1e-3, 1e-2, 0.03, 0.1, 0.3, 1, 3};
  options.free_ends = {{{false, true}, {false, false}, {true, false}}};
  options.folds = 0;  // leave-one-out
  options.sigma_rule = SigmaRule::kCrossValidationAndGcv;
  const CalibrationResult result = calibrate_camera(chart, samples, options);
  ASSERT_TRUE(result.sigma_cross_validated);
  EXPECT_NE(result.cross_validation_rule.find("leave-one-out"), std::string::npos);
  EXPECT_NE(result.cross_validation_rule.find("GCV"), std::string::npos);

  double row_norm = 0;
  for (int p = 0; p < n; ++p)
    row_norm += D.row(p).squaredNorm();
  row_norm = std::sqrt(row_norm / n);
  int distinct_choices = 0;
  for (int c = 0; c < 3; ++c) {
    double mean_observation = 0;
    for (int p = 0; p < n; ++p)
      mean_observation += samples.patches[p].rgb[c] / n;
    std::vector<double> loo, gcv;
    for (double sigma : options.sigma_candidates) {
      // The system of Eq 3.10 built here: data rows, σ' × second differences, α' × the clamped ends.
      const int clamped = (options.free_ends[c][0] ? 0 : 1) + (options.free_ends[c][1] ? 0 : 1);
      auto system = [&](int out, Eigen::MatrixXd& A, Eigen::VectorXd& b) {
        const int data = out < 0 ? n : n - 1;
        A = Eigen::MatrixXd::Zero(data + l - 2 + clamped, l);
        b = Eigen::VectorXd::Zero(A.rows());
        int row = 0;
        for (int p = 0; p < n; ++p)
          if (p != out) A.row(row) = D.row(p), b[row++] = samples.patches[p].rgb[c];
        const double smooth = sigma * row_norm / std::sqrt(6.0);
        for (int k = 0; k + 2 < l; ++k, ++row)
          A(row, k) = smooth, A(row, k + 1) = -2 * smooth, A(row, k + 2) = smooth;
        if (!options.free_ends[c][0]) A(row++, 0) = options.alpha * row_norm;
        if (!options.free_ends[c][1]) A(row++, l - 1) = options.alpha * row_norm;
      };
      double squared = 0;
      for (int out = 0; out < n; ++out) {
        Eigen::MatrixXd A;
        Eigen::VectorXd b;
        system(out, A, b);
        const Eigen::VectorXd f = brute_force_nnls(A, b);
        squared += std::pow(D.row(out).dot(f) - samples.patches[out].rgb[c], 2);
      }
      loo.push_back(std::sqrt(squared / n) / mean_observation);
      // GCV by the SVD of the whole system A = U S Vᵀ: the influence matrix of the data rows is U_d U_dᵀ
      // (U_d: U's first n rows), so tr H = ‖U_d‖², and f = V S⁻¹ Uᵀ b.
      Eigen::MatrixXd A;
      Eigen::VectorXd b;
      system(-1, A, b);
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
      const Eigen::VectorXd f = svd.solve(b);
      const double trace = svd.matrixU().topRows(n).squaredNorm();
      const double rss = (A.topRows(n) * f - b.head(n)).squaredNorm();
      gcv.push_back(std::sqrt(rss / n / std::pow(1 - trace / n, 2)) / mean_observation);
    }
    const SigmaChoice& choice = result.sigma_choice[c];
    ASSERT_EQ(choice.held_out_rms.size(), loo.size());
    ASSERT_EQ(choice.gcv_rms.size(), gcv.size());
    for (std::size_t k = 0; k < loo.size(); ++k) {
      EXPECT_NEAR(choice.held_out_rms[k], loo[k], 1e-6 * loo[k] + 1e-12)
          << "channel " << c << " sigma " << options.sigma_candidates[k];
      EXPECT_NEAR(choice.gcv_rms[k], gcv[k], 1e-6 * gcv[k])
          << "channel " << c << " sigma " << options.sigma_candidates[k];
    }
    // The rule, applied to the brute-force scores: each criterion's smoothest σ within 5 % of its best, σ the
    // larger of the two.
    auto smoothest = [](const std::vector<double>& scores) {
      const double best = *std::min_element(scores.begin(), scores.end());
      std::size_t chosen = 0;
      for (std::size_t k = 0; k < scores.size(); ++k)
        if (scores[k] <= 1.05 * best) chosen = k;
      return chosen;
    };
    const std::size_t chosen = std::max(smoothest(loo), smoothest(gcv));
    EXPECT_EQ(choice.by_cross_validation, static_cast<int>(smoothest(loo))) << "channel " << c;
    EXPECT_EQ(choice.by_gcv, static_cast<int>(smoothest(gcv))) << "channel " << c;
    EXPECT_EQ(choice.chosen, static_cast<int>(chosen)) << "channel " << c;
    EXPECT_DOUBLE_EQ(result.sigma[c], options.sigma_candidates[chosen]) << "channel " << c;
    distinct_choices += chosen != 0 && chosen + 1 != loo.size();
  }
  // The case is not degenerate: some channel's choice lies strictly inside the scan.
  EXPECT_GT(distinct_choices, 0);
}

// The ColorChecker on 400:680:40 with the analytic camera's curves, patch values perturbed by a fixed
// pseudo-random ±`relative` and given uncertainty `uncertainty` (shared by the σ tests below).
struct SmallCase {
  WavelengthGrid grid{400, 680, 40};
  Chart chart = read_chart("colorchecker24", grid);
  Eigen::MatrixXd D;
  ChartSamples samples;
};

SmallCase small_case(double relative, double uncertainty) {
  SmallCase small;
  const int l = small.grid.size(), n = small.chart.patch_count();
  small.D = Eigen::MatrixXd(n, l);
  for (int p = 0; p < n; ++p)
    for (int k = 0; k < l; ++k)
      small.D(p, k) = small.chart.reflectances[p][k] * small.grid.step_nm();
  unsigned state = 4242;
  auto uniform = [&] {
    state = state * 1103515245u + 12345u;
    return ((state >> 8) & 0xffff) / 65535.0 * 2 - 1;
  };
  for (int p = 0; p < n; ++p) {
    PatchSample patch;
    patch.patch = p, patch.name = small.chart.patch_names[p], patch.pixels = 100;
    for (int c = 0; c < 3; ++c) {
      double clean = 0;
      for (int k = 0; k < l; ++k)
        clean += small.D(p, k) * analytic_camera(small.grid.nm(k))[c];
      patch.rgb[c] = clean * (1 + relative * uniform());
      patch.uncertainty[c] = uncertainty;
    }
    small.samples.patches.push_back(patch);
  }
  return small;
}

TEST(SigmaEvidence, ChoiceEqualsADataSpaceMarginalLikelihood) {
  // The evidence computed here in the space of the patch values, as the density of a Gaussian: with the
  // prior f = N a + V_r b (N the null space of the penalty Q = σ'² SᵀS + α'² MᵀM, a flat; V_r its range,
  // b ~ N(0, s² diag(1 / q_r))) the patches are P ~ N(Z a, s² K), Z = X N, K = I + X V_r diag(1/q_r) V_rᵀ Xᵀ.
  // The restricted likelihood (a integrated out) is that of Lᵀ P, L an orthonormal basis of Z's
  // complement, and s² is profiled: −2 log ev = (n − m) log(Pᵀ L (Lᵀ K L)⁻¹ Lᵀ P / (n − m)) +
  // log det(Lᵀ K L) + const. The library works in the curve space (log det H − log pdet Q): the two must
  // differ by a constant over σ. χ² is checked against a brute-force NNLS fit.
  const SmallCase small = small_case(0.02, 0.004);
  const int l = small.grid.size(), n = small.chart.patch_count();
  CalibrationOptions options;
  options.grid = small.grid;
  options.correct_illumination = false;
  options.sigma_candidates = {1e-3, 3e-3, 1e-2, 0.03, 0.1, 0.3, 1, 3, 10};
  options.free_ends = {{{false, true}, {false, false}, {true, false}}};  // a null space in R and B
  options.uncertainty_floor = 0;
  const CalibrationResult result = calibrate_camera(small.chart, small.samples, options);
  ASSERT_TRUE(result.sigma_cross_validated);
  EXPECT_NE(result.cross_validation_rule.find("evidence"), std::string::npos);
  const double row_norm = std::sqrt(small.D.squaredNorm() / n);
  int interior = 0;
  for (int c = 0; c < 3; ++c) {
    Eigen::VectorXd P(n);
    for (int p = 0; p < n; ++p)
      P[p] = small.samples.patches[p].rgb[c];
    std::vector<double> evidence, chi_squared;
    for (double sigma : options.sigma_candidates) {
      const double smooth = sigma * row_norm / std::sqrt(6.0), clamp = options.alpha * row_norm;
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(l, l);
      for (int k = 0; k + 2 < l; ++k) {
        Eigen::VectorXd row = Eigen::VectorXd::Zero(l);
        row[k] = smooth, row[k + 1] = -2 * smooth, row[k + 2] = smooth;
        Q += row * row.transpose();
      }
      if (!options.free_ends[c][0]) Q(0, 0) += clamp * clamp;
      if (!options.free_ends[c][1]) Q(l - 1, l - 1) += clamp * clamp;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(Q);
      std::vector<int> range, null;
      for (int k = 0; k < l; ++k)
        (eigen.eigenvalues()[k] > 1e-9 * eigen.eigenvalues().maxCoeff() ? range : null).push_back(k);
      Eigen::MatrixXd prior = Eigen::MatrixXd::Zero(l, l), N(l, null.size());
      for (int k : range)
        prior +=
            eigen.eigenvectors().col(k) * eigen.eigenvectors().col(k).transpose() / eigen.eigenvalues()[k];
      for (std::size_t j = 0; j < null.size(); ++j)
        N.col(j) = eigen.eigenvectors().col(null[j]);
      const Eigen::MatrixXd K = Eigen::MatrixXd::Identity(n, n) + small.D * prior * small.D.transpose();
      const int m = static_cast<int>(null.size());
      Eigen::MatrixXd L = Eigen::MatrixXd::Identity(n, n);
      if (m > 0) {
        const Eigen::JacobiSVD<Eigen::MatrixXd> svd(small.D * N, Eigen::ComputeFullU);
        L = svd.matrixU().rightCols(n - m);
      }
      const Eigen::MatrixXd reduced = L.transpose() * K * L;
      const Eigen::LLT<Eigen::MatrixXd> cholesky(reduced);
      const Eigen::VectorXd y = L.transpose() * P;
      const double quadratic = y.dot(cholesky.solve(y));
      const double log_det = 2 * cholesky.matrixL().toDenseMatrix().diagonal().array().log().sum();
      evidence.push_back((n - m) * std::log(quadratic / (n - m)) + log_det);
      // χ² of the NNLS fit of Eq 3.10 on all patches (brute force), u = 0.004 each.
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n + l - 2 + 2, l);
      Eigen::VectorXd b = Eigen::VectorXd::Zero(A.rows());
      A.topRows(n) = small.D, b.head(n) = P;
      for (int k = 0; k + 2 < l; ++k)
        A(n + k, k) = smooth, A(n + k, k + 1) = -2 * smooth, A(n + k, k + 2) = smooth;
      if (!options.free_ends[c][0]) A(n + l - 2, 0) = clamp;
      if (!options.free_ends[c][1]) A(n + l - 1, l - 1) = clamp;
      const Eigen::VectorXd f = brute_force_nnls(A, b);
      chi_squared.push_back((small.D * f - P).squaredNorm() / (0.004 * 0.004) / n);
    }
    const SigmaChoice& choice = result.sigma_choice[c];
    ASSERT_EQ(choice.evidence.size(), evidence.size());
    const std::size_t best = std::min_element(evidence.begin(), evidence.end()) - evidence.begin();
    for (std::size_t k = 0; k < evidence.size(); ++k) {
      EXPECT_NEAR(choice.evidence[k], evidence[k] - evidence[best], 1e-6 * std::abs(evidence[k]) + 1e-6)
          << "channel " << c << " sigma " << options.sigma_candidates[k];
      EXPECT_NEAR(choice.chi_squared[k], chi_squared[k], 1e-6 * chi_squared[k])
          << "channel " << c << " sigma " << options.sigma_candidates[k];
    }
    EXPECT_EQ(choice.by_evidence, static_cast<int>(best)) << "channel " << c;
    EXPECT_EQ(choice.chosen, static_cast<int>(best)) << "channel " << c;
    EXPECT_DOUBLE_EQ(result.sigma[c], options.sigma_candidates[best]) << "channel " << c;
    interior += best != 0 && best + 1 != evidence.size();
  }
  EXPECT_GT(interior, 0);  // not degenerate: some channel's maximum lies strictly inside the scan
}

TEST(SigmaEvidence, SmoothsMoreAsTheNoiseGrows) {
  // The noise level is the evidence's own estimate (profiled): ten times the perturbation must not give a
  // smaller σ in any channel, and a larger one in some (cross-validation's flat stretch had no such order).
  CalibrationOptions options;
  options.grid = WavelengthGrid(400, 680, 40);
  options.correct_illumination = false;
  options.free_ends = {{{false, true}, {false, false}, {true, false}}};
  const SmallCase quiet = small_case(0.002, 0), loud = small_case(0.02, 0);
  const CalibrationResult a = calibrate_camera(quiet.chart, quiet.samples, options);
  const CalibrationResult b = calibrate_camera(loud.chart, loud.samples, options);
  int larger = 0;
  for (int c = 0; c < 3; ++c) {
    EXPECT_GE(b.sigma[c], a.sigma[c]) << "channel " << c;
    larger += b.sigma[c] > a.sigma[c];
  }
  EXPECT_GT(larger, 0);
}

// The misfit check, recomputed in the data space: ŝ² = Pᵀ (I + X Q⁻¹ Xᵀ)⁻¹ P / n (both ends clamped, so Q
// is invertible and m = 0; this equals min ‖X f − P‖² + fᵀ Q f over n by the push-through identity), ŝ / ū
// at the evidence's σ against the limit, ū the RMS uncertainty. A spiky light (every other 40 nm sample
// × 0.3, the analytic camera's curves otherwise) leaves a misfit far above the 0.01 % uncertainty: the
// check must fire and σ be the smaller of the evidence's and cross-validation's; the smooth curves with a
// ±2 % perturbation and a 1 % uncertainty must not fire.
TEST(SigmaEvidence, MisfitCheckFiresUnderASpikyLightOnly) {
  for (const bool spiky : {true, false}) {
    SmallCase small = small_case(spiky ? 0 : 0.02, 0);
    const int l = small.grid.size(), n = small.chart.patch_count();
    for (int p = 0; p < n; ++p)
      for (int c = 0; c < 3; ++c) {
        if (spiky) {
          double value = 0;
          for (int k = 0; k < l; ++k)
            value += small.D(p, k) * analytic_camera(small.grid.nm(k))[c] * (k % 2 ? 0.3 : 1.0);
          small.samples.patches[p].rgb[c] = value;
        }
        small.samples.patches[p].uncertainty[c] = (spiky ? 1e-4 : 1e-2) * small.samples.patches[p].rgb[c];
      }
    CalibrationOptions options;
    options.grid = small.grid;
    options.correct_illumination = false;
    options.free_ends = {{{false, false}, {false, false}, {false, false}}};
    options.evidence_noise_ratio_limit = 8;  // the check on (off by default)
    const CalibrationResult result = calibrate_camera(small.chart, small.samples, options);
    const double row_norm = std::sqrt(small.D.squaredNorm() / n);
    for (int c = 0; c < 3; ++c) {
      const SigmaChoice& choice = result.sigma_choice[c];
      const double sigma = choice.candidates[choice.by_evidence];
      const double smooth = sigma * row_norm / std::sqrt(6.0), clamp = options.alpha * row_norm;
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(l, l);
      for (int k = 0; k + 2 < l; ++k) {
        Eigen::VectorXd row = Eigen::VectorXd::Zero(l);
        row[k] = smooth, row[k + 1] = -2 * smooth, row[k + 2] = smooth;
        Q += row * row.transpose();
      }
      Q(0, 0) += clamp * clamp, Q(l - 1, l - 1) += clamp * clamp;
      Eigen::VectorXd P(n);
      double mean = 0, u2 = 0;
      for (int p = 0; p < n; ++p) {
        P[p] = small.samples.patches[p].rgb[c];
        mean += P[p] / n, u2 += std::pow(small.samples.patches[p].uncertainty[c], 2) / n;
      }
      const Eigen::MatrixXd K = Eigen::MatrixXd::Identity(n, n) + small.D * Q.inverse() * small.D.transpose();
      const double noise = std::sqrt(P.dot(K.ldlt().solve(P)) / n);
      const double ratio = noise / std::sqrt(u2);
      EXPECT_NEAR(choice.profiled_noise[choice.by_evidence], noise / mean, 1e-6 * noise / mean);
      EXPECT_NEAR(choice.noise_ratio, ratio, 1e-6 * ratio) << "channel " << c;
      EXPECT_EQ(choice.misfit_guard, ratio > options.evidence_noise_ratio_limit) << "channel " << c;
      EXPECT_EQ(choice.misfit_guard, spiky) << "channel " << c << " ratio " << ratio;
      const int fallback = std::min(choice.by_evidence, std::max(choice.by_cross_validation, choice.by_gcv));
      EXPECT_EQ(choice.chosen, spiky ? fallback : choice.by_evidence) << "channel " << c;
    }
  }
}

// The patches the final solve of `result` saw (after its illumination correction), as samples with the
// irradiance divided out: calibrating them with the correction off replays that solve, with its σ scan.
ChartSamples corrected_samples(const ChartSamples& samples, const CalibrationResult& result) {
  ChartSamples corrected = samples;
  for (std::size_t i = 0; i < result.used_patches.size(); ++i) {
    const int p = result.used_patches[i];
    for (int c = 0; c < 3; ++c) {
      corrected.patches[p].rgb[c] = result.observed[i][c];
      corrected.patches[p].uncertainty[c] = samples.patches[p].uncertainty[c] / result.irradiance[p];
    }
  }
  return corrected;
}

// One fixed curve t (unit peak) with its scale κ fitted, against the patches P_p with uncertainties u_p:
// χ² per patch with κ minimising it, and −2 log evidence with κ flat and the noise profiled in the units
// of the library's evidence (X = D over its RMS row norm, b = P over its mean): (n − 1) log(E / (n − 1)) +
// log ‖X t‖², E = min_κ ‖κ X t − b‖² (the learned prior's formula with no components).
struct FixedCurveFit {
  double chi_squared = 0;
  double minus_two_log_evidence = 0;
};

FixedCurveFit fixed_curve_fit(const Chart& chart, const ChartSamples& patches, const std::vector<int>& used,
                              const spectral::Spectrum& curve, int c, double uncertainty_floor) {
  const int n = static_cast<int>(used.size()), l = chart.grid().size();
  const double peak = curve.max_value();
  Eigen::VectorXd t_dot(n), P(n), u(n);
  double mean = 0, row_norm = 0;
  for (int i = 0; i < n; ++i) {
    const int p = used[i];
    double dot = 0, norm = 0;
    for (int k = 0; k < l; ++k) {
      dot += chart.reflectances[p][k] * curve[k] / peak;
      norm += std::pow(chart.reflectances[p][k], 2);
    }
    t_dot[i] = dot;
    row_norm += norm / n;
    P[i] = patches.patches[p].rgb[c];
    mean += std::abs(P[i]) / n;
  }
  for (int i = 0; i < n; ++i)
    u[i] = std::max(patches.patches[used[i]].uncertainty[c], uncertainty_floor * mean);
  const Eigen::VectorXd w = u.cwiseInverse().cwiseAbs2();
  const double kappa = (w.cwiseProduct(t_dot)).dot(P) / (w.cwiseProduct(t_dot)).dot(t_dot);
  FixedCurveFit fit;
  fit.chi_squared = (kappa * t_dot - P).cwiseAbs2().cwiseProduct(w).sum() / n;
  const Eigen::VectorXd x = t_dot / std::sqrt(row_norm), b = P / mean;  // the grid step cancels
  const double energy = (x * (x.dot(b) / x.squaredNorm()) - b).squaredNorm();
  fit.minus_two_log_evidence = (n - 1) * std::log(energy / (n - 1)) + std::log(x.squaredNorm());
  return fit;
}

class AnalyticCameraDegraded : public ::testing::TestWithParam<int> {};

// Issue 23's analytic camera under a 3150 K blackbody, 8 bit and JPEG q80: can the 24 rounded patches tell
// its true curves from the over-smoothed ones the library chooses (blue 8.5 / 9.5 %, the targets missed)?
// Measured (docs/calibration.md, "The analytic camera: what 24 patches can tell"), blue, 8 bit / q80: χ² per
// patch of the truth (its scale fitted) 0.94 / 7.05, of the chosen curve (σ 0.56 / 1) 1.06 / 7.26, of the σ
// 0.056 curve (4.1 / 13 % error) 0.74 / 4.38; as fixed curves, −2 log likelihood truth − chosen −3.5 /
// −1.2. The truth fits no better than the chosen curve, within the χ² spread of 24 patches, and a rougher
// curve fits better than the truth: no rule choosing from these patches can pick the truth, so the miss is
// the chart's (24 patches with this camera), not the solver's. Fails if the truth came to fit decisively
// better than the chosen curve, or the chosen curve came within the target (then the docs need updating).
TEST_P(AnalyticCameraDegraded, TheTruthFitsTheRoundedPatchesNoBetterThanTheChosenCurve) {
  const testing::ScratchFolder folder;
  const WavelengthGrid grid;
  const Chart chart = read_chart("colorchecker24", grid);
  const CameraResponse truth = testing::camera_under(testing::analytic_camera_file(), "blackbody:3150", grid);
  const int quality = GetParam();
  const ChartSamples samples = testing::degraded_chart_samples(chart, truth, 8, quality, folder.path());
  CalibrationOptions options;
  options.grid = grid;
  options.free_ends = parse_free_ends("R:long,B:short");
  const CalibrationResult result = calibrate_camera(chart, samples, options);
  const ChartSamples patches = corrected_samples(samples, result);
  options.correct_illumination = false;
  const CalibrationResult replay = calibrate_camera(chart, patches, options);
  const int blue = 2;
  const SigmaChoice& choice = replay.sigma_choice[blue];
  EXPECT_EQ(replay.sigma[blue], result.sigma[blue]);  // the replay is the library's final solve
  const int best = static_cast<int>(std::lower_bound(choice.candidates.begin(), choice.candidates.end(),
                                                     std::pow(10.0, -5.0 / 4) * (1 - 1e-9)) -
                                    choice.candidates.begin());
  options.sigma = choice.candidates[best];
  const CalibrationResult best_sigma = calibrate_camera(chart, patches, options);
  const double chosen_error = testing::curve_errors(truth, result.response)[blue];
  const FixedCurveFit true_fit = fixed_curve_fit(chart, patches, replay.used_patches, truth.curves[blue],
                                                 blue, options.uncertainty_floor);
  const double chosen_chi = choice.chi_squared[choice.chosen], best_chi = choice.chi_squared[best];
  const FixedCurveFit chosen_fit = fixed_curve_fit(
      chart, patches, replay.used_patches, result.response.curves[blue], blue, options.uncertainty_floor);
  const FixedCurveFit best_fit = fixed_curve_fit(
      chart, patches, replay.used_patches, best_sigma.response.curves[blue], blue, options.uncertainty_floor);
  const std::string condition = quality > 0 ? "JPEG q" + std::to_string(quality) : "8 bit";
  // The miss this test explains (docs/calibration.md: 8.5 % at 8 bit, 9.5 % at q80); if it is gone, so is
  // the question, and the docs' figures need updating.
  EXPECT_GT(chosen_error, quality > 0 ? 0.08 : 0.07) << condition;
  // The truth is not resolved from the chosen curve: χ² per patch of n patches has a relative spread of
  // √(2 / n) (0.29 for 24), and the two differ by less.
  const double spread = std::sqrt(2.0 / replay.used_patches.size());
  EXPECT_LT(std::abs(true_fit.chi_squared / chosen_chi - 1), spread)
      << condition << ": truth " << true_fit.chi_squared << ", chosen " << chosen_chi;
  // Nor by their likelihoods as fixed curves (scale fitted): 2 ln B below 6, "strong" on Kass & Raftery's
  // scale (1995).
  EXPECT_LT(std::abs(true_fit.minus_two_log_evidence - chosen_fit.minus_two_log_evidence), 6) << condition;
  // And a rougher curve (σ 0.056) fits the patches better than the truth does, whatever its error (4.1 % at
  // 8 bit, 13 % at q80): the patches reward fitting the rounding, so only the prior can decide.
  EXPECT_LT(best_chi, true_fit.chi_squared) << condition;
  EXPECT_LT(best_fit.minus_two_log_evidence, true_fit.minus_two_log_evidence) << condition;
}

INSTANTIATE_TEST_SUITE_P(EightBitAndJpeg, AnalyticCameraDegraded, ::testing::Values(0, 80));

}  // namespace
}  // namespace perfuse::capture
