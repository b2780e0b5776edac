// Folds of the skin table (docs/inversion.md "Folds"): the fold survey against an analytic fold and against
// the model's own Jacobian sign, the graded confidence against finite differences of the model, and the
// fold choice (continuity, known shading) on photos simulated with the exact Kubelka–Munk model, whose
// truth maps sweep through the fold. Camera: Gaussian curves (45, 45, 35 nm wide) × a 3200 K blackbody
// (no ../shared/data), skin: the `default` preset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/capture/inversion_evaluation.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/skin_photo_simulation.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"

namespace perfuse::capture {
namespace {

// The skin `perfuse lut build` uses by default (fitted to the NIST spectra).
spectral::SkinParameters skin() {
  return spectral::skin_preset("default");
}

spectral::CameraResponse gaussian_filters() {
  const spectral::WavelengthGrid grid;
  spectral::CameraResponse camera;
  const double peaks[3] = {600, 540, 460}, widths[3] = {45, 45, 35};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    for (double nm : grid.wavelengths_nm())
      v.push_back(std::exp(-0.5 * std::pow((nm - peaks[c]) / widths[c], 2)));
    camera.curves[c] = spectral::Spectrum(grid, v);
  }
  camera.origin = "gaussian";
  return spectral::combined_with_light(camera, spectral::blackbody_spectrum(3200, grid));
}

image::Map km_table(spectral::LutAxis melanin, spectral::LutAxis haemoglobin) {
  spectral::SkinLutOptions options;
  options.melanin = melanin, options.haemoglobin = haemoglobin;
  const auto table = spectral::skin_reflectance_table(skin(), options);
  return spectral::skin_lut(table, gaussian_filters(), "gaussian", "blackbody:3200");
}

// The cubic fold of skin_inversion_test.cpp: RGB = (1, 1 + t, 3 + s³ − 0.75 s), s ∈ [−1.5, 1.5] along
// melanin (linear 0 … 0.5), t along haemoglobin. Colours with |g| < 0.25 have three preimages: |s| < 1
// folds (2/3 of the s range), |s| < 0.5 is the reversed sheet (1/3).
image::Map cubic_table(int M, int H) {
  image::Map lut(M, H, {"R", "G", "B"});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < M; ++x) {
      const double s = -1.5 + 3.0 * x / (M - 1), t = static_cast<double>(y) / (H - 1);
      lut.at(x, y, 0) = 1;
      lut.at(x, y, 1) = static_cast<float>(1 + t);
      lut.at(x, y, 2) = static_cast<float>(3 + s * s * s - 0.75 * s);
    }
  lut.metadata()["perfuse:MelaninAxis"] = image::MetadataValue::from_string(
      spectral::LutAxis{0.0, 0.5, M, spectral::AxisSpacing::kLinear}.to_string() + " (x)");
  lut.metadata()["perfuse:HaemoglobinAxis"] = image::MetadataValue::from_string(
      spectral::LutAxis{0.0, 0.1, H, spectral::AxisSpacing::kLinear}.to_string() + " (y)");
  return lut;
}

TEST(FoldSurvey, TheCubicFoldsWhereItsRootsSay) {
  const FoldSurvey survey = survey_folds(cubic_table(121, 11), "cubic", 4);
  EXPECT_NEAR(survey.fold_fraction, 2.0 / 3, 0.02);
  EXPECT_NEAR(survey.folded_fraction, 1.0 / 3, 0.02);
  // s = −1 is melanin 0.5 / 6, s = −0.5 is 0.5 / 3; one cell is 0.5 / 120.
  EXPECT_NEAR(survey.melanin_onset, 0.5 / 6, 0.5 / 120 + 1e-9);
  EXPECT_NEAR(survey.folded_onset, 0.5 / 3, 0.5 / 120 + 1e-9);
}

