#include "perfuse/rig/haemoglobin.h"

#if defined(__SSE__)
#include <xmmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define PERFUSE_RIG_AVX2 1  // an AVX2 + FMA kernel, chosen at run time on CPUs that have both
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/simd.h"
#include "perfuse/base/text.h"
#include "perfuse/blend/disc_statistics.h"
#include "perfuse/image/map_algo.h"

namespace perfuse::rig {

namespace {

using image::Map;

// A weighted term of Eq 4.15 at low resolution: weight · gain, and its bias and scale planes
// (scale nullptr: the neutral's scale0 = 1).
struct Term {
  float weight;
  const float* bias;
  const float* scale;
};

std::vector<Term> terms_for(const Rig& rig, const Weights& weights) {
  if (!std::isfinite(weights.neutral))
    throw Error(ErrorCode::kInvalidArgument, "the neutral's weight is not finite");
  std::vector<Term> terms;
  if (weights.neutral != 0) terms.push_back({float(weights.neutral), rig.neutral_bias.plane(0), nullptr});
  for (const auto& [name, w] : weights.expressions) {
    const int index = rig.find_expression(name);
    if (index < 0) {
      std::vector<std::string> known;
      for (const auto& e : rig.expressions)
        known.push_back(e.name);
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("the rig has no expression \"{}\" (it has: {})", name, fmt::join(known, ", ")));
    }
    if (!std::isfinite(w))
      throw Error(ErrorCode::kInvalidArgument, fmt::format("weight of \"{}\" is not finite", name));
    const RigExpression& e = rig.expressions[index];
    if (w != 0) terms.push_back({float(w * e.gain), e.bias.plane(0), e.scale.plane(0)});
  }
  return terms;
}

// The vertical sampling of output row y (resample_bilinear's rule): low rows y0, y1 and the weight of y1.
struct VerticalSample {
  int y0, y1;
  float wy;
};
VerticalSample vertical_sample(int y, double scale_y, int low_h) {
  const double sy = std::clamp((y + 0.5) * scale_y - 0.5, 0.0, double(low_h - 1));
  const int y0 = static_cast<int>(sy);
  return {y0, std::min(y0 + 1, low_h - 1), static_cast<float>(sy - y0)};
}

// Horizontal bilinear upsampling of one low-resolution row, by the tables of resample_bilinear. For an
// integer factor f over the whole width, interior columns follow f phases (x = f k + j samples
// lo[k + o_j] and lo[k + o_j + 1] with a weight w_j): the phase loop gives the same floats without
// the gathers of the table, and for f = 4 it runs 4 × 4 blocks in SSE registers.
struct HorizontalUpsampling {
  HorizontalUpsampling(const std::vector<int>& x0, const std::vector<int>& x1, const std::vector<float>& w,
                       int factor)
      : x0s(x0), x1s(x1), wxs(w), columns(int(x0.size())) {
    if (factor < 2 || columns % factor != 0 || columns / factor < 4) return;
    f = factor;
    for (int j = 0; j < f; ++j) {  // the phases, read off the table at k = 1, checked everywhere inside
      offsets.push_back(x0s[f + j] - 1);
      weights.push_back(wxs[f + j]);
    }
    for (int i = f; i < columns - f; ++i) {
      const int k = i / f, j = i % f;
      if (x0s[i] != k + offsets[j] || x1s[i] != x0s[i] + 1 || wxs[i] != weights[j]) {
        f = 0;  // not the pattern (rounding of a non-power-of-two factor): keep the table
        return;
      }
    }
  }

