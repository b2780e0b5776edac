// fold_resolution.cpp — a fold pixel's solution chosen by the known shading, then by continuity with its
// decided neighbours (quality-guided region growing, as in phase unwrapping); see fold_resolution.h.
#include "fold_resolution.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>
#include <utility>
#include <vector>

#include "perfuse/base/parallel.h"
#include "perfuse/base/quantile.h"

namespace perfuse::capture {

namespace {

constexpr int kMaxCandidates = 6;
// Candidates closer than this (table cells) are one: the same sheet seen from two triangles.
constexpr double kCandidateCells = 0.05;
// Neighbours whose colour direction differs by more than about this (radians) count little: a mark's edge.
// Smooth skin changes its colour direction by ~1e-3 per pixel; a freckle's edge by 1e-2 to 1e-1.
constexpr double kColourEdge = 0.01;
// Below this colour-weighted support (about three like-coloured decided neighbours: a pixel at the
// growth front, or across a mark's edge) the neighbours' first-order extrapolation is not trusted and a
// candidate costs its nearer chromophore to their plain mean (see `evaluate`). Measured with
// `perfuse evaluate folds` (docs/inversion.md "Measured: the fold study"): 1, 2, 3, 4, 5 and "always" on
// the Canon, then 3 confirmed on the Nikon D850 and Sony ILCE-7M3.
constexpr double kFrontSupport = 3.0;
// Below this total neighbour weight a pixel waits until every better-supported one is decided.
constexpr double kWeakSupport = 0.05;
// The known shading decides where its best candidate explains |o| this much better than the runner-up.
constexpr double kShadingClear = 0.5;
// A choice from context is never as sure as a unique colour: a chosen fold's confidence is at most this.
constexpr double kChosenConfidence = 0.9;

struct FoldPixel {
  std::int32_t pixel;
  std::int8_t count = 0;  // candidates
  std::int8_t chosen = -1;
  std::array<std::array<float, 2>, kMaxCandidates> candidate{};  // continuous (melanin, haemoglobin) indices
};

constexpr int kUnusable = kFlagOutOfGamut | kFlagDark | kFlagSaturated | kFlagMasked | kFlagInvalid;

// The state the three steps share: the photo's planes, the maps being rewritten, the fold pixels.
class FoldResolver {
 public:
  FoldResolver(InversionMaps& out, const image::Map& photo, const std::array<int, 3>& channel,
               const SkinInverse& inverse, const InversionOptions& options)
      : W(photo.width()),
        H(photo.height()),
        N(std::size_t(W) * H),
        r(photo.plane(channel[0])),
        g(photo.plane(channel[1])),
        b(photo.plane(channel[2])),
        melanin(out.melanin.plane(0)),
        haemoglobin(out.haemoglobin.plane(0)),
        shading(out.shading.plane(0)),
        confidence(out.confidence.plane(0)),
        flags(out.confidence.plane(1)),
        inverse(inverse),
        table(inverse.table()),
        options(options) {}

  void collect_candidates();
  std::int64_t choose_by_shading(const image::Map& known_shading);
  std::int64_t grow_by_continuity();
  std::size_t fold_count() const { return folds.size(); }

 private:
  double length(std::size_t p) const {
    return std::sqrt(double(r[p]) * r[p] + double(g[p]) * g[p] + double(b[p]) * b[p]);
  }
  void direction(std::size_t p, double* n) const {
    const double l = length(p), inv = l > 0 ? 1 / l : 0;
    n[0] = r[p] * inv, n[1] = g[p] * inv, n[2] = b[p] * inv;
  }
  void take(FoldPixel& f, int c, double ratio, std::uint8_t how);
  void index_decided_pixels();
  double evaluate(const FoldPixel& f, int* chosen, double* ratio) const;
  void push_neighbours_of(std::size_t p);
  void seed_queue();

  using Entry = std::pair<float, std::int32_t>;  // (priority, fold index)