// The folded fraction of a Kubelka–Munk table against the sign of the model's own Jacobian, sampled at
// random (m, h) by finite differences of the model (not of the table): the fraction where the colour
// direction's orientation is reversed.
TEST(FoldSurvey, FoldedFractionMatchesTheModelsJacobianSign) {
  const spectral::LutAxis melanin{0.01, 0.5, 96, spectral::AxisSpacing::kLog};
  const spectral::LutAxis haemoglobin{0.001, 0.1, 96, spectral::AxisSpacing::kLog};
  const FoldSurvey survey = survey_folds(km_table(melanin, haemoglobin), "KM", 2);
  std::printf("survey: fold %.4f, folded %.4f, onset %.4f, folded onset %.4f\n", survey.fold_fraction,
              survey.folded_fraction, survey.melanin_onset, survey.folded_onset);
  ASSERT_GT(survey.folded_fraction, 0.02) << "this camera's table must fold for the test to say anything";
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const int samples = 1500;
  int negative = 0;
  const spectral::CameraResponse filters = gaussian_filters();
  for (int k = 0; k < samples; ++k) {
    const double m = melanin.first * std::pow(melanin.last / melanin.first, u(rng));
    const double h = haemoglobin.first * std::pow(haemoglobin.last / haemoglobin.first, u(rng));
    spectral::SkinLutOptions options;  // a 2 × 2 table: (m, h), (m (1 + δ), h), (m, h (1 + δ)), …
    options.melanin = {m, m * 1.01, 2, spectral::AxisSpacing::kLinear};
    options.haemoglobin = {h, h * 1.01, 2, spectral::AxisSpacing::kLinear};
    const image::Map t =
        spectral::skin_lut(spectral::skin_reflectance_table(skin(), options), filters, "g", "bb");
    double n[3][3];
    const int at[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    for (int q = 0; q < 3; ++q) {
      double length = 0;
      for (int c = 0; c < 3; ++c)
        length += std::pow(t.at(at[q][0], at[q][1], c), 2);
      for (int c = 0; c < 3; ++c)
        n[q][c] = t.at(at[q][0], at[q][1], c) / std::sqrt(length);
    }
    double a[3], b[3];
    for (int c = 0; c < 3; ++c)
      a[c] = n[1][c] - n[0][c], b[c] = n[2][c] - n[0][c];
    // Orientation on the sphere: (a × b) · n.
    const double orientation = (a[1] * b[2] - a[2] * b[1]) * n[0][0] + (a[2] * b[0] - a[0] * b[2]) * n[0][1] +
                               (a[0] * b[1] - a[1] * b[0]) * n[0][2];
    negative += orientation < 0;
  }
  const double reversed = std::min(negative, samples - negative) / static_cast<double>(samples);
  std::printf("model Jacobian sign: %.4f of %d samples reversed\n", reversed, samples);
  // Sampling error sqrt(p (1 − p) / n) ≈ 0.01.
  EXPECT_NEAR(survey.folded_fraction, reversed, 0.03);
  EXPECT_GE(survey.fold_fraction, survey.folded_fraction);
  EXPECT_LE(survey.melanin_onset, survey.folded_onset);
}

// The conditioning at a node against an independent evaluation: the model at (m, h) and 1 % steps in m
// and h, the colour direction's derivatives per unit relative change, the smaller singular value by SVD of
// the 3 × 2 matrix through its Gram matrix's eigenvalues.
TEST(GradedConfidence, ConditioningMatchesTheModelsFiniteDifferences) {
  const spectral::LutAxis melanin{0.001, 0.5, 64, spectral::AxisSpacing::kLog};
  const spectral::LutAxis haemoglobin{0.001, 0.1, 64, spectral::AxisSpacing::kLog};
  const SkinInverse inverse(
      NormalisedSkinTable(km_table(melanin, haemoglobin), Normalisation::kSpherical, "KM"),
      InverseOptions{InversionMethod::kMesh, 0});
  const spectral::CameraResponse filters = gaussian_filters();
  for (const auto& [mi, hi] : std::vector<std::pair<int, int>>{{10, 20}, {25, 40}, {40, 10}}) {
    const double m = melanin.value(mi), h = haemoglobin.value(hi), delta = 0.005;
    spectral::SkinLutOptions options;
    options.melanin = {m / (1 + delta), m * (1 + delta), 3, spectral::AxisSpacing::kLog};
    options.haemoglobin = {h / (1 + delta), h * (1 + delta), 3, spectral::AxisSpacing::kLog};
    const image::Map t =
        spectral::skin_lut(spectral::skin_reflectance_table(skin(), options), filters, "g", "bb");
    const auto direction = [&](int x, int y, int c) {
      double length = 0;
      for (int k = 0; k < 3; ++k)
        length += std::pow(t.at(x, y, k), 2);
      return t.at(x, y, c) / std::sqrt(length);
    };
    const double step = 2 * std::log(1 + delta);
    double a[3], b[3];
    for (int c = 0; c < 3; ++c)
      a[c] = (direction(2, 1, c) - direction(0, 1, c)) / step,
      b[c] = (direction(1, 2, c) - direction(1, 0, c)) / step;
    const double p = a[0] * a[0] + a[1] * a[1] + a[2] * a[2], r = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    const double q = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const double smallest = std::sqrt(0.5 * (p + r) - std::sqrt(0.25 * (p - r) * (p - r) + q * q));
    const double table = inverse.conditioning(mi, hi);
    std::printf("node (%d, %d): conditioning %.5f, model %.5f\n", mi, hi, table, smallest);
    // The table's central differences span ± one node (a 10 % step in m and h): second-order close.
    EXPECT_NEAR(table, smallest, 0.05 * smallest + 1e-6) << "node " << mi << ", " << hi;
  }
  EXPECT_DOUBLE_EQ(inverse.conditioning_confidence(25, 40),
                   std::min(1.0, inverse.conditioning(25, 40) / SkinInverse::kReferenceConditioning));
}

// The cubic's conditioning vanishes on its creases (g'(s) = 0 at s = ±0.5) and is largest far from them.
TEST(GradedConfidence, ZeroOnTheCreases) {
  const int M = 121, H = 11;
  const SkinInverse inverse(NormalisedSkinTable(cubic_table(M, H), Normalisation::kCotton, "cubic"),
                            InverseOptions{InversionMethod::kMesh, 0});
  const auto index = [&](double s) { return (s + 1.5) * (M - 1) / 3; };
  const double crease = inverse.conditioning(index(0.5), 5), far = inverse.conditioning(index(1.4), 5);
  EXPECT_LT(crease, 0.05 * far);
  EXPECT_LT(inverse.conditioning(index(-0.5), 5), 0.05 * far);
}

struct FoldPhoto {
  FoldTruth truth;
  image::Map photo;
};

// Truth over melanin 0.02–0.4 (the Gaussian camera's table folds from about 0.1), haemoglobin
// 0.004–0.09, photographed at 16 bits.
FoldPhoto fold_photo(bool structure) {
  const double melanin[2] = {0.02, 0.4}, haemoglobin[2] = {0.004, 0.09};
  FoldPhoto out;
  out.truth = fold_truth_maps(200, 150, melanin, haemoglobin, structure);
  out.photo = simulate_skin_photo(out.truth.melanin, out.truth.haemoglobin, &out.truth.shading, skin(),
                                  gaussian_filters());
  return out;
}

class FoldChoice : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    inverse_ = new SkinInverse(NormalisedSkinTable(km_table({0.001, 0.5, 128, spectral::AxisSpacing::kLog},
                                                            {0.001, 0.1, 128, spectral::AxisSpacing::kLog}),
                                                   Normalisation::kSpherical, "KM"),
                               InverseOptions{InversionMethod::kMesh, 512});
  }
  static void TearDownTestSuite() { delete inverse_; }
  static SkinInverse* inverse_;
};
SkinInverse* FoldChoice::inverse_ = nullptr;