  void row(const float* lo, float* out) const {
    if (f == 0) {
      for (int i = 0; i < columns; ++i)
        out[i] = lo[x0s[i]] + wxs[i] * (lo[x1s[i]] - lo[x0s[i]]);
      return;
    }
    for (int i = 0; i < f; ++i)  // the clamped borders by the table
      out[i] = lo[x0s[i]] + wxs[i] * (lo[x1s[i]] - lo[x0s[i]]);
    for (int i = columns - f; i < columns; ++i)
      out[i] = lo[x0s[i]] + wxs[i] * (lo[x1s[i]] - lo[x0s[i]]);
    const int k_end = columns / f - 1;
    int k = 1;
#if defined(__SSE__)
    if (f == 4) {
      const __m128 w0 = _mm_set1_ps(weights[0]), w1 = _mm_set1_ps(weights[1]);
      const __m128 w2 = _mm_set1_ps(weights[2]), w3 = _mm_set1_ps(weights[3]);
      const int o0 = offsets[0], o1 = offsets[1], o2 = offsets[2], o3 = offsets[3];
      auto phase = [&](int o, __m128 w) {
        const __m128 a = _mm_loadu_ps(lo + k + o), b = _mm_loadu_ps(lo + k + o + 1);
        return _mm_add_ps(a, _mm_mul_ps(w, _mm_sub_ps(b, a)));
      };
      for (; k + 4 <= k_end; k += 4) {
        __m128 p0 = phase(o0, w0), p1 = phase(o1, w1), p2 = phase(o2, w2), p3 = phase(o3, w3);
        _MM_TRANSPOSE4_PS(p0, p1, p2, p3);  // rows: one k each, its 4 phases = 4 consecutive columns
        _mm_storeu_ps(out + 4 * k, p0);
        _mm_storeu_ps(out + 4 * k + 4, p1);
        _mm_storeu_ps(out + 4 * k + 8, p2);
        _mm_storeu_ps(out + 4 * k + 12, p3);
      }
    }
#endif
    for (; k < k_end; ++k)
      for (int j = 0; j < f; ++j) {
        const float a = lo[k + offsets[j]], b = lo[k + offsets[j] + 1];
        out[f * k + j] = a + weights[j] * (b - a);
      }
  }

