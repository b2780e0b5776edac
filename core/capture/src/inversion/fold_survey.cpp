// fold_survey.cpp — where a skin table folds, the truth maps of the fold study and all-pixel errors
// (docs/inversion.md "Folds"); the contract is in perfuse/capture/inversion_evaluation.h.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/quantile.h"
#include "perfuse/capture/inversion_evaluation.h"

namespace perfuse::capture {

FoldSurvey survey_folds(const image::Map& lut, std::string_view source, int supersample, int nthreads) {
  if (supersample < 1)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("supersample must be >= 1, got {}", supersample));
  const SkinInverse inverse(NormalisedSkinTable(lut, Normalisation::kSpherical, source),
                            InverseOptions{InversionMethod::kMesh, 0});
  const NormalisedSkinTable& table = inverse.table();
  const int M = table.melanin_count(), H = table.haemoglobin_count(), S = supersample;
  const auto& folded = inverse.folded_triangles();
  FoldSurvey out;
  std::vector<std::int64_t> column_fold(M - 1, 0), column_folded(M - 1, 0);
  parallel_chunks(M - 1, 1, nthreads, [&](int begin, int end) {
    auto workspace = inverse.workspace();
    for (int m = begin; m < end; ++m)
      for (int h = 0; h + 1 < H; ++h)
        for (int a = 0; a < S; ++a)
          for (int c = 0; c < S; ++c) {
            const double s = (a + 0.5) / S, t = (c + 0.5) / S;
            const auto k = table.rgb(m + s, h + t);
            double x, y;
            if (!table.normalise(k[0], k[1], k[2], &x, &y)) continue;
            const InverseSample sample = inverse.solve(x, y, *workspace);
            column_fold[m] += sample.solutions > 1;
            // The cell's triangles: {a, b, c} below the diagonal (s >= t), {a, c, d} above.
            const std::size_t triangle = 2 * (std::size_t(h) * (M - 1) + m) + (s >= t ? 0 : 1);
            column_folded[m] += folded[triangle];
          }
  });
  const std::int64_t per_column = std::int64_t(H - 1) * S * S;
  // The reversed sheet is the orientation fewer points have (the mesh's "folded" is against the larger
  // signed area, which a sheet compressed at high melanin can lose).
  std::int64_t total_folded = 0;
  for (std::int64_t c : column_folded)
    total_folded += c;
  if (2 * total_folded > per_column * (M - 1))
    for (std::int64_t& c : column_folded)
      c = per_column - c;
  std::int64_t fold = 0, folded_points = 0;
  const auto& axis = table.axes().melanin;
  for (int m = 0; m + 1 < M; ++m) {
    fold += column_fold[m], folded_points += column_folded[m];
    out.column_fraction.push_back(static_cast<double>(column_fold[m]) / per_column);
    out.column_melanin.push_back(axis.value_at(m + 0.5));
    if (column_fold[m] && std::isnan(out.melanin_onset)) out.melanin_onset = axis.value_at(m);
    if (column_folded[m] && std::isnan(out.folded_onset)) out.folded_onset = axis.value_at(m);
  }
  out.points = per_column * (M - 1);
  out.fold_fraction = static_cast<double>(fold) / out.points;
  out.folded_fraction = static_cast<double>(folded_points) / out.points;
  return out;
}