void print(const char* what, const InversionMaps& maps, const AllPixelErrors& e) {
  std::printf(
      "%s: fold %.3f, by continuity %.3f, by shading %.3f, unresolved %.4f; melanin median %.4f p95 %.4f, "
      "haemoglobin median %.4f p95 %.4f; marks melanin median %.4f p95 %.4f\n",
      what, double(maps.counts.fold) / maps.counts.pixels,
      double(maps.counts.fold_by_continuity) / maps.counts.pixels,
      double(maps.counts.fold_by_shading) / maps.counts.pixels,
      double(maps.counts.fold_unresolved) / maps.counts.pixels, e.melanin_median, e.melanin_p95,
      e.haemoglobin_median, e.haemoglobin_p95, e.region_melanin_median, e.region_melanin_p95);
}

// The old choice (the dominant sheet) fails on smooth truth through the fold; continuity meets the issue's
// target: p95 ≤ 5 % over all pixels, folds included, unresolved ≤ 2 %.
TEST_F(FoldChoice, ContinuityPicksTheSheetTheTruthIsOn) {
  const FoldPhoto p = fold_photo(false);
  InversionOptions old_choice;
  old_choice.resolve_folds = false;
  const InversionMaps before = invert_photo(p.photo, *inverse_, nullptr, old_choice);
  const InversionMaps after = invert_photo(p.photo, *inverse_, nullptr, {});
  const AllPixelErrors eb = all_pixel_errors(before, p.truth.melanin, p.truth.haemoglobin);
  const AllPixelErrors ea = all_pixel_errors(after, p.truth.melanin, p.truth.haemoglobin);
  print("dominant sheet", before, eb);
  print("continuity", after, ea);
  ASSERT_GT(before.counts.fold, before.counts.pixels / 10) << "the truth must cross the fold";
  EXPECT_GT(std::max(eb.melanin_p95, eb.haemoglobin_p95), 0.10) << "the old choice is wrong on many pixels";
  EXPECT_LE(ea.melanin_p95, 0.05);
  EXPECT_LE(ea.haemoglobin_p95, 0.05);
  EXPECT_LE(after.counts.fold_unresolved, after.counts.pixels / 50);
  EXPECT_EQ(after.counts.fold, before.counts.fold);
  for (std::size_t q = 0; q < after.confidence.pixel_count(); ++q) {
    const int flags = static_cast<int>(after.confidence.plane(1)[q]);
    if (flags & kFlagFoldByContinuity) ASSERT_TRUE(flags & kFlagFold);
    if (flags & kFlagFold) ASSERT_LT(after.confidence.data()[q], 1.0f);
  }
}