  const std::vector<int>& x0s;
  const std::vector<int>& x1s;
  const std::vector<float>& wxs;
  int columns;
  int f = 0;
  std::vector<int> offsets;
  std::vector<float> weights;
};

// out[i] = (bias row, interpolated by wy) + h0[i] · (scale row, interpolated by wy): Eq 4.15 for one
// output row. The output is written with streaming stores where the CPU has them: it is not read
// again, and skipping the read-for-ownership saves a third of the memory traffic.
inline float apply_one(const float* h0, const float* ba, const float* bb, const float* sa, const float* sb,
                       float wy, int i) {
  return ba[i] + wy * (bb[i] - ba[i]) + h0[i] * (sa[i] + wy * (sb[i] - sa[i]));
}

void apply_row_sse(float* out, const float* h0, const float* ba, const float* bb, const float* sa,
                   const float* sb, float wy, int columns) {
  int i = 0;
#if defined(__SSE__)
  for (; i < columns && (reinterpret_cast<std::uintptr_t>(out + i) & 15) != 0; ++i)
    out[i] = apply_one(h0, ba, bb, sa, sb, wy, i);
  const __m128 w = _mm_set1_ps(wy);
  for (; i + 4 <= columns; i += 4) {
    const __m128 a = _mm_loadu_ps(ba + i), b = _mm_loadu_ps(bb + i);
    const __m128 c = _mm_loadu_ps(sa + i), d = _mm_loadu_ps(sb + i);
    const __m128 bias = _mm_add_ps(a, _mm_mul_ps(w, _mm_sub_ps(b, a)));
    const __m128 scale = _mm_add_ps(c, _mm_mul_ps(w, _mm_sub_ps(d, c)));
    _mm_stream_ps(out + i, _mm_add_ps(bias, _mm_mul_ps(_mm_loadu_ps(h0 + i), scale)));
  }
#endif
  for (; i < columns; ++i)
    out[i] = apply_one(h0, ba, bb, sa, sb, wy, i);
}

#if defined(PERFUSE_RIG_AVX2)
constexpr int kPrefetchAhead = 1024;  // floats of H0 prefetched ahead of its loads (docs/blend.md)
constexpr int kPlaneLead = 2;         // low rows past the next whose planes are prefetched into L2

// Σ weight · plane over one low-resolution row, for every term (8 lanes, fused multiply-adds).
__attribute__((target("avx2,fma"))) void combine_row_avx2(float* bias, float* scale,
                                                          const float* const* biases,
                                                          const float* const* scales, const float* weights,
                                                          int terms, int columns) {
  int i = 0;
  for (; i + 8 <= columns; i += 8) {
    __m256 b = _mm256_setzero_ps(), s = _mm256_setzero_ps();
    for (int t = 0; t < terms; ++t) {
      const __m256 w = _mm256_set1_ps(weights[t]);
      b = _mm256_fmadd_ps(w, _mm256_loadu_ps(biases[t] + i), b);
      s = scales[t] ? _mm256_fmadd_ps(w, _mm256_loadu_ps(scales[t] + i), s) : _mm256_add_ps(s, w);
    }
    _mm256_storeu_ps(bias + i, b);
    _mm256_storeu_ps(scale + i, s);
  }
  for (; i < columns; ++i) {
    float b = 0, s = 0;
    for (int t = 0; t < terms; ++t) {
      b = __builtin_fmaf(weights[t], biases[t][i], b);
      s = scales[t] ? __builtin_fmaf(weights[t], scales[t][i], s) : s + weights[t];
    }
    bias[i] = b, scale[i] = s;
  }
}

// The AVX2 path interpolates vertically first, at low resolution (two rows of low_w floats per plane,
// which stay in L1), then horizontally inside the Eq 4.15 kernel: each 8-lane output vector takes its
// two low-resolution neighbours by permutes from one 8-float load, so no full-width row is built.
// Bilinear sampling is separable, so this is the same function as the SSE path's horizontal-first
// order, rounded differently in the last bit; within the AVX2 path every column (vector, border or
// region) runs the same three fused multiply-adds, so a region equals the same pixels of a whole map.

// The horizontal sampling table read as a repeating pattern of 8-lane permutes: vector v of the run
// (columns x_begin + 8 v …) takes lanes lower[s] / upper[s] of the 8 floats loaded at low column
// base + (v / period) · advance + offset[s], s = v mod period, blended by weight[s].
struct PermutePattern {
  static constexpr int kMaxPeriod = 4;
  int x_begin = 0,
      x_end = 0;   // columns of the region the pattern covers, x_end − x_begin a multiple of 8 · period
  int period = 0;  // 0: no pattern, every column through the table
  int advance = 0, base = 0;
  bool split = false;  // upper lanes from a second load one column on (f = 1: 8 columns need 9 floats)
  int offset[kMaxPeriod] = {};
  alignas(32) int lower[kMaxPeriod][8] = {};
  alignas(32) int upper[kMaxPeriod][8] = {};
  alignas(32) float weight[kMaxPeriod][8] = {};
};

// The pattern of the table x0s / x1s / wxs over a region whose first output float sits at `first`
// (the run starts where the streaming stores are aligned), for an integer factor f whose period,
// f / gcd(f, 8) vectors, is at most kMaxPeriod; checked against the table at every vector it covers.
PermutePattern permute_pattern(const std::vector<int>& x0s, const std::vector<int>& x1s,
                               const std::vector<float>& wxs, int factor, const float* first) {
  PermutePattern p;
  const int columns = int(x0s.size());
  if (factor < 1) return p;
  const int period = factor / std::gcd(factor, 8);
  if (period > PermutePattern::kMaxPeriod) return p;
  int x = 0;
  while (x < columns && (x < factor || (reinterpret_cast<std::uintptr_t>(first + x) & 31) != 0))
    ++x;  // past the clamped left border, to an aligned column
  if (x + 8 * period > columns) return p;
  const int advance = 8 * period / factor;
  p.x_begin = x, p.period = period, p.advance = advance, p.base = x0s[x];
  for (int l = 0; l < 8 * period; ++l)
    p.split = p.split || x1s[x + l] - x0s[x + 8 * (l / 8)] > 7;
  auto fits = [&](int column, int base, int slot) {  // vector at `column`, loaded at `base`, as slot says
    for (int l = 0; l < 8; ++l) {
      const int lo = x0s[column + l] - base, hi = x1s[column + l] - base - (p.split ? 1 : 0);
      if (lo < 0 || lo > 7 || hi < 0 || hi > 7 || lo != p.lower[slot][l] || hi != p.upper[slot][l] ||
          wxs[column + l] != p.weight[slot][l])
        return false;
    }
    return true;
  };
  for (int s = 0; s < period; ++s) {  // the slots, read off the first period
    const int column = x + 8 * s;
    p.offset[s] = x0s[column] - p.base;
    for (int l = 0; l < 8; ++l) {
      p.lower[s][l] = x0s[column + l] - x0s[column];
      p.upper[s][l] = x1s[column + l] - x0s[column] - (p.split ? 1 : 0);
      p.weight[s][l] = wxs[column + l];
    }
    if (!fits(column, x0s[column], s)) return PermutePattern{};
  }
  int end = x, base = p.base;
  for (; end + 8 * period <= columns; end += 8 * period, base += advance) {
    bool ok = true;
    for (int s = 0; s < period && ok; ++s)
      ok = fits(end + 8 * s, base + p.offset[s], s);
    if (!ok) break;
  }
  p.x_end = end;
  return p;
}

// v[k] = a[k] + wy (b[k] − a[k]) for low columns [begin, end), one fused multiply-add each.
__attribute__((target("avx2,fma"))) void vertical_row_avx2(float* v, const float* a, const float* b, float wy,
                                                           int begin, int end) {
  const __m256 w = _mm256_set1_ps(wy);
  int k = begin;
  for (; k + 8 <= end; k += 8) {
    const __m256 lo = _mm256_loadu_ps(a + k);
    _mm256_storeu_ps(v + k, _mm256_fmadd_ps(w, _mm256_sub_ps(_mm256_loadu_ps(b + k), lo), lo));
  }
  for (; k < end; ++k)
    v[k] = __builtin_fmaf(wy, b[k] - a[k], a[k]);
}

// One output column through the table: the same three fused multiply-adds as a vector lane.
__attribute__((target("avx2,fma"))) inline float apply_column_fma(const float* vb, const float* vs, float h0,
                                                                  int x0, int x1, float wx) {
  const float bias = __builtin_fmaf(wx, vb[x1] - vb[x0], vb[x0]);
  const float scale = __builtin_fmaf(wx, vs[x1] - vs[x0], vs[x0]);
  return __builtin_fmaf(h0, scale, bias);
}

// Cache lines to prefetch into L2 while a row is evaluated: lines [line_begin, line_end) of each of
// `count` planes' row, one per output vector, so the 13 planes a later combination reads stream in
// beside H0 instead of in one burst of misses when it runs (L1 could not hold them).
struct PrefetchPlan {
  const char* const* rows = nullptr;  // each plane's low-resolution row
  int count = 0, line_begin = 0, line_end = 0;
  int plane = 0, line = 0;
  void start() { plane = line_begin < line_end ? 0 : count, line = line_begin; }
  void issue() {
    if (plane >= count) return;
    _mm_prefetch(rows[plane] + std::size_t(line) * 64, _MM_HINT_T1);
    if (++line == line_end) line = line_begin, ++plane;
  }
};

// Eq 4.15 for one output row from the vertically interpolated low-resolution rows vb, vs (indexed by
// low column, readable 8 floats past the last one the table names).
template <int Period, bool Split, bool Stream>
__attribute__((target("avx2,fma"))) void apply_run_avx2(float* out, const float* h0, const float* vb,
                                                        const float* vs, const PermutePattern& p,
                                                        PrefetchPlan& prefetch) {
  const int period = Period > 0 ? Period : p.period;
  int base = p.base;
  for (int x = p.x_begin; x < p.x_end; x += 8 * period, base += p.advance)
    for (int s = 0; s < period; ++s) {
      const int column = x + 8 * s;
      _mm_prefetch(reinterpret_cast<const char*>(h0 + column + kPrefetchAhead), _MM_HINT_T0);
      prefetch.issue();
      const __m256i lower = _mm256_load_si256(reinterpret_cast<const __m256i*>(p.lower[s]));
      const __m256i upper = _mm256_load_si256(reinterpret_cast<const __m256i*>(p.upper[s]));
      const __m256 w = _mm256_load_ps(p.weight[s]);
      const int at = base + p.offset[s];
      const __m256 b = _mm256_loadu_ps(vb + at), c = _mm256_loadu_ps(vs + at);
      const __m256 bu = Split ? _mm256_loadu_ps(vb + at + 1) : b,
                   cu = Split ? _mm256_loadu_ps(vs + at + 1) : c;
      const __m256 b0 = _mm256_permutevar8x32_ps(b, lower), b1 = _mm256_permutevar8x32_ps(bu, upper);
      const __m256 c0 = _mm256_permutevar8x32_ps(c, lower), c1 = _mm256_permutevar8x32_ps(cu, upper);
      const __m256 bias = _mm256_fmadd_ps(w, _mm256_sub_ps(b1, b0), b0);
      const __m256 scale = _mm256_fmadd_ps(w, _mm256_sub_ps(c1, c0), c0);
      const __m256 h = _mm256_fmadd_ps(_mm256_loadu_ps(h0 + column), scale, bias);
      if (Stream)
        _mm256_stream_ps(out + column, h);
      else
        _mm256_storeu_ps(out + column, h);  // a row whose start is not aligned like the first row's
    }
}

__attribute__((target("avx2,fma"))) void apply_row_fma(float* out, const float* h0, const float* vb,
                                                       const float* vs, const std::vector<int>& x0s,
                                                       const std::vector<int>& x1s,
                                                       const std::vector<float>& wxs, const PermutePattern& p,
                                                       PrefetchPlan& prefetch) {
  const int columns = int(x0s.size());
  const int run_begin = p.period ? p.x_begin : columns, run_end = p.period ? p.x_end : columns;
  for (int x = 0; x < run_begin; ++x)
    out[x] = apply_column_fma(vb, vs, h0[x], x0s[x], x1s[x], wxs[x]);
  prefetch.start();
  using Run =
      void (*)(float*, const float*, const float*, const float*, const PermutePattern&, PrefetchPlan&);
  static constexpr Run kRuns[2][2][2] = {{{apply_run_avx2<0, false, false>, apply_run_avx2<0, false, true>},
                                          {apply_run_avx2<0, true, false>, apply_run_avx2<0, true, true>}},
                                         {{apply_run_avx2<1, false, false>, apply_run_avx2<1, false, true>},
                                          {apply_run_avx2<1, true, false>, apply_run_avx2<1, true, true>}}};
  const bool aligned = (reinterpret_cast<std::uintptr_t>(out + p.x_begin) & 31) == 0;
  if (p.period) kRuns[p.period == 1][p.split][aligned](out, h0, vb, vs, p, prefetch);
  while (prefetch.plane < prefetch.count)  // what a short row left
    prefetch.issue();
  for (int x = run_end; x < columns; ++x)
    out[x] = apply_column_fma(vb, vs, h0[x], x0s[x], x1s[x], wxs[x]);
}

#endif

// Σ weight · bias and Σ weight · scale (scale 1 for the neutral) of low-resolution row `offset`.
void combine_row(const std::vector<Term>& terms, std::size_t offset, int columns, float* bias, float* scale) {
#if defined(PERFUSE_RIG_AVX2)
  if (cpu_has_avx2_fma() && terms.size() <= 64) {
    const float* biases[64];
    const float* scales[64];
    float weights[64];
    for (std::size_t t = 0; t < terms.size(); ++t) {
      biases[t] = terms[t].bias + offset;
      scales[t] = terms[t].scale ? terms[t].scale + offset : nullptr;
      weights[t] = terms[t].weight;
    }
    return combine_row_avx2(bias, scale, biases, scales, weights, int(terms.size()), columns);
  }
#endif
  std::fill(bias, bias + columns, 0.0f);
  std::fill(scale, scale + columns, 0.0f);
  for (const Term& t : terms) {
    const float* b = t.bias + offset;
    for (int i = 0; i < columns; ++i)
      bias[i] += t.weight * b[i];
    if (t.scale) {
      const float* s = t.scale + offset;
      for (int i = 0; i < columns; ++i)
        scale[i] += t.weight * s[i];
    } else {
      for (int i = 0; i < columns; ++i)
        scale[i] += t.weight;
    }
  }
}

// One task's combined low-resolution rows (Σ w g bias, Σ w g scale), the last two kept: consecutive
// output rows read the same pair. `pair` gives the slots of rows y0 and y1, combining those it does not
// hold and calling on_combined(slot) for each it combined (where the SSE path upsamples it).
class LowRowCache {
 public:
  LowRowCache(const std::vector<Term>& terms, int low_w, int pad) : terms_(terms), low_w_(low_w) {
    for (int slot = 0; slot < 2; ++slot)
      bias_[slot].assign(low_w + pad, 0.0f), scale_[slot].assign(low_w + pad, 0.0f);
  }
  template <class OnCombined>
  std::pair<int, int> pair(int y0, int y1, OnCombined&& on_combined) {
    const int a = slot(y0, on_combined), b = slot(y1, on_combined);
    if (a == b && y0 != y1) throw Error(ErrorCode::kInternal, "haemoglobin: row cache");
    return {a, b};
  }
  const float* bias(int slot) const { return bias_[slot].data(); }
  const float* scale(int slot) const { return scale_[slot].data(); }

