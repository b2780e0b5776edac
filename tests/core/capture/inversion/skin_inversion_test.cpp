// Chromophore inversion on simulated photos: a Kubelka–Munk LUT of 64² cells under Gaussian camera
// curves × a 3200 K blackbody, and a photo whose pixels are the skin model evaluated between the LUT's
// cells (3× supersampled, as thesis §3.4.2 does 4×) times a random shading d. Independent expectation:
// the (melanin, haemoglobin, d) the photo was made from. A constructed LUT with an analytic fold checks
// fold detection against the roots of its cubic.
#include "perfuse/capture/skin_inversion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"

namespace perfuse::capture {
namespace {

spectral::CameraResponse gaussian_camera_under_3200k() {
  const spectral::WavelengthGrid grid;
  spectral::CameraResponse camera;
  const double peaks[3] = {600, 540, 460}, widths[3] = {30, 30, 25};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    for (double nm : grid.wavelengths_nm())
      v.push_back(std::exp(-0.5 * std::pow((nm - peaks[c]) / widths[c], 2)));
    camera.curves[c] = spectral::Spectrum(grid, v);
  }
  camera.origin = "gaussian";
  return spectral::combined_with_light(camera, spectral::blackbody_spectrum(3200, grid));
}

image::Map km_lut(int count) {
  spectral::SkinLutOptions options;
  options.melanin = {0.001, 0.5, count, spectral::AxisSpacing::kLog};
  options.haemoglobin = {0.001, 0.1, count, spectral::AxisSpacing::kLog};
  const auto table = spectral::skin_reflectance_table(spectral::SkinParameters::thesis(), options);
  return spectral::skin_lut(table, gaussian_camera_under_3200k(), "gaussian", "blackbody:3200");
}

struct SimulatedPhoto {
  image::Map photo, melanin, haemoglobin, shading;
};

// Every point of a `factor`× finer table that is not on the coarse table's nodes.
SimulatedPhoto simulated_photo(int count, int factor) {
  const image::Map fine = km_lut(factor * (count - 1) + 1);
  const spectral::SkinLutAxes axes = spectral::skin_lut_axes(fine, "fine LUT");
  SimulatedPhoto out;
  const int W = fine.width(), H = fine.height();
  out.photo = image::Map(W, H, {"R", "G", "B"});
  out.melanin = image::Map(W, H, {"melanin"}, NAN);
  out.haemoglobin = image::Map(W, H, {"haemoglobin"}, NAN);
  out.shading = image::Map(W, H, {"shading"});
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> shading(0.3, 1.0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double d = shading(rng);
      for (int c = 0; c < 3; ++c)
        out.photo.at(x, y, c) = static_cast<float>(d * fine.at(x, y, c));
      out.shading.at(x, y, 0) = static_cast<float>(d);
      if (x % factor != 0 && y % factor != 0) {  // between the coarse nodes
        out.melanin.at(x, y, 0) = static_cast<float>(axes.melanin.value(x));
        out.haemoglobin.at(x, y, 0) = static_cast<float>(axes.haemoglobin.value(y));
      }
    }
  return out;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

struct Errors {
  double melanin_median, melanin_p95, haemoglobin_median, haemoglobin_p95, shading_median;
  double flagged_fraction;
};

Errors errors(const InversionMaps& maps, const SimulatedPhoto& truth) {
  std::vector<double> m, h, d;
  std::size_t considered = 0, flagged = 0;
  for (int y = 0; y < truth.photo.height(); ++y)
    for (int x = 0; x < truth.photo.width(); ++x) {
      const double mt = truth.melanin.at(x, y, 0), ht = truth.haemoglobin.at(x, y, 0);
      if (!std::isfinite(mt)) continue;
      ++considered;
      if (maps.confidence.at(x, y, 0) < 1) {
        ++flagged;
        continue;
      }
      m.push_back(std::abs(maps.melanin.at(x, y, 0) - mt) / mt);
      h.push_back(std::abs(maps.haemoglobin.at(x, y, 0) - ht) / ht);
      d.push_back(std::abs(maps.shading.at(x, y, 0) - truth.shading.at(x, y, 0)) / truth.shading.at(x, y, 0));
    }
  return {percentile(m, 0.5),  percentile(m, 0.95), percentile(h, 0.5),
          percentile(h, 0.95), percentile(d, 0.5),  static_cast<double>(flagged) / considered};
}

class SkinInversionAccuracy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lut_ = new image::Map(km_lut(64));
    truth_ = new SimulatedPhoto(simulated_photo(64, 3));
  }
  static void TearDownTestSuite() {
    delete lut_;
    delete truth_;
  }
  static Errors run(InversionMethod method, Normalisation normalisation, int grid) {
    InverseOptions options;
    options.method = method;
    options.grid_resolution = grid;
    const SkinInverse inverse(NormalisedSkinTable(*lut_, normalisation, "LUT"), options);
    const InversionMaps maps = invert_photo(truth_->photo, inverse, nullptr, {});
    std::printf("%s %s: %lld pixels, fold %lld, out of gamut %lld, dark %lld, solved exactly %lld\n",
                normalisation_name(normalisation), inversion_method_name(method),
                (long long)maps.counts.pixels, (long long)maps.counts.fold,
                (long long)maps.counts.out_of_gamut, (long long)maps.counts.dark,
                (long long)maps.counts.exact);
    return errors(maps, *truth_);
  }
  static image::Map* lut_;
  static SimulatedPhoto* truth_;
};
image::Map* SkinInversionAccuracy::lut_ = nullptr;
SimulatedPhoto* SkinInversionAccuracy::truth_ = nullptr;