// Freckles and moles (melanin ×1.8 and ×3 in discs of 1.5–6 px) are real discontinuities: inside them
// the maps keep the truth's own values (no smearing towards the skin around), as well as on smooth skin.
TEST_F(FoldChoice, MarksSurvive) {
  const FoldPhoto p = fold_photo(true);
  InversionOptions old_choice;
  old_choice.resolve_folds = false;
  const InversionMaps before = invert_photo(p.photo, *inverse_, nullptr, old_choice);
  const InversionMaps after = invert_photo(p.photo, *inverse_, nullptr, {});
  const AllPixelErrors eb = all_pixel_errors(before, p.truth.melanin, p.truth.haemoglobin, &p.truth.marks);
  const AllPixelErrors ea = all_pixel_errors(after, p.truth.melanin, p.truth.haemoglobin, &p.truth.marks);
  print("marks, dominant sheet", before, eb);
  print("marks, continuity", after, ea);
  // The marks' contrast: mean log ratio of the map inside each mark pixel to the truth there.
  EXPECT_LE(ea.region_melanin_median, 0.01);
  EXPECT_LE(ea.region_melanin_p95, 0.10);
  EXPECT_LE(ea.melanin_p95, 0.05);
  EXPECT_LE(ea.haemoglobin_p95, 0.05);
}

// With the shading known (here the truth's, at another scale), the candidate whose |k| explains |o|
// is taken without any neighbour.
TEST_F(FoldChoice, KnownShadingPicksTheSheet) {
  const FoldPhoto p = fold_photo(false);
  image::Map shading = p.truth.shading;
  for (std::size_t q = 0; q < shading.pixel_count(); ++q)
    shading.data()[q] *= 3.7f;
  InversionOptions options;
  options.resolve_folds = false;
  options.shading = &shading;
  const InversionMaps maps = invert_photo(p.photo, *inverse_, nullptr, options);
  const AllPixelErrors e = all_pixel_errors(maps, p.truth.melanin, p.truth.haemoglobin);
  print("shading only", maps, e);
  ASSERT_GT(maps.counts.fold_by_shading, maps.counts.fold / 2);
  std::vector<float> chosen;
  for (std::size_t q = 0; q < maps.confidence.pixel_count(); ++q)
    if (static_cast<int>(maps.confidence.plane(1)[q]) & kFlagFoldByShading)
      chosen.push_back(std::max(e.melanin.data()[q], e.haemoglobin.data()[q]));
  std::sort(chosen.begin(), chosen.end());
  EXPECT_LE(chosen[chosen.size() * 95 / 100], 0.05) << "p95 of the shading-chosen pixels";
  image::Map wrong(3, 3, {"shading"}, 1.0f);
  options.shading = &wrong;
  EXPECT_THROW(invert_photo(p.photo, *inverse_, nullptr, options), Error);
}

// The issue's case: the Canon EOS 5D Mark III under CIE A (measured curves, ../shared/data), smooth truth
// over melanin 0.01–0.30 and haemoglobin 0.004–0.09, through `lut build`'s default table (256²): p95 ≤ 5 %
// over all pixels, unresolved ≤ 2 %, and the dominant-sheet choice measurably worse.
// The Canon EOS 5D Mark III's measured curves under CIE A (../shared/data) and the inverse of its
// default skin table; nullopt without the data.
struct CanonUnderA {
  spectral::CameraResponse filters;
  SkinInverse inverse;
};
std::optional<CanonUnderA> canon_under_a() {
  const std::filesystem::path csv =
      std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "cameras/ampas/Canon_EOS_5D_Mark_III_380_780_5.csv";
  if (!std::filesystem::exists(csv)) return std::nullopt;
  const spectral::WavelengthGrid grid;
  spectral::CameraResponse filters = spectral::combined_with_light(spectral::read_camera_response(csv, grid),
                                                                   spectral::light_spectrum("A", grid));
  const image::Map lut = spectral::skin_lut(
      spectral::skin_reflectance_table(skin(), spectral::SkinLutOptions{}), filters, "canon", "A");
  SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kSpherical, "canon"), InverseOptions{});
  return CanonUnderA{std::move(filters), std::move(inverse)};
}