 private:
  template <class OnCombined>
  int slot(int k, OnCombined& on_combined) {
    for (int slot = 0; slot < 2; ++slot)
      if (cached_[slot] == k) return slot;
    const int slot = cached_[0] == -1 || (cached_[1] != -1 && cached_[0] < cached_[1]) ? 0 : 1;
    combine_row(terms_, std::size_t(k) * low_w_, low_w_, bias_[slot].data(), scale_[slot].data());
    cached_[slot] = k;
    on_combined(slot);
    return slot;
  }
  const std::vector<Term>& terms_;
  int low_w_;
  std::vector<float> bias_[2], scale_[2];
  int cached_[2] = {-1, -1};
};

// A state's term of the factor F = 1 + Σ w_s (G_s − 1) (rig.h "States"): its intensity and gain plane.
struct StateTerm {
  float weight;
  const float* gain;
};

std::string names_of_states(const Rig& rig) {
  std::string names;
  for (const auto& s : rig.states)
    names += (names.empty() ? "" : ", ") + s.name;
  return names.empty() ? "none" : names;
}

std::vector<StateTerm> state_terms_for(const Rig& rig, const Weights& weights) {
  constexpr double kRoundOff = 1e-6;
  std::vector<StateTerm> terms;
  for (const auto& [name, w] : weights.states) {
    const int index = rig.find_state(name);
    if (index < 0) {
      std::vector<std::string> known;
      for (const auto& s : rig.states)
        known.push_back(s.name);
      const std::string guess = nearest_name(name, known);
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("the rig has no state \"{}\"{} (it has: {})", name,
                      guess.empty() ? "" : fmt::format("; did you mean {}?", guess), names_of_states(rig)));
    }
    if (!std::isfinite(w) || w < -kRoundOff || w > 1 + kRoundOff) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("intensity of state \"{}\" is {}, expected 0 … 1", name, w));
    }
    const double clamped = std::clamp(w, 0.0, 1.0);
    if (clamped != 0) terms.push_back({float(clamped), rig.states[index].gain.plane(0)});
  }
  return terms;
}