  const int W, H;
  const std::size_t N;
  const float *r, *g, *b;
  float *melanin, *haemoglobin, *shading, *confidence, *flags;
  const SkinInverse& inverse;
  const NormalisedSkinTable& table;
  const InversionOptions& options;
  std::vector<FoldPixel> folds;
  std::vector<std::int32_t> fold_of;
  std::vector<std::array<float, 2>> index;  // continuous table indices of decided pixels (NaN: not)
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
};

// The fold pixels and their candidates.
void FoldResolver::collect_candidates() {
  fold_of.assign(N, -1);
  for (std::size_t p = 0; p < N; ++p)
    if (static_cast<int>(flags[p]) & kFlagFold) {
      fold_of[p] = static_cast<std::int32_t>(folds.size());
      folds.push_back({static_cast<std::int32_t>(p)});
    }
  parallel_chunks(static_cast<int>(folds.size()), 256, options.nthreads, [&](int begin, int end) {
    auto workspace = inverse.workspace();
    std::vector<std::array<double, 2>> solutions;
    for (int k = begin; k < end; ++k) {
      FoldPixel& f = folds[k];
      double x, y;
      if (!table.normalise(r[f.pixel], g[f.pixel], b[f.pixel], &x, &y)) continue;
      inverse.mesh_solutions(x, y, *workspace, &solutions, kCandidateCells);
      f.count = static_cast<std::int8_t>(std::min<std::size_t>(solutions.size(), kMaxCandidates));
      for (int c = 0; c < f.count; ++c)
        f.candidate[c] = {static_cast<float>(solutions[c][0]), static_cast<float>(solutions[c][1])};
    }
  });
}

// A candidate taken: the maps at its indices, `ratio` its cost over the runner-up's.
void FoldResolver::take(FoldPixel& f, int c, double ratio, std::uint8_t how) {
  const std::size_t p = f.pixel;
  const double mi = f.candidate[c][0], hi = f.candidate[c][1];
  const auto& axes = table.axes();
  f.chosen = static_cast<std::int8_t>(c);
  melanin[p] = static_cast<float>(axes.melanin.value_at(mi));
  haemoglobin[p] = static_cast<float>(axes.haemoglobin.value_at(hi));
  shading[p] = static_cast<float>(length(p) / table.rgb_length(mi, hi));
  const int old = static_cast<int>(flags[p]);
  flags[p] = static_cast<float>(old | how);
  confidence[p] = (old & kUnusable)
                      ? 0.0f
                      : static_cast<float>(kChosenConfidence * inverse.conditioning_confidence(mi, hi) *
                                           std::clamp(1 - ratio, 0.0, 1.0));
}

// 1. The known shading: |o| = d · |k(m, h)| picks the candidate whose |k| explains the pixel's length.
std::int64_t FoldResolver::choose_by_shading(const image::Map& known_shading) {
  const float* known = known_shading.plane(0);
  // Its scale against the inversion's d, from the clean pixels.
  std::vector<float> ratios;
  for (std::size_t p = 0; p < N; p += std::max<std::size_t>(1, N / 200000))
    if (!(static_cast<int>(flags[p]) & (kUnusable | kFlagFold)) && known[p] > 0 && std::isfinite(shading[p]))
      ratios.push_back(shading[p] / known[p]);
  const double scale = ratios.empty() ? 1.0 : quantile(std::move(ratios), 0.5);
  std::int64_t chosen_count = 0;
  for (FoldPixel& f : folds) {
    const double d = known[f.pixel] * scale;
    if (f.count < 2 || !(d > 0) || !std::isfinite(d)) continue;
    const double l = length(f.pixel);
    double best = INFINITY, second = INFINITY;
    int chosen = -1;
    for (int c = 0; c < f.count; ++c) {
      const double cost =
          std::abs(std::log(l / (d * table.rgb_length(f.candidate[c][0], f.candidate[c][1]))));
      if (cost < best)
        second = best, best = cost, chosen = c;
      else if (cost < second)
        second = cost;
    }
    const double ratio = best / std::max(second, 1e-12);
    if (chosen >= 0 && ratio < kShadingClear) {
      take(f, chosen, ratio, kFlagFoldByShading);
      ++chosen_count;
    }
  }
  return chosen_count;
}

// Continuous table indices of every decided pixel (NaN: not decided or not usable).
void FoldResolver::index_decided_pixels() {
  const auto& axes = table.axes();
  index.assign(N, {NAN, NAN});
  parallel_chunks(H, 16, options.nthreads, [&](int begin, int end) {
    for (std::size_t p = std::size_t(begin) * W; p < std::size_t(end) * W; ++p) {
      const int f = static_cast<int>(flags[p]);
      if (f & kUnusable) continue;
      if (f & kFlagFold) {
        const FoldPixel& fold = folds[fold_of[p]];
        if (fold.chosen >= 0) index[p] = fold.candidate[fold.chosen];
        continue;
      }
      index[p] = {static_cast<float>(axes.melanin.position(melanin[p])),
                  static_cast<float>(axes.haemoglobin.position(haemoglobin[p]))};
    }
  });
}

// The choice at fold pixel f from its decided neighbours: the candidate nearest their colour-weighted
// mean (the front rule below where that support is thin); its priority (lower first) the best cost over
// the runner-up's, plus 1 for weak support.
double FoldResolver::evaluate(const FoldPixel& f, int* chosen, double* ratio) const {
  const int x = f.pixel % W, y = f.pixel / W;
  double n[3];
  direction(f.pixel, n);
  const auto edge = [](const double* a, const double* c) {
    return ((a[0] - c[0]) * (a[0] - c[0]) + (a[1] - c[1]) * (a[1] - c[1]) + (a[2] - c[2]) * (a[2] - c[2])) /
           (kColourEdge * kColourEdge);
  };
  double weight = 0, pm = 0, ph = 0;
  // The neighbours decided, whatever their colour: their count and mean indices.
  int decided = 0;
  double um = 0, uh = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      if ((dx | dy) == 0) continue;
      const int qx = x + dx, qy = y + dy;
      if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
      const std::size_t q = std::size_t(qy) * W + qx;
      if (!std::isfinite(index[q][0])) continue;
      double nq[3];
      direction(q, nq);
      const double w = ((dx & dy) ? 0.7 : 1.0) * std::exp(-0.5 * edge(n, nq));
      // First order where the pixel beyond q is decided too: the line through both, extended to this
      // pixel. A smooth map crossing a fold's crease keeps its direction; the other sheet's solution
      // turns back there, equal in value but not in slope.
      double em = index[q][0], eh = index[q][1];
      const int rx = qx + dx, ry = qy + dy;
      if (rx >= 0 && ry >= 0 && rx < W && ry < H) {
        const std::size_t s2 = std::size_t(ry) * W + rx;
        if (std::isfinite(index[s2][0])) {
          double ns[3];
          direction(s2, ns);
          if (edge(nq, ns) < 1) em = 2 * em - index[s2][0], eh = 2 * eh - index[s2][1];
        }
      }
      weight += w, pm += w * em, ph += w * eh;
      ++decided, um += index[q][0], uh += index[q][1];
    }
  if (!(weight > 0)) return INFINITY;
  pm /= weight, ph /= weight;
  // With little like-coloured support (the growth front, a mark's edge) a mark changes one
  // chromophore: a freckle or mole its melanin over continuous blood, a vascular mark its haemoglobin
  // over continuous melanin. The candidate then costs its nearer axis to the decided neighbours'
  // plain mean, min(|Δm|, |Δh|): the right sheet keeps one of the two (to the skin's fine texture),
  // the other sheet generally neither.
  const bool little_support = weight < kFrontSupport;
  um /= decided, uh /= decided;
  double best = INFINITY, second = INFINITY;
  *chosen = -1;
  for (int c = 0; c < f.count; ++c) {
    const double cost = little_support
                            ? std::min(std::abs(f.candidate[c][0] - um), std::abs(f.candidate[c][1] - uh))
                            : std::hypot(f.candidate[c][0] - pm, f.candidate[c][1] - ph);
    if (cost < best)
      second = best, best = cost, *chosen = c;
    else if (cost < second)
      second = cost;
  }
  *ratio = std::isfinite(second) ? best / std::max(second, 1e-12) : 0.0;
  return *ratio + (weight < kWeakSupport ? 1.0 : 0.0);
}

void FoldResolver::push_neighbours_of(std::size_t p) {
  const int x = static_cast<int>(p % W), y = static_cast<int>(p / W);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int qx = x + dx, qy = y + dy;
      if ((dx | dy) == 0 || qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
      const std::int32_t k = fold_of[std::size_t(qy) * W + qx];
      if (k < 0 || folds[k].chosen >= 0 || folds[k].count < 1) continue;
      int chosen = -1;
      double ratio = 0;
      const double priority = evaluate(folds[k], &chosen, &ratio);
      if (std::isfinite(priority)) queue.push({static_cast<float>(priority), k});
    }
}

// The growth starts beside every decided pixel: fold pixels the shading chose, and the clean pixels that
// border a fold pixel.
void FoldResolver::seed_queue() {
  for (const FoldPixel& f : folds)
    if (f.chosen >= 0) push_neighbours_of(f.pixel);
  for (std::size_t p = 0; p < N; ++p)
    if (fold_of[p] < 0 && std::isfinite(index[p][0])) {
      const int x = static_cast<int>(p % W), y = static_cast<int>(p / W);
      bool borders = false;
      for (int dy = -1; dy <= 1 && !borders; ++dy)
        for (int dx = -1; dx <= 1 && !borders; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx >= 0 && qy >= 0 && qx < W && qy < H && fold_of[std::size_t(qy) * W + qx] >= 0)
            borders = true;
        }
      if (borders) push_neighbours_of(p);
    }
}