TEST_F(SkinInversionAccuracy, MeshAndNaturalBeatNearestOutsideFlaggedPixels) {
  const Errors mesh = run(InversionMethod::kMesh, Normalisation::kSpherical, 512);
  const Errors natural = run(InversionMethod::kNatural, Normalisation::kSpherical, 256);
  const Errors nearest = run(InversionMethod::kNearest, Normalisation::kSpherical, 512);
  for (const auto* e : {&mesh, &natural, &nearest}) {
    std::printf(
        "median / p95 relative error: melanin %.4f / %.4f, haemoglobin %.4f / %.4f, shading %.4f; "
        "flagged %.3f\n",
        e->melanin_median, e->melanin_p95, e->haemoglobin_median, e->haemoglobin_p95, e->shading_median,
        e->flagged_fraction);
  }
  // Nearest cannot do better than the table's spacing: a third of a log step is 3 % in haemoglobin.
  EXPECT_GT(nearest.haemoglobin_median, 0.01);
  EXPECT_LT(mesh.haemoglobin_median, 0.5 * nearest.haemoglobin_median);
  EXPECT_LT(natural.haemoglobin_median, 0.5 * nearest.haemoglobin_median);
  EXPECT_LT(mesh.melanin_median, 0.5 * nearest.melanin_median);
  EXPECT_LT(natural.melanin_median, 0.5 * nearest.melanin_median);
  EXPECT_LT(mesh.haemoglobin_median, 0.01);
  EXPECT_LT(mesh.shading_median, 0.01);
}

TEST_F(SkinInversionAccuracy, CottonBilinearIsAccurateAndSphericalBilinearIsRefused) {
  const Errors bilinear = run(InversionMethod::kBilinear, Normalisation::kCotton, 512);
  const Errors mesh = run(InversionMethod::kMesh, Normalisation::kCotton, 512);
  EXPECT_LT(bilinear.haemoglobin_median, 0.01);
  EXPECT_LT(mesh.haemoglobin_median, 0.01);
  EXPECT_THROW(SkinInverse(NormalisedSkinTable(*lut_, Normalisation::kSpherical, "LUT"),
                           InverseOptions{InversionMethod::kBilinear, 64}),
               Error);
}