// H ← H · max(0, up(F)) over `region`: F combined at the stored resolution (it is linear in the gains),
// upsampled by resample_bilinear's rule (the same tables as the evaluation), one output row at a time.
void apply_states(Map& dst, const Rig& rig, const std::vector<StateTerm>& terms, const image::Roi& region,
                  const std::vector<int>& x0s, const std::vector<int>& x1s, const std::vector<float>& wxs,
                  int nthreads) {
  if (terms.empty() || region.width() <= 0 || region.height() <= 0) return;
  const int low_w = rig.low_width(), low_h = rig.low_height(), width = rig.width;
  std::vector<float> factor(std::size_t(low_w) * low_h, 1.0f);
  for (const StateTerm& t : terms)
    for (std::size_t i = 0; i < factor.size(); ++i)
      factor[i] += t.weight * (t.gain[i] - 1.0f);
  const double scale_y = double(low_h) / rig.height;
  const int columns = region.width();
  parallel_chunks(region.height(), 64, nthreads, [&](int row_begin, int row_end) {
    // The last two low rows upsampled horizontally (consecutive output rows share them), so an output
    // row is one vertical blend and a multiply per texel (vectorised).
    std::vector<float> rows[2] = {std::vector<float>(columns), std::vector<float>(columns)};
    int cached[2] = {-1, -1};
    auto row_of = [&](int k) -> const float* {
      for (int slot = 0; slot < 2; ++slot)
        if (cached[slot] == k) return rows[slot].data();
      const int slot = cached[0] == -1 || (cached[1] != -1 && cached[0] < cached[1]) ? 0 : 1;
      const float* lo = factor.data() + std::size_t(k) * low_w;
      float* up = rows[slot].data();
      for (int i = 0; i < columns; ++i)
        up[i] = lo[x0s[i]] + wxs[i] * (lo[x1s[i]] - lo[x0s[i]]);
      cached[slot] = k;
      return up;
    };
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const auto [y0, y1, wy] = vertical_sample(y, scale_y, low_h);
      const float* top = row_of(y0);
      const float* bottom = row_of(y1);
      float* out = dst.plane(0) + std::size_t(y) * width + region.x_begin;
      for (int i = 0; i < columns; ++i) {
        const float f = top[i] + wy * (bottom[i] - top[i]);
        out[i] *= f > 0.0f ? f : 0.0f;
      }
    }
  });
}