FoldTruth fold_truth_maps(int width, int height, const double melanin_range[2],
                          const double haemoglobin_range[2], bool structure, std::uint64_t seed) {
  if (width < 8 || height < 8)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("truth maps of {} x {}: need 8 x 8 or more", width, height));
  if (!(melanin_range[0] > 0 && melanin_range[1] > melanin_range[0] && haemoglobin_range[0] > 0 &&
        haemoglobin_range[1] > haemoglobin_range[0]))
    throw Error(ErrorCode::kInvalidArgument,
                "truth ranges: need 0 < first < last for melanin and haemoglobin");
  FoldTruth out;
  out.melanin = image::Map(width, height, {"melanin"});
  out.haemoglobin = image::Map(width, height, {"haemoglobin"});
  out.shading = image::Map(width, height, {"shading"});
  out.marks = image::Map(width, height, {"marks"}, 0.0f);
  const double lm0 = std::log(melanin_range[0]), lm1 = std::log(melanin_range[1]);
  const double lh0 = std::log(haemoglobin_range[0]), lh1 = std::log(haemoglobin_range[1]);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  // Fine texture: a sum of a few short-period waves with random phases.
  double phase[4];
  for (double& p : phase)
    p = 2 * M_PI * uniform(rng);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double u = (x + 0.5) / width, v = (y + 0.5) / height;
      // A smooth wobble that keeps the ends inside the range.
      const double wu = std::clamp(u + 0.03 * std::sin(2 * M_PI * (2 * v + 0.3 * u)), 0.0, 1.0);
      const double wv = std::clamp(v + 0.03 * std::sin(2 * M_PI * (1.5 * u + 0.2)), 0.0, 1.0);
      double lm = lm0 + (lm1 - lm0) * wu, lh = lh0 + (lh1 - lh0) * wv;
      if (structure) {
        lm += 0.08 * std::sin(0.9 * x + 0.4 * y + phase[0]) * std::sin(0.7 * y - 0.2 * x + phase[1]);
        lh += 0.08 * std::sin(1.1 * y + 0.3 * x + phase[2]) * std::sin(0.6 * x + phase[3]);
        lm = std::clamp(lm, lm0, lm1), lh = std::clamp(lh, lh0, lh1);
      }
      out.melanin.at(x, y, 0) = static_cast<float>(std::exp(lm));
      out.haemoglobin.at(x, y, 0) = static_cast<float>(std::exp(lh));
      out.shading.at(x, y, 0) =
          static_cast<float>(0.55 + 0.4 * std::cos(M_PI * (u - 0.5)) * std::cos(M_PI * (v - 0.5)));
    }
  if (structure) {
    // Freckles (many, small) and moles (few, larger): melanin raised inside a disc.
    const int freckles = width * height / 900, moles = std::max(2, width * height / 20000);
    for (int k = 0; k < freckles + moles; ++k) {
      const bool mole = k >= freckles;
      const double radius = mole ? 4 + 2 * uniform(rng) : 1.5 + 1.5 * uniform(rng);
      const double factor = mole ? 3.0 : 1.8;
      const double cx = radius + uniform(rng) * (width - 2 * radius),
                   cy = radius + uniform(rng) * (height - 2 * radius);
      for (int y = std::max(0, int(cy - radius) - 1); y <= std::min(height - 1, int(cy + radius) + 1); ++y)
        for (int x = std::max(0, int(cx - radius) - 1); x <= std::min(width - 1, int(cx + radius) + 1); ++x) {
          if (std::hypot(x + 0.5 - cx, y + 0.5 - cy) > radius || out.marks.at(x, y, 0) > 0) continue;
          out.melanin.at(x, y, 0) =
              static_cast<float>(std::min(out.melanin.at(x, y, 0) * factor, melanin_range[1]));
          out.marks.at(x, y, 0) = 1;
        }
    }
  }
  return out;
}

AllPixelErrors all_pixel_errors(const InversionMaps& maps, const image::Map& melanin_truth,
                                const image::Map& haemoglobin_truth, const image::Map* region) {
  const int W = melanin_truth.width(), H = melanin_truth.height();
  if (maps.melanin.width() != W || maps.melanin.height() != H || haemoglobin_truth.width() != W ||
      haemoglobin_truth.height() != H)
    throw Error(ErrorCode::kInvalidArgument, "all_pixel_errors: maps and truths of different sizes");
  AllPixelErrors out;
  out.melanin = image::Map(W, H, {"melanin_error"}, NAN);
  out.haemoglobin = image::Map(W, H, {"haemoglobin_error"}, NAN);
  std::vector<float> m, h, rm, rh;
  for (std::size_t p = 0; p < std::size_t(W) * H; ++p) {
    const float mt = melanin_truth.data()[p], ht = haemoglobin_truth.data()[p];
    if (!(mt > 0) || !(ht > 0)) continue;
    // A pixel with no value (NaN) counts as a total loss.
    const float em =
        std::isfinite(maps.melanin.data()[p]) ? std::abs(maps.melanin.data()[p] - mt) / mt : 1.0f;
    const float eh =
        std::isfinite(maps.haemoglobin.data()[p]) ? std::abs(maps.haemoglobin.data()[p] - ht) / ht : 1.0f;
    out.melanin.data()[p] = em, out.haemoglobin.data()[p] = eh;
    m.push_back(em), h.push_back(eh);
    if (region && region->data()[p] > 0.5f) rm.push_back(em), rh.push_back(eh);
  }
  if (!m.empty()) {
    out.melanin_median = quantile(m, 0.5), out.melanin_p95 = quantile(m, 0.95);
    out.haemoglobin_median = quantile(h, 0.5), out.haemoglobin_p95 = quantile(h, 0.95);
  }
  if (!rm.empty()) {
    out.region_melanin_median = quantile(rm, 0.5), out.region_melanin_p95 = quantile(rm, 0.95);
    out.region_haemoglobin_median = quantile(rh, 0.5), out.region_haemoglobin_p95 = quantile(rh, 0.95);
  }
  return out;
}

}  // namespace perfuse::capture
