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
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "../blend/parallel.h"
#include "perfuse/base/error.h"
#include "perfuse/base/simd.h"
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
constexpr int kPrefetchAhead = 1024;  // floats of H0 prefetched ahead of the loads (docs/blend.md)

// The same in 8 lanes with fused multiply-adds (so the last bit may differ from the SSE kernel's).
__attribute__((target("avx2,fma"))) void apply_row_avx2(float* out, const float* h0, const float* ba,
                                                        const float* bb, const float* sa, const float* sb,
                                                        float wy, int columns) {
  int i = 0;
  for (; i < columns && (reinterpret_cast<std::uintptr_t>(out + i) & 31) != 0; ++i)
    out[i] = apply_one(h0, ba, bb, sa, sb, wy, i);
  const __m256 w = _mm256_set1_ps(wy);
  for (; i + 8 <= columns; i += 8) {
    // H0 is the one input that comes from memory; prefetched 4 KB ahead (into the next row at the end)
    // its loads no longer wait on the hardware prefetcher: 8.3 → 6–7 ms with the neutral alone here.
    _mm_prefetch(reinterpret_cast<const char*>(h0 + i + kPrefetchAhead), _MM_HINT_T0);
    const __m256 a = _mm256_loadu_ps(ba + i), b = _mm256_loadu_ps(bb + i);
    const __m256 c = _mm256_loadu_ps(sa + i), d = _mm256_loadu_ps(sb + i);
    const __m256 bias = _mm256_fmadd_ps(w, _mm256_sub_ps(b, a), a);
    const __m256 scale = _mm256_fmadd_ps(w, _mm256_sub_ps(d, c), c);
    _mm256_stream_ps(out + i, _mm256_fmadd_ps(_mm256_loadu_ps(h0 + i), scale, bias));
  }
  for (; i < columns; ++i)
    out[i] = apply_one(h0, ba, bb, sa, sb, wy, i);
}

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
    for (int t = 0; t < terms; ++t)
      b += weights[t] * biases[t][i], s += scales[t] ? weights[t] * scales[t][i] : weights[t];
    bias[i] = b, scale[i] = s;
  }
}

#endif

void apply_row(float* out, const float* h0, const float* ba, const float* bb, const float* sa,
               const float* sb, float wy, int columns) {
#if defined(PERFUSE_RIG_AVX2)
  if (cpu_has_avx2_fma()) return apply_row_avx2(out, h0, ba, bb, sa, sb, wy, columns);
#endif
  apply_row_sse(out, h0, ba, bb, sa, sb, wy, columns);
}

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

void check_rig(const Rig& rig) {
  if (rig.h0.empty() || rig.h0.width() != rig.width || rig.h0.height() != rig.height ||
      rig.neutral_bias.width() != rig.low_width() || rig.neutral_bias.height() != rig.low_height()) {
    throw Error(ErrorCode::kInvalidArgument, "haemoglobin: the rig's maps are missing or of the wrong size");
  }
}

}  // namespace

void haemoglobin(Map& dst, const Rig& rig, const Weights& weights, image::Roi roi, int nthreads) {
  check_rig(rig);
  const std::vector<Term> terms = terms_for(rig, weights);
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

  const HorizontalUpsampling upsampling(x0s, x1s, wxs,
                                        region.x_begin == 0 && columns == width ? width / low_w : 0);
  blend::detail::parallel_chunks(region.height(), 64, nthreads, [&](int row_begin, int row_end) {
    // Two cached low-resolution rows, combined (Σ w g bias, Σ w g scale) then upsampled horizontally.
    std::vector<float> combined_bias(low_w), combined_scale(low_w);
    std::vector<float> rows_bias[2] = {std::vector<float>(columns), std::vector<float>(columns)};
    std::vector<float> rows_scale[2] = {std::vector<float>(columns), std::vector<float>(columns)};
    int cached[2] = {-1, -1};
    auto low_row = [&](int k) -> int {
      for (int slot = 0; slot < 2; ++slot)
        if (cached[slot] == k) return slot;
      const int slot = cached[0] == -1 || (cached[1] != -1 && cached[0] < cached[1]) ? 0 : 1;
      combine_row(terms, std::size_t(k) * low_w, low_w, combined_bias.data(), combined_scale.data());
      upsampling.row(combined_bias.data(), rows_bias[slot].data());
      upsampling.row(combined_scale.data(), rows_scale[slot].data());
      cached[slot] = k;
      return slot;
    };
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const double sy = std::clamp((y + 0.5) * scale_y - 0.5, 0.0, double(low_h - 1));
      const int y0 = static_cast<int>(sy), y1 = std::min(y0 + 1, low_h - 1);
      const float wy = static_cast<float>(sy - y0);
      const int a = low_row(y0), b = low_row(y1);
      if (a == b && y0 != y1) throw Error(ErrorCode::kInternal, "haemoglobin: row cache");
      const float* ba = rows_bias[a].data();
      const float* bb = rows_bias[b].data();
      const float* sa = rows_scale[a].data();
      const float* sb = rows_scale[b].data();
      const float* h0 = rig.h0.plane(0) + std::size_t(y) * width + region.x_begin;
      float* out = dst.plane(0) + std::size_t(y) * width + region.x_begin;
      apply_row(out, h0, ba, bb, sa, sb, wy, columns);
    }
#if defined(__SSE__)
    _mm_sfence();  // streaming stores visible before the task ends
#endif
  });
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