// H ← max(0, H) over `region`: additive blending (rig.h "Blending") gives the neutral a negative weight
// once the keys sum past 1, and no texel holds negative blood.
void clamp_at_zero(Map& dst, const image::Roi& region, int width, int nthreads) {
  parallel_chunks(region.height(), 64, nthreads, [&](int row_begin, int row_end) {
    for (int r = row_begin; r < row_end; ++r) {
      float* out = dst.plane(0) + std::size_t(region.y_begin + r) * width + region.x_begin;
      for (int i = 0; i < region.width(); ++i)
        out[i] = out[i] > 0.0f ? out[i] : 0.0f;
    }
  });
}

void check_rig(const Rig& rig) {
  if (rig.h0.empty() || rig.h0.width() != rig.width || rig.h0.height() != rig.height ||
      rig.neutral_bias.width() != rig.low_width() || rig.neutral_bias.height() != rig.low_height()) {
    throw Error(ErrorCode::kInvalidArgument, "haemoglobin: the rig's maps are missing or of the wrong size");
  }
}

#if defined(PERFUSE_RIG_AVX2)
// Eq 4.15 over `region` with the AVX2 kernels: per task, two combined low-resolution rows (Σ w g bias,
// Σ w g scale) cached, each output row interpolated vertically at low resolution, then upsampled
// horizontally and applied in one pass (apply_row_fma).
void evaluate_avx2(Map& dst, const Rig& rig, const std::vector<Term>& terms, const image::Roi& region,
                   const std::vector<int>& x0s, const std::vector<int>& x1s, const std::vector<float>& wxs,
                   int nthreads) {
  const int low_w = rig.low_width(), low_h = rig.low_height(), width = rig.width;
  const double scale_y = double(low_h) / rig.height;
  const int columns = region.width();
  if (columns <= 0 || region.height() <= 0) return;
  const int factor = low_w * rig.downsample_factor == width ? rig.downsample_factor : 0;
  const PermutePattern pattern = permute_pattern(
      x0s, x1s, wxs, factor, dst.plane(0) + std::size_t(region.y_begin) * width + region.x_begin);
  const int low_begin = x0s.front(), low_end = x1s.back() + 1;  // the low columns the region samples
  constexpr int kPad = 9;  // the permute loads read up to 8 floats past the last sampled column
  // The low-resolution rows' cache lines, spread over the output rows that precede their combination.
  std::vector<const char*> planes;
  for (const Term& t : terms) {
    planes.push_back(reinterpret_cast<const char*>(t.bias));
    if (t.scale) planes.push_back(reinterpret_cast<const char*>(t.scale));
  }
  const std::size_t row_bytes = std::size_t(low_w) * sizeof(float);
  const int lines = int((row_bytes + 63) / 64), rows_per_low = std::max(1, rig.downsample_factor);
  const int lines_per_row = (lines + rows_per_low - 1) / rows_per_low;
  parallel_chunks(region.height(), 128, nthreads, [&](int row_begin, int row_end) {
    LowRowCache low_rows(terms, low_w, kPad);
    std::vector<float> vb(low_w + kPad, 0.0f), vs(low_w + kPad, 0.0f);
    std::vector<const char*> ahead_rows(planes.size());
    PrefetchPlan prefetch;
    prefetch.rows = ahead_rows.data();
    // The last low row this task reads.
    const int last_low = vertical_sample(region.y_begin + row_end - 1, scale_y, low_h).y1;
    int group_y0 = -1, group_row = 0;
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const auto [y0, y1, wy] = vertical_sample(y, scale_y, low_h);
      const auto [a, b] = low_rows.pair(y0, y1, [](int) {});
      group_row = y0 == group_y0 ? group_row + 1 : 0;
      group_y0 = y0;
      // A slice of the low row kPlaneLead rows past the next, prefetched into L2 for its combination.
      const int ahead = y1 + kPlaneLead;
      prefetch.count = ahead <= last_low && group_row < rows_per_low ? int(planes.size()) : 0;
      prefetch.line_begin = group_row * lines_per_row;
      prefetch.line_end = std::min(lines, prefetch.line_begin + lines_per_row);
      for (std::size_t i = 0; i < planes.size() && prefetch.count; ++i)
        ahead_rows[i] = planes[i] + std::size_t(ahead) * row_bytes;
      vertical_row_avx2(vb.data(), low_rows.bias(a), low_rows.bias(b), wy, low_begin, low_end);
      vertical_row_avx2(vs.data(), low_rows.scale(a), low_rows.scale(b), wy, low_begin, low_end);
      const float* h0 = rig.h0.plane(0) + std::size_t(y) * width + region.x_begin;
      float* out = dst.plane(0) + std::size_t(y) * width + region.x_begin;
      apply_row_fma(out, h0, vb.data(), vs.data(), x0s, x1s, wxs, pattern, prefetch);
    }
    _mm_sfence();  // streaming stores visible before the task ends
  });
}
#endif

}  // namespace