TEST_F(SkinInversionAccuracy, DenseGridAgreesWithTheExactInverse) {
  InverseOptions exact_options{InversionMethod::kMesh, 0};
  InverseOptions grid_options{InversionMethod::kMesh, 1024};
  const SkinInverse exact(NormalisedSkinTable(*lut_, Normalisation::kSpherical, "LUT"), exact_options);
  const SkinInverse grid(NormalisedSkinTable(*lut_, Normalisation::kSpherical, "LUT"), grid_options);
  const InversionMaps a = invert_photo(truth_->photo, exact, nullptr, {});
  const InversionMaps b = invert_photo(truth_->photo, grid, nullptr, {});
  const std::int64_t clean = b.counts.pixels - b.counts.fold - b.counts.out_of_gamut;
  EXPECT_GT(b.counts.pixels - b.counts.exact, clean * 3 / 4) << "most clean pixels go through the grid";
  std::vector<double> difference;
  for (std::size_t p = 0; p < a.haemoglobin.pixel_count(); ++p) {
    if (a.confidence.data()[p] < 1) continue;
    EXPECT_EQ(a.confidence.plane(1)[p], b.confidence.plane(1)[p]) << "pixel " << p;
    // The grid blends its nodes' graded confidence: within 2 % of the exact one.
    EXPECT_NEAR(a.confidence.data()[p], b.confidence.data()[p], 0.02) << "pixel " << p;
    difference.push_back(std::abs(a.haemoglobin.data()[p] - b.haemoglobin.data()[p]) /
                         a.haemoglobin.data()[p]);
  }
  EXPECT_LT(percentile(difference, 0.5), 1e-3);
  EXPECT_LT(percentile(difference, 0.95), 1e-2);
}

// invert_photo's whole-photo pass (8 lanes at a time where the CPU has AVX2, PERFUSE_SIMD=sse forces the
// scalar path; ctest runs this test both ways) against a plain per-pixel reference written here from the
// contract: normalise in double, the grid where its cell is clean, else the exact solve. The photo carries
// every case a lane can leave the fast path by: masked, NaN, negative, dark, saturated, and a width that
// is not a multiple of 8.
TEST_F(SkinInversionAccuracy, PhotoPassEqualsThePerPixelPath) {
  image::Map photo = truth_->photo;
  image::Map mask(photo.width(), photo.height(), {"Y"}, 1.0f);
  for (std::size_t p = 0; p < photo.pixel_count(); ++p) {
    float* r = photo.plane(0) + p;
    float* g = photo.plane(1) + p;
    if (p % 37 == 0) *r = NAN;
    if (p % 41 == 0) *g = -0.01f;
    if (p % 53 == 0) *r *= 1e-3f, *g *= 1e-3f, photo.plane(2)[p] *= 1e-3f;
    if (p % 59 == 0) *r = 1.0f;
    if (p % 7 == 3) mask.data()[p] = 0;
  }
  InversionOptions options;
  options.dark_level = 1e-3;
  options.saturation_level = 0.998;
  options.resolve_folds = false;  // the per-pixel pass alone (the fold choice has its own tests)
  struct Case {
    Normalisation normalisation;
    InversionMethod method;
    int grid;
  };
  for (const Case& c : {Case{Normalisation::kSpherical, InversionMethod::kMesh, 1024},
                        Case{Normalisation::kSpherical, InversionMethod::kNatural, 256},
                        Case{Normalisation::kCotton, InversionMethod::kBilinear, 512},
                        Case{Normalisation::kCotton, InversionMethod::kMesh, 64}}) {
    const SkinInverse inverse(NormalisedSkinTable(*lut_, c.normalisation, "LUT"),
                              InverseOptions{c.method, c.grid});
    const std::string name =
        std::string(normalisation_name(c.normalisation)) + " " + inversion_method_name(c.method);
    const image::Map* const skins[] = {nullptr, &mask};
    for (const image::Map* skin : skins) {
      const InversionMaps maps = invert_photo(photo, inverse, skin, options);
      const auto workspace = inverse.workspace();
      const auto& axes = inverse.table().axes();
      std::int64_t close = 0, compared = 0, flagged = 0;
      for (std::size_t p = 0; p < photo.pixel_count(); ++p) {
        const double R = photo.plane(0)[p], G = photo.plane(1)[p], B = photo.plane(2)[p];
        int flags = 0;
        double x = 0, y = 0;
        if (skin && !(mask.data()[p] > 0.5f))
          flags = kFlagMasked;
        else if (!(R >= 0 && G >= 0 && B >= 0) || !std::isfinite(R + G + B) ||
                 !inverse.table().normalise(R, G, B, &x, &y))
          flags = kFlagInvalid;
        const float flags_out = maps.confidence.plane(1)[p];
        if (flags != 0) {
          ASSERT_EQ(flags_out, flags) << name << " pixel " << p;
          ASSERT_TRUE(std::isnan(maps.melanin.data()[p])) << name << " pixel " << p;
          continue;
        }
        if (std::max({R, G, B}) < 1e-3) flags |= kFlagDark;
        if (std::max({R, G, B}) >= 0.998) flags |= kFlagSaturated;
        float m, h, k, graded;
        if (!inverse.grid_values(x, y, &m, &h, &k, &graded)) {
          const InverseSample s = inverse.solve(x, y, *workspace);
          m = static_cast<float>(axes.melanin.value_at(s.melanin_index));
          h = static_cast<float>(axes.haemoglobin.value_at(s.haemoglobin_index));
          k = static_cast<float>(inverse.table().rgb_length(s.melanin_index, s.haemoglobin_index));
          graded = static_cast<float>(inverse.conditioning_confidence(s.melanin_index, s.haemoglobin_index));
          flags |= s.flags;
        }
        ASSERT_EQ(flags_out, flags) << name << " pixel " << p;
        flagged += flags != 0;
        const double d = std::sqrt(R * R + G * G + B * B) / k;
        const double worst = std::max({std::abs(double(maps.melanin.data()[p]) - m) / m,
                                       std::abs(double(maps.haemoglobin.data()[p]) - h) / h,
                                       std::abs(double(maps.shading.data()[p]) - d) / d});
        ++compared;
        close += worst <= 1e-4;
        ASSERT_LE(worst, 2e-2) << name << " pixel " << p;
        const double confidence = (flags & (kFlagDark | kFlagSaturated | kFlagOutOfGamut)) ? 0.0 : graded;
        if (!(flags & kFlagFold))
          ASSERT_NEAR(maps.confidence.data()[p], confidence, 1e-4) << name << " pixel " << p;
      }
      EXPECT_GT(compared, std::int64_t(photo.pixel_count()) / 2) << name;
      EXPECT_GT(flagged, 100) << name << ": the dark and saturated pixels";
      EXPECT_GE(close, compared - compared / 1000) << name << ": within 1e-4 of the double-precision path";
    }
  }
}