TEST(FoldChoiceMeasuredCamera, CanonEos5dMarkIIIUnderA) {
  const std::optional<CanonUnderA> canon = canon_under_a();
  if (!canon) GTEST_SKIP() << "no Canon_EOS_5D_Mark_III_380_780_5.csv (../shared/data): skipped";
  const spectral::CameraResponse& filters = canon->filters;
  const SkinInverse& inverse = canon->inverse;
  const double melanin[2] = {0.01, 0.30}, haemoglobin[2] = {0.004, 0.09};
  const FoldTruth truth = fold_truth_maps(240, 180, melanin, haemoglobin, false);
  const image::Map photo =
      simulate_skin_photo(truth.melanin, truth.haemoglobin, &truth.shading, skin(), filters);
  InversionOptions old_choice;
  old_choice.resolve_folds = false;
  const InversionMaps before = invert_photo(photo, inverse, nullptr, old_choice);
  const InversionMaps after = invert_photo(photo, inverse, nullptr, {});
  const AllPixelErrors eb = all_pixel_errors(before, truth.melanin, truth.haemoglobin);
  const AllPixelErrors ea = all_pixel_errors(after, truth.melanin, truth.haemoglobin);
  print("Canon x A, dominant sheet", before, eb);
  print("Canon x A, continuity", after, ea);
  ASSERT_GT(after.counts.fold, after.counts.pixels / 10);
  EXPECT_LE(ea.melanin_p95, 0.05);
  EXPECT_LE(ea.haemoglobin_p95, 0.05);
  EXPECT_LE(after.counts.fold_unresolved, after.counts.pixels / 50);
  EXPECT_LT(ea.melanin_p95, 0.7 * eb.melanin_p95);
  EXPECT_LT(ea.haemoglobin_p95, 0.7 * eb.haemoglobin_p95);
}

// The fold study's marks truth on the Canon (docs/inversion.md "Measured: the fold study", 480 × 360): the
// freckles and moles keep their melanin with continuity alone. Before the front rule the 95th percentile
// inside the marks was 42 % (whole moles on the other sheet); the dominant sheet's is 43 %.
TEST(FoldChoiceMeasuredCamera, MarksSurviveOnTheCanonUnderA) {
  const std::optional<CanonUnderA> canon = canon_under_a();
  if (!canon) GTEST_SKIP() << "no Canon_EOS_5D_Mark_III_380_780_5.csv (../shared/data): skipped";
  const spectral::CameraResponse& filters = canon->filters;
  const SkinInverse& inverse = canon->inverse;
  const double melanin[2] = {0.01, 0.30}, haemoglobin[2] = {0.004, 0.09};
  const FoldTruth truth = fold_truth_maps(480, 360, melanin, haemoglobin, true);
  const image::Map photo =
      simulate_skin_photo(truth.melanin, truth.haemoglobin, &truth.shading, skin(), filters);
  InversionOptions old_choice;
  old_choice.resolve_folds = false;
  const InversionMaps before = invert_photo(photo, inverse, nullptr, old_choice);
  const InversionMaps after = invert_photo(photo, inverse, nullptr, {});
  const AllPixelErrors eb = all_pixel_errors(before, truth.melanin, truth.haemoglobin, &truth.marks);
  const AllPixelErrors ea = all_pixel_errors(after, truth.melanin, truth.haemoglobin, &truth.marks);
  print("Canon x A marks, dominant sheet", before, eb);
  print("Canon x A marks, continuity", after, ea);
  EXPECT_GT(eb.region_melanin_p95, 0.3);  // the marks are in the folds: the old choice loses them
  EXPECT_LE(ea.region_melanin_p95, 0.10);
  EXPECT_LE(ea.region_melanin_median, 0.01);
  EXPECT_LE(ea.melanin_p95, 0.05);
  EXPECT_LE(ea.haemoglobin_p95, 0.05);
}

}  // namespace
}  // namespace perfuse::capture