void haemoglobin(Map& dst, const Rig& rig, const Weights& weights, image::Roi roi, int nthreads) {
  check_rig(rig);
  const std::vector<Term> terms = terms_for(rig, weights);
  const std::vector<StateTerm> state_terms = state_terms_for(rig, weights);
  if (dst.empty()) {
    Map allocated(rig.width, rig.height, {"haemoglobin"});
    allocated.set_color_space(rig.color_space);
    allocated.set_unit(rig.haemoglobin_unit);
    dst = std::move(allocated);
  } else if (dst.width() != rig.width || dst.height() != rig.height || dst.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("haemoglobin: destination is {} x {} x {}, expected {} x {} x 1", dst.width(),
                            dst.height(), dst.channels(), rig.width, rig.height));
  }
  const image::Roi region = dst.resolve(roi);
  const int low_w = rig.low_width(), low_h = rig.low_height(), width = rig.width;

  // Horizontal sampling of the low-resolution rows, the same for every row (resample_bilinear's rule).
  const double scale_x = double(low_w) / width, scale_y = double(low_h) / rig.height;
  const int columns = region.width();
  std::vector<int> x0s(columns), x1s(columns);
  std::vector<float> wxs(columns);
  for (int i = 0; i < columns; ++i) {
    const double sx = std::clamp((region.x_begin + i + 0.5) * scale_x - 0.5, 0.0, double(low_w - 1));
    x0s[i] = static_cast<int>(sx);
    x1s[i] = std::min(x0s[i] + 1, low_w - 1);
    wxs[i] = static_cast<float>(sx - x0s[i]);
  }