// RGB = (1, 1 + t, 3 + g(s)) with g(s) = s³ − 0.75 s over s ∈ [−1.5, 1.5] (x) and t ∈ [0, 1] (y): in
// Cotton space (G/R, B/R) = (1 + t, 3 + g(s)). g is not monotonic on (−0.5, 0.5), so every colour with
// |g| < 0.25 has three preimages s (two at the creases): the fold region is |s| < 1.
image::Map folded_lut(int M, int H) {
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

TEST(SkinInversionFolds, MeshSolutionsAreTheRootsOfTheCubic) {
  const int M = 121, H = 11;
  const SkinInverse inverse(NormalisedSkinTable(folded_lut(M, H), Normalisation::kCotton, "folded"),
                            InverseOptions{InversionMethod::kMesh, 0});
  for (double g : {-0.2, -0.1, 0.05, 0.15}) {
    // The three real roots of s³ − 0.75 s − g = 0 (trigonometric form).
    std::vector<double> roots;
    const double p = -0.75, q = -g;
    for (int k = 0; k < 3; ++k)
      roots.push_back(2 * std::sqrt(-p / 3) *
                      std::cos(std::acos(3 * q / (2 * p) * std::sqrt(-3 / p)) / 3 - 2 * M_PI * k / 3));
    std::sort(roots.begin(), roots.end());
    auto solutions = inverse.mesh_solutions(1.5, 3 + g);
    ASSERT_EQ(solutions.size(), 3u) << "g = " << g;
    std::sort(solutions.begin(), solutions.end());
    for (int k = 0; k < 3; ++k) {
      const double s = -1.5 + 3.0 * solutions[k][0] / (M - 1);
      EXPECT_NEAR(s, roots[k], 2e-3) << "g = " << g;  // piecewise linear in cells of 0.025
      EXPECT_NEAR(solutions[k][1], 5, 1e-9);
    }
  }
  EXPECT_EQ(inverse.mesh_solutions(1.5, 3 + 1.0).size(), 1u);  // g = 1: s ≈ 1.23 only
}

// The mesh search (uniform buckets, crowded ones split again) against a search of every triangle: the
// same distinct solutions in the same order, dominant-orientation sheet first and within each sheet the
// triangles holding the point within barycentric 1e-9 before those within the colour tolerance only
// (8 float steps of the largest normalised coordinate, the answer clamped onto the triangle:
// docs/inversion.md), at points where the table's colours crowd (each a table point moved by a fraction
// of a cell) and at random points.
TEST(SkinInversionFolds, MeshSolutionsEqualASearchOfEveryTriangle) {
  const SkinInverse inverse(NormalisedSkinTable(km_lut(96), Normalisation::kSpherical, "LUT"),
                            InverseOptions{InversionMethod::kMesh, 0});
  const auto& points = inverse.table().points();
  const int M = inverse.table().melanin_count();
  const auto& triangles = inverse.mesh_triangles();
  const auto& folded = inverse.folded_triangles();
  double largest = 1;
  for (const auto& q : points)
    largest = std::max({largest, std::abs(q[0]), std::abs(q[1])});
  const double colour_tolerance = 8 * largest / (1 << 24);
  // Triangles of no more than 1e-20 extent² area (extent: the points' box's longer side) are holes.
  double box[4] = {INFINITY, -INFINITY, INFINITY, -INFINITY};
  for (const auto& q : points)
    box[0] = std::min(box[0], q[0]), box[1] = std::max(box[1], q[0]), box[2] = std::min(box[2], q[1]),
    box[3] = std::max(box[3], q[1]);
  const double extent = std::max(box[1] - box[0], box[3] - box[2]);
  const auto brute_force = [&](double x, double y) {
    // dominant strict, dominant within the colour tolerance, folded strict, folded within it; each in
    // triangle order
    std::vector<std::array<double, 2>> hits[4];
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      const auto& a = points[triangles[t][0]];
      const auto& u = points[triangles[t][1]];
      const auto& v = points[triangles[t][2]];
      const double det = (u[0] - a[0]) * (v[1] - a[1]) - (u[1] - a[1]) * (v[0] - a[0]);
      if (!(std::abs(det) > 1e-20 * extent * extent)) continue;
      const double l1 = ((x - a[0]) * (v[1] - a[1]) - (y - a[1]) * (v[0] - a[0])) / det;
      const double l2 = ((u[0] - a[0]) * (y - a[1]) - (u[1] - a[1]) * (x - a[0])) / det;
      double l[3] = {1 - l1 - l2, l1, l2};
      const bool strict = l[0] >= -1e-9 && l[1] >= -1e-9 && l[2] >= -1e-9;
      if (!strict) {  // the triangle's nearest point (on an edge), if within the colour tolerance
        double best = INFINITY;
        for (int c = 0; c < 3; ++c) {
          const int i = (c + 1) % 3, j = (c + 2) % 3;
          const auto& p = points[triangles[t][i]];
          const auto& q = points[triangles[t][j]];
          const double ex = q[0] - p[0], ey = q[1] - p[1];
          const double along =
              std::clamp(((x - p[0]) * ex + (y - p[1]) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
          const double distance = std::hypot(p[0] + along * ex - x, p[1] + along * ey - y);
          if (distance < best) best = distance, l[c] = 0, l[i] = 1 - along, l[j] = along;
        }
        if (best > colour_tolerance) continue;
      }
      std::array<double, 2> mh{0, 0};
      for (int c = 0; c < 3; ++c)
        mh[0] += l[c] * (triangles[t][c] % M), mh[1] += l[c] * (triangles[t][c] / M);
      hits[(folded[t] ? 2 : 0) + (strict ? 0 : 1)].push_back(mh);
    }
    std::vector<std::array<double, 2>> distinct;
    for (const auto& sheet : hits)
      for (const auto& hit : sheet) {
        bool known = false;
        for (const auto& s : distinct)
          known = known || std::hypot(s[0] - hit[0], s[1] - hit[1]) < 1.0;
        if (!known) distinct.push_back(hit);
      }
    return distinct;
  };
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
  for (const auto& q : points)
    lx = std::min(lx, q[0]), hx = std::max(hx, q[0]), ly = std::min(ly, q[1]), hy = std::max(hy, q[1]);
  const auto workspace = inverse.workspace();
  std::vector<std::array<double, 2>> solutions;
  int folds = 0;
  for (int i = 0; i < 3000; ++i) {
    double x, y;
    if (i % 3 == 0) {
      x = lx + (hx - lx) * unit(rng), y = ly + (hy - ly) * unit(rng);
    } else {  // near a table point: between it and its next point along the melanin axis
      const int k = std::uniform_int_distribution<int>(0, int(points.size()) - 2)(rng);
      const double f = unit(rng);
      x = points[k][0] + f * (points[k + 1][0] - points[k][0]) + 1e-7 * (unit(rng) - 0.5);
      y = points[k][1] + f * (points[k + 1][1] - points[k][1]) + 1e-7 * (unit(rng) - 0.5);
    }
    inverse.mesh_solutions(x, y, *workspace, &solutions, 1.0);
    const auto expected = brute_force(x, y);
    folds += expected.size() > 1;
    ASSERT_EQ(solutions.size(), expected.size()) << i << " at " << x << ", " << y;
    for (std::size_t s = 0; s < expected.size(); ++s) {
      EXPECT_NEAR(solutions[s][0], expected[s][0], 1e-9) << i;
      EXPECT_NEAR(solutions[s][1], expected[s][1], 1e-9) << i;
    }
  }
  EXPECT_GT(folds, 100) << "the queries reach the table's folds";
}

TEST(SkinInversionFolds, FlaggedPixelsCoverTheFoldRegion) {
  const int M = 61, H = 21;
  const image::Map lut = folded_lut(M, H);
  // The photo: the same surface sampled 4× finer, times a shading.
  const int W = 4 * (M - 1) + 1, PH = 4 * (H - 1) + 1;
  image::Map photo(W, PH, {"R", "G", "B"});
  for (int y = 0; y < PH; ++y)
    for (int x = 0; x < W; ++x) {
      const double s = -1.5 + 3.0 * x / (W - 1), t = static_cast<double>(y) / (PH - 1);
      photo.at(x, y, 0) = 0.5f;
      photo.at(x, y, 1) = static_cast<float>(0.5 * (1 + t));
      photo.at(x, y, 2) = static_cast<float>(0.5 * (3 + s * s * s - 0.75 * s));
    }
  for (InversionMethod method :
       {InversionMethod::kMesh, InversionMethod::kNearest, InversionMethod::kNatural}) {
    for (int grid : {0, 256}) {
      const SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kCotton, "folded"),
                                InverseOptions{method, grid});
      const InversionMaps maps = invert_photo(photo, inverse, nullptr, {});
      int inside = 0, inside_flagged = 0, outside = 0, outside_flagged = 0;
      for (int y = 1; y + 1 < PH; ++y)
        for (int x = 0; x < W; ++x) {
          const double s = -1.5 + 3.0 * x / (W - 1);
          const bool fold = (static_cast<int>(maps.confidence.at(x, y, 1)) & kFlagFold) != 0;
          if (std::abs(s) < 0.97) ++inside, inside_flagged += fold;
          // Natural neighbour also flags colours whose natural neighbours reach across the fold.
          const double clear = method == InversionMethod::kNatural ? 1.25 : 1.03;
          if (std::abs(s) > clear) ++outside, outside_flagged += fold;
          if (fold) EXPECT_LT(maps.confidence.at(x, y, 0), 1.0f);
        }
      EXPECT_EQ(inside_flagged, inside) << inversion_method_name(method) << " grid " << grid;
      EXPECT_EQ(outside_flagged, 0) << inversion_method_name(method) << " grid " << grid;
    }
  }
}