// 2. Continuity: region growing from the decided pixels, the clearest choice first.
std::int64_t FoldResolver::grow_by_continuity() {
  index_decided_pixels();
  seed_queue();
  std::int64_t chosen_count = 0;
  while (!queue.empty()) {
    const auto [priority, k] = queue.top();
    queue.pop();
    FoldPixel& f = folds[k];
    if (f.chosen >= 0) continue;
    int chosen = -1;
    double ratio = 0;
    const double now = evaluate(f, &chosen, &ratio);
    if (chosen < 0) continue;
    if (now > priority + 1e-6 && !queue.empty() && now > queue.top().first) {
      queue.push({static_cast<float>(now), k});  // its support changed: back in line
      continue;
    }
    take(f, chosen, ratio, kFlagFoldByContinuity);
    index[f.pixel] = f.candidate[chosen];
    ++chosen_count;
    push_neighbours_of(f.pixel);
  }
  return chosen_count;
}

}  // namespace

void resolve_folds(InversionMaps& out, const image::Map& photo, const std::array<int, 3>& channel,
                   const SkinInverse& inverse, const InversionOptions& options) {
  FoldResolver resolver(out, photo, channel, inverse, options);
  resolver.collect_candidates();
  const std::int64_t by_shading = options.shading ? resolver.choose_by_shading(*options.shading) : 0;
  const std::int64_t by_continuity = options.resolve_folds ? resolver.grow_by_continuity() : 0;
  out.counts.fold_by_shading = by_shading;
  out.counts.fold_by_continuity = by_continuity;
  out.counts.fold_unresolved = static_cast<std::int64_t>(resolver.fold_count()) - by_shading - by_continuity;
}

}  // namespace perfuse::capture