#if defined(PERFUSE_RIG_AVX2)
  if (cpu_has_avx2_fma()) {
    evaluate_avx2(dst, rig, terms, region, x0s, x1s, wxs, nthreads);
    if (weights.neutral < 0) clamp_at_zero(dst, region, width, nthreads);
    apply_states(dst, rig, state_terms, region, x0s, x1s, wxs, nthreads);
    return;
  }
#endif
  const HorizontalUpsampling upsampling(x0s, x1s, wxs,
                                        region.x_begin == 0 && columns == width ? width / low_w : 0);
  parallel_chunks(region.height(), 64, nthreads, [&](int row_begin, int row_end) {
    // Two cached low-resolution rows, combined then upsampled horizontally.
    LowRowCache low_rows(terms, low_w, 0);
    std::vector<float> rows_bias[2] = {std::vector<float>(columns), std::vector<float>(columns)};
    std::vector<float> rows_scale[2] = {std::vector<float>(columns), std::vector<float>(columns)};
    const auto upsample = [&](int slot) {
      upsampling.row(low_rows.bias(slot), rows_bias[slot].data());
      upsampling.row(low_rows.scale(slot), rows_scale[slot].data());
    };
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const auto [y0, y1, wy] = vertical_sample(y, scale_y, low_h);
      const auto [a, b] = low_rows.pair(y0, y1, upsample);
      const float* ba = rows_bias[a].data();
      const float* bb = rows_bias[b].data();
      const float* sa = rows_scale[a].data();
      const float* sb = rows_scale[b].data();
      const float* h0 = rig.h0.plane(0) + std::size_t(y) * width + region.x_begin;
      float* out = dst.plane(0) + std::size_t(y) * width + region.x_begin;
      apply_row_sse(out, h0, ba, bb, sa, sb, wy, columns);
    }
#if defined(__SSE__)
    _mm_sfence();  // streaming stores visible before the task ends
#endif
  });
  if (weights.neutral < 0) clamp_at_zero(dst, region, width, nthreads);
  apply_states(dst, rig, state_terms, region, x0s, x1s, wxs, nthreads);
}

Map haemoglobin(const Rig& rig, const Weights& weights, int nthreads) {
  Map dst;
  haemoglobin(dst, rig, weights, {}, nthreads);
  return dst;
}

Rig transferred_rig(const Rig& rig, const Map& new_neutral, int nthreads) {
  if (new_neutral.width() != rig.width || new_neutral.height() != rig.height || new_neutral.channels() != 1) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("new neutral: {} x {} x {}, expected {} x {} x 1 like the rig", new_neutral.width(),
                    new_neutral.height(), new_neutral.channels(), rig.width, rig.height));
  }
  Rig out = rig;
  blend::DiscStatisticsOptions options;
  options.radius = rig.radius;
  Map mu = blend::disc_statistics(new_neutral, options, nthreads).mean;
  const auto global = image::channel_stats(new_neutral, {}, nthreads)[0];
  for (std::size_t i = 0; i < mu.pixel_count(); ++i)
    if (!std::isfinite(mu.data()[i])) mu.data()[i] = float(global.mean);
  out.neutral_bias = image::downsample_box(mu, rig.downsample_factor, nthreads);
  out.neutral_bias.set_channel_name(0, "bias");
  const Map up = image::resample_bilinear(out.neutral_bias, rig.width, rig.height, nthreads);
  out.neutral_haemoglobin = new_neutral;
  out.neutral_haemoglobin.set_channel_name(0, "haemoglobin");
  for (std::size_t i = 0; i < up.pixel_count(); ++i) {
    const float v = new_neutral.data()[i];
    out.h0.data()[i] = std::isfinite(v) ? v - up.data()[i] : 0.0f;
  }
  for (auto& e : out.expressions)
    for (std::size_t i = 0; i < e.bias.pixel_count(); ++i)
      e.bias.data()[i] += out.neutral_bias.data()[i] - rig.neutral_bias.data()[i];
  out.provenance["transferred_to"] = "another neutral";
  return out;
}

}  // namespace perfuse::rig