TEST(SkinInversionPixels, MaskDarkSaturatedOutOfGamutAndInvalidAreFlagged) {
  const image::Map lut = km_lut(32);
  const SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kSpherical, "LUT"),
                            InverseOptions{InversionMethod::kMesh, 128});
  image::Map photo(6, 1, {"R", "G", "B"});
  const auto set = [&](int x, float r, float g, float b) {
    photo.at(x, 0, 0) = r, photo.at(x, 0, 1) = g, photo.at(x, 0, 2) = b;
  };
  for (int x = 0; x < 6; ++x)
    set(x, 0.5f * lut.at(10, 10, 0), 0.5f * lut.at(10, 10, 1), 0.5f * lut.at(10, 10, 2));
  set(1, 0.001f * lut.at(10, 10, 0), 0.001f * lut.at(10, 10, 1), 0.001f * lut.at(10, 10, 2));  // dark
  set(2, 0.999f, 0.5f, 0.3f);                                                                  // saturated R
  set(3, 0.05f, 0.05f, 0.6f);                                                                  // blue
  set(4, NAN, 0.2f, 0.1f);                                                                     // invalid
  image::Map mask(6, 1, {"Y"}, 1.0f);
  mask.at(5, 0, 0) = 0;
  InversionOptions options;
  options.saturation_level = 0.998;
  const InversionMaps maps = invert_photo(photo, inverse, &mask, options);
  const auto flags = [&](int x) { return static_cast<int>(maps.confidence.at(x, 0, 1)); };
  EXPECT_EQ(flags(0), 0);
  EXPECT_EQ(maps.confidence.at(0, 0, 0), 1.0f);
  EXPECT_NEAR(maps.melanin.at(0, 0, 0), spectral::skin_lut_axes(lut, "LUT").melanin.value(10), 1e-5);
  EXPECT_NEAR(maps.shading.at(0, 0, 0), 0.5, 1e-4);
  EXPECT_TRUE(flags(1) & kFlagDark);
  EXPECT_TRUE(flags(2) & kFlagSaturated);
  EXPECT_TRUE(flags(3) & kFlagOutOfGamut);
  EXPECT_EQ(flags(4), kFlagInvalid);
  EXPECT_EQ(flags(5), kFlagMasked);
  for (int x = 1; x < 6; ++x)
    EXPECT_EQ(maps.confidence.at(x, 0, 0), 0.0f) << "pixel " << x;
  EXPECT_TRUE(std::isnan(maps.melanin.at(4, 0, 0)));
  EXPECT_TRUE(std::isnan(maps.haemoglobin.at(5, 0, 0)));
  EXPECT_EQ(maps.counts.masked, 1);
  EXPECT_EQ(maps.counts.invalid, 1);

  image::Map wrong_mask(5, 1, {"Y"}, 1.0f);
  EXPECT_THROW(invert_photo(photo, inverse, &wrong_mask, options), Error);
  image::Map grey(4, 4, {"Y"});
  EXPECT_THROW(invert_photo(grey, inverse, nullptr, options), Error);
}

TEST(SkinInversionTable, AxesComeBackFromTheMetadataAndBadTablesAreRefused) {
  const image::Map lut = km_lut(16);
  const auto axes = spectral::skin_lut_axes(lut, "LUT");
  EXPECT_EQ(axes.melanin.count, 16);
  EXPECT_DOUBLE_EQ(axes.melanin.first, 0.001);
  EXPECT_DOUBLE_EQ(axes.haemoglobin.last, 0.1);
  EXPECT_EQ(axes.haemoglobin.spacing, spectral::AxisSpacing::kLog);
  EXPECT_NEAR(axes.melanin.value_at(7.5), std::sqrt(axes.melanin.value(7) * axes.melanin.value(8)), 1e-12);
  image::Map no_axes = lut;
  no_axes.metadata().erase("perfuse:MelaninAxis");
  EXPECT_THROW(NormalisedSkinTable(no_axes, Normalisation::kSpherical, "LUT"), Error);
  image::Map cropped = lut.crop({0, 8, 0, 16});
  EXPECT_THROW(NormalisedSkinTable(cropped, Normalisation::kSpherical, "LUT"), Error);
  EXPECT_THROW(parse_inversion_method("cubic"), Error);
  EXPECT_THROW(parse_normalisation("lab"), Error);
}

}  // namespace
}  // namespace perfuse::capture
