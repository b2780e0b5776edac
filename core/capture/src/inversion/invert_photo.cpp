// invert_photo.cpp — per-pixel melanin, haemoglobin, shading and confidence (docs/science.md §3); the
// contract is in perfuse/capture/skin_inversion.h.
#include <fmt/format.h>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define PERFUSE_INVERT_AVX2 1  // an AVX2 + FMA pass over clean grid cells, chosen at run time
#endif

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "fold_resolution.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/simd.h"
#include "perfuse/capture/skin_inversion.h"

namespace perfuse::capture {

namespace {

// What the vectorised pass reads and writes for one row.
struct RowPlanes {
  const float *r, *g, *b, *skin;
  float *melanin, *haemoglobin, *shading, *confidence, *flags, *solutions;
};

// The vectorised pass's constants: the normalisation folded into grid coordinates, fx = (x − x0) · sx.
struct GridPass {
  SkinInverse::GridView grid;
  bool cotton = false;
  float centre[3] = {}, ax[3] = {}, ay[3] = {};  // spherical: fx = (u · ax) + cx with ax scaled by sx
  float cx = 0, cy = 0;                          // cotton: fx = (g / r) · ax[0] + cx
  float dark = 0, saturated = 0;
};

GridPass grid_pass(const SkinInverse& inverse, float dark, float saturated) {
  GridPass pass;
  pass.grid = inverse.grid_view();
  const NormalisedSkinTable& table = inverse.table();
  pass.cotton = table.normalisation() == Normalisation::kCotton;
  const auto& g = pass.grid;
  for (int c = 0; c < 3; ++c) {
    pass.centre[c] = static_cast<float>(table.centre()[c]);
    pass.ax[c] = static_cast<float>(table.axis_x()[c] * g.scale_x);
    pass.ay[c] = static_cast<float>(table.axis_y()[c] * g.scale_y);
  }
  if (pass.cotton) pass.ax[0] = static_cast<float>(g.scale_x), pass.ay[0] = static_cast<float>(g.scale_y);
  pass.cx = static_cast<float>(-g.x0 * g.scale_x), pass.cy = static_cast<float>(-g.y0 * g.scale_y);
  pass.dark = dark, pass.saturated = saturated;
  return pass;
}

#if defined(PERFUSE_INVERT_AVX2)
// One channel of four grid nodes per lane, blended bilinearly: node (i, j) starts at float 4 (j G + i)
// (n00), its right neighbour 4 floats on, the node above at n01 = n00 + 4 G.
__attribute__((target("avx2,fma"))) inline __m256 bilinear_avx2(const float* base, __m256i n00, __m256i n01,
                                                                __m256 s, __m256 t) {
  const __m256 v00 = _mm256_i32gather_ps(base, n00, 4), v10 = _mm256_i32gather_ps(base + 4, n00, 4);
  const __m256 v01 = _mm256_i32gather_ps(base, n01, 4), v11 = _mm256_i32gather_ps(base + 4, n01, 4);
  const __m256 bottom = _mm256_fmadd_ps(s, _mm256_sub_ps(v10, v00), v00);
  const __m256 top = _mm256_fmadd_ps(s, _mm256_sub_ps(v11, v01), v01);
  return _mm256_fmadd_ps(t, _mm256_sub_ps(top, bottom), bottom);
}

// The normalisation folded into grid coordinates (GridPass), broadcast to the 8 lanes.
struct NormalisationLanes {
  __m256 ax0, ax1, ax2, ay0, ay1, ay2, c0, c1, c2, cx, cy;
};

__attribute__((target("avx2,fma"))) inline NormalisationLanes normalisation_lanes(const GridPass& pass) {
  return {_mm256_set1_ps(pass.ax[0]),     _mm256_set1_ps(pass.ax[1]),     _mm256_set1_ps(pass.ax[2]),
          _mm256_set1_ps(pass.ay[0]),     _mm256_set1_ps(pass.ay[1]),     _mm256_set1_ps(pass.ay[2]),
          _mm256_set1_ps(pass.centre[0]), _mm256_set1_ps(pass.centre[1]), _mm256_set1_ps(pass.centre[2]),
          _mm256_set1_ps(pass.cx),        _mm256_set1_ps(pass.cy)};
}

// The grid coordinates (fx, fy) of 8 pixels R, Gr, B (length: |rgb| per lane); clears in `ok` the lanes
// that cannot be normalised (cotton: r <= 0; spherical: facing away from the table's centre).
__attribute__((target("avx2,fma"), always_inline)) inline void grid_coordinates_avx2(
    const NormalisationLanes& n, bool cotton, __m256 R, __m256 Gr, __m256 B, __m256 length, __m256& ok,
    __m256& fx, __m256& fy) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  if (cotton) {
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(R, zero, _CMP_GT_OQ));
    const __m256 inv = _mm256_div_ps(one, R);
    fx = _mm256_fmadd_ps(_mm256_mul_ps(Gr, inv), n.ax0, n.cx);
    fy = _mm256_fmadd_ps(_mm256_mul_ps(B, inv), n.ay0, n.cy);
  } else {
    const __m256 facing = _mm256_fmadd_ps(R, n.c0, _mm256_fmadd_ps(Gr, n.c1, _mm256_mul_ps(B, n.c2)));
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(facing, zero, _CMP_GT_OQ));
    const __m256 inv = _mm256_div_ps(one, length);
    fx = _mm256_fmadd_ps(_mm256_fmadd_ps(R, n.ax0, _mm256_fmadd_ps(Gr, n.ax1, _mm256_mul_ps(B, n.ax2))), inv,
                         n.cx);
    fy = _mm256_fmadd_ps(_mm256_fmadd_ps(R, n.ay0, _mm256_fmadd_ps(Gr, n.ay1, _mm256_mul_ps(B, n.ay2))), inv,
                         n.cy);
  }
}

// Pixels [begin, end) of one row, 8 at a time: every pixel whose colour falls in a grid cell the grid
// blends (valid, unmasked, normalisable, inside the grid) gets its answer here, in single precision; the
// lanes that need more (masked, invalid, exact cells) are returned in `rest` for the scalar path, whose
// answer overwrites what this pass stored there. Returns the first pixel not handled (the row's tail).
__attribute__((target("avx2,fma"))) std::size_t invert_clean_avx2(const GridPass& pass, const RowPlanes& p,
                                                                  std::size_t begin, std::size_t end,
                                                                  std::vector<std::size_t>& rest,
                                                                  std::int64_t* dark_count,
                                                                  std::int64_t* saturated_count) {
  const int G = pass.grid.resolution;
  const float* nodes = pass.grid.nodes;
  const int* cells = reinterpret_cast<const int*>(pass.grid.blend_cells);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 limit = _mm256_set1_ps(static_cast<float>(G - 1));
  const __m256 half = _mm256_set1_ps(0.5f), inf = _mm256_set1_ps(INFINITY);
  const __m256 dark = _mm256_set1_ps(pass.dark), saturated = _mm256_set1_ps(pass.saturated);
  const NormalisationLanes normalisation = normalisation_lanes(pass);
  const __m256 dark_flag = _mm256_set1_ps(kFlagDark), saturated_flag = _mm256_set1_ps(kFlagSaturated);
  const __m256i row_stride = _mm256_set1_epi32(G), cell_stride = _mm256_set1_epi32(G - 1);
  const __m256i byte = _mm256_set1_epi32(0xff);
  std::int64_t darks = 0, saturateds = 0;
  std::size_t i = begin;
  for (; i + 8 <= end; i += 8) {
    const __m256 R = _mm256_loadu_ps(p.r + i), Gr = _mm256_loadu_ps(p.g + i), B = _mm256_loadu_ps(p.b + i);
    // Valid: every channel >= 0 and the sum finite (NaN fails the ordered compares).
    __m256 ok =
        _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(R, zero, _CMP_GE_OQ), _mm256_cmp_ps(Gr, zero, _CMP_GE_OQ)),
                      _mm256_cmp_ps(B, zero, _CMP_GE_OQ));
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(_mm256_add_ps(_mm256_add_ps(R, Gr), B), inf, _CMP_LT_OQ));
    if (p.skin) ok = _mm256_and_ps(ok, _mm256_cmp_ps(_mm256_loadu_ps(p.skin + i), half, _CMP_GT_OQ));
    const __m256 length = _mm256_sqrt_ps(_mm256_fmadd_ps(R, R, _mm256_fmadd_ps(Gr, Gr, _mm256_mul_ps(B, B))));
    __m256 fx, fy;
    grid_coordinates_avx2(normalisation, pass.cotton, R, Gr, B, length, ok, fx, fy);
    ok = _mm256_and_ps(
        ok, _mm256_and_ps(_mm256_cmp_ps(fx, zero, _CMP_GE_OQ), _mm256_cmp_ps(fy, zero, _CMP_GE_OQ)));
    ok = _mm256_and_ps(
        ok, _mm256_and_ps(_mm256_cmp_ps(fx, limit, _CMP_LT_OQ), _mm256_cmp_ps(fy, limit, _CMP_LT_OQ)));
    // Lanes already out read cell 0 (a valid address); their answers are replaced by the scalar path's.
    const __m256i okm = _mm256_castps_si256(ok);
    const __m256i ci = _mm256_and_si256(_mm256_cvttps_epi32(fx), okm);
    const __m256i cj = _mm256_and_si256(_mm256_cvttps_epi32(fy), okm);
    const __m256i cell = _mm256_add_epi32(_mm256_mullo_epi32(cj, cell_stride), ci);
    const __m256i blend = _mm256_and_si256(_mm256_i32gather_epi32(cells, cell, 1), byte);
    const __m256i clean = _mm256_and_si256(okm, _mm256_cmpgt_epi32(blend, _mm256_setzero_si256()));
    const int clean_bits = _mm256_movemask_ps(_mm256_castsi256_ps(clean));
    if (clean_bits != 0xff) {
      for (int lane = 0; lane < 8; ++lane)
        if (!(clean_bits >> lane & 1)) rest.push_back(i + lane);
    }
    if (clean_bits == 0) continue;
    const __m256 s = _mm256_sub_ps(fx, _mm256_cvtepi32_ps(ci)), t = _mm256_sub_ps(fy, _mm256_cvtepi32_ps(cj));
    const __m256i n00 = _mm256_slli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(cj, row_stride), ci), 2);
    const __m256i n01 = _mm256_add_epi32(n00, _mm256_slli_epi32(row_stride, 2));
    const __m256 m = bilinear_avx2(nodes, n00, n01, s, t), h = bilinear_avx2(nodes + 1, n00, n01, s, t);
    const __m256 k = bilinear_avx2(nodes + 2, n00, n01, s, t);
    const __m256 graded = bilinear_avx2(nodes + 3, n00, n01, s, t);
    const __m256 brightest = _mm256_max_ps(_mm256_max_ps(R, Gr), B);
    const __m256 is_dark = _mm256_cmp_ps(brightest, dark, _CMP_LT_OQ);
    const __m256 is_saturated = _mm256_cmp_ps(brightest, saturated, _CMP_GE_OQ);
    const __m256 flags =
        _mm256_or_ps(_mm256_and_ps(is_dark, dark_flag), _mm256_and_ps(is_saturated, saturated_flag));
    _mm256_storeu_ps(p.melanin + i, m);
    _mm256_storeu_ps(p.haemoglobin + i, h);
    _mm256_storeu_ps(p.shading + i, _mm256_div_ps(length, k));
    _mm256_storeu_ps(p.flags + i, flags);
    _mm256_storeu_ps(p.solutions + i, one);
    _mm256_storeu_ps(p.confidence + i, _mm256_andnot_ps(_mm256_or_ps(is_dark, is_saturated), graded));
    darks += __builtin_popcount(_mm256_movemask_ps(is_dark) & clean_bits);
    saturateds += __builtin_popcount(_mm256_movemask_ps(is_saturated) & clean_bits);
  }
  *dark_count += darks, *saturated_count += saturateds;
  return i;
}
#endif

bool integer_pixels(const image::Map& photo) {
  const auto& types = photo.file_pixel_types();
  if (types.empty()) return false;
  return std::all_of(types.begin(), types.end(), [](image::PixelType t) {
    return t == image::PixelType::kUInt8 || t == image::PixelType::kUInt16;
  });
}

// The photo's camera R, G, B channels (by name, else the first three); fails below three channels.
std::array<int, 3> photo_channels(const image::Map& photo, std::string_view photo_source) {
  if (photo.channels() < 3) {
    throw Error(ErrorCode::kChannelNotFound, fmt::format("{}: {} channel(s); inversion needs camera R, G, B",
                                                         photo_source, photo.channels()));
  }
  std::array<int, 3> channel = {photo.find_channel("R"), photo.find_channel("G"), photo.find_channel("B")};
  if (channel[0] < 0 || channel[1] < 0 || channel[2] < 0) channel = {0, 1, 2};
  return channel;
}

// The mask and the known shading must be the photo's size with a channel; the dark level >= 0.
void check_inversion_inputs(const image::Map& photo, const image::Map* mask, const InversionOptions& options,
                            std::string_view photo_source, std::string_view mask_source) {
  const int W = photo.width(), H = photo.height();
  if (mask) {
    if (mask->width() != W || mask->height() != H) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: {} x {} pixels but the photo {} is {} x {}", mask_source, mask->width(),
                              mask->height(), photo_source, W, H));
    }
    if (mask->channels() < 1)
      throw Error(ErrorCode::kChannelNotFound, fmt::format("{}: no channel", mask_source));
  }
  if (options.shading) {
    const image::Map& d = *options.shading;
    if (d.width() != W || d.height() != H || d.channels() < 1) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("{}: {} x {} pixels, {} channel(s), but the photo {} is {} x {}: the shading "
                      "must be one channel of the photo's size",
                      options.shading_source, d.width(), d.height(), d.channels(), photo_source, W, H));
    }
  }
  if (!(options.dark_level >= 0)) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--dark must be >= 0, got {}", options.dark_level));
  }
}

// The four output maps at W x H (reallocated only when their size or channels differ: a sequence reuses
// them), their metadata cleared, colour space Raw and their units; the counts zeroed. Every pixel of
// every plane is written by the pass that computes it.
void prepare_inversion_maps(InversionMaps& out, int W, int H) {
  const auto fresh = [&](image::Map& map, std::vector<std::string> names) {
    if (map.width() != W || map.height() != H || map.channel_names() != names)
      map = image::Map::uninitialised(W, H, names);
    map.metadata().clear();
  };
  fresh(out.melanin, {"melanin"});
  fresh(out.haemoglobin, {"haemoglobin"});
  fresh(out.shading, {"shading"});
  fresh(out.confidence, {"confidence", "flags", "solutions"});
  out.counts = {};
  for (image::Map* map : {&out.melanin, &out.haemoglobin, &out.shading, &out.confidence})
    map->set_color_space("Raw");
  out.melanin.set_unit("melanin volume fraction");
  out.haemoglobin.set_unit("blood volume fraction");
  out.shading.set_unit("d = |o| / |k(m, h)| (photo units over the LUT's)");
  out.confidence.set_unit(
      "confidence 0..1; flags: 1 fold, 2 out of gamut, 4 dark, 8 saturated, 16 masked, "
      "32 invalid, 64 fold chosen by continuity, 128 fold chosen by shading");
}

// The per-pixel path for one chunk of rows: every pixel the vectorised pass leaves, and every pixel
// where there is none. The grid's blend where the grid has one, else the nearest clean cell, else the
// exact solve; the chunk's counts in `counts`. Holds its own copies of the plane pointers: through the
// chunk lambda's reference captures the compiler would reload them after every store.
class ScalarInversion {
 public:
  ScalarInversion(const RowPlanes& planes, const SkinInverse& inverse, float dark, float saturated)
      : p_(planes),
        inverse_(inverse),
        table_(inverse.table()),
        workspace_(inverse.workspace()),
        dark_(dark),
        saturated_(saturated) {}

  void operator()(std::size_t p) {
    std::uint8_t flags = 0;
    const float R = p_.r[p], G = p_.g[p], B = p_.b[p];
    if (p_.skin && !(p_.skin[p] > 0.5f)) {
      flags = kFlagMasked;
    } else if (!(R >= 0 && G >= 0 && B >= 0) || !std::isfinite(R + G + B)) {
      flags = kFlagInvalid;
    }
    double x = 0, yy = 0;
    if (flags == 0 && !table_.normalise(R, G, B, &x, &yy)) flags = kFlagInvalid;
    if (flags != 0) {
      const float nan = std::numeric_limits<float>::quiet_NaN();
      p_.melanin[p] = p_.haemoglobin[p] = p_.shading[p] = nan;
      p_.confidence[p] = 0, p_.flags[p] = flags, p_.solutions[p] = 0;
      if (flags == kFlagMasked)
        ++counts.masked;
      else
        ++counts.invalid;
      return;
    }
    if (std::max({R, G, B}) < dark_) flags |= kFlagDark;
    if (R >= saturated_ || G >= saturated_ || B >= saturated_) flags |= kFlagSaturated;
    float m, h, k, graded = 1;
    int solutions = 1;
    const auto& axes = table_.axes();
    if (inverse_.grid_values(x, yy, &m, &h, &k, &graded)) {
      // the grid's blend, graded confidence included
    } else if (inverse_.clean_cell_nearest(x, yy, &m, &h, &k)) {
      graded = static_cast<float>(
          inverse_.conditioning_confidence(axes.melanin.position(m), axes.haemoglobin.position(h)));
    } else {
      const InverseSample s = inverse_.solve(x, yy, *workspace_);
      m = static_cast<float>(axes.melanin.value_at(s.melanin_index));
      h = static_cast<float>(axes.haemoglobin.value_at(s.haemoglobin_index));
      k = static_cast<float>(table_.rgb_length(s.melanin_index, s.haemoglobin_index));
      graded = static_cast<float>(inverse_.conditioning_confidence(s.melanin_index, s.haemoglobin_index));
      flags |= s.flags;
      solutions = s.solutions;
      ++counts.exact;
    }
    p_.melanin[p] = m, p_.haemoglobin[p] = h;
    p_.shading[p] = std::sqrt(R * R + G * G + B * B) / k;
    p_.flags[p] = flags, p_.solutions[p] = static_cast<float>(solutions);
    p_.confidence[p] = (flags & (kFlagOutOfGamut | kFlagDark | kFlagSaturated)) ? 0.0f
                       : (flags & kFlagFold) ? graded / std::max(2, solutions)
                                             : graded;
    counts.dark += (flags & kFlagDark) != 0;
    counts.saturated += (flags & kFlagSaturated) != 0;
    counts.fold += (flags & kFlagFold) != 0;
    counts.out_of_gamut += (flags & kFlagOutOfGamut) != 0;
  }

  InversionCounts counts;

 private:
  const RowPlanes p_;
  const SkinInverse& inverse_;
  const NormalisedSkinTable& table_;
  const std::unique_ptr<SkinInverse::Workspace> workspace_;
  const float dark_, saturated_;
};

// The chunks' counts, summed as they finish.
struct SharedCounts {
  std::atomic<std::int64_t> masked{0}, invalid{0}, dark{0}, saturated{0}, fold{0}, out_of_gamut{0}, exact{0};

  void add(const InversionCounts& local) {
    masked += local.masked, invalid += local.invalid, dark += local.dark;
    saturated += local.saturated, fold += local.fold, out_of_gamut += local.out_of_gamut;
    exact += local.exact;
  }
  void store(InversionCounts& counts) const {
    counts.masked = masked, counts.invalid = invalid, counts.dark = dark;
    counts.saturated = saturated, counts.fold = fold, counts.out_of_gamut = out_of_gamut;
    counts.exact = exact;
  }
};

}  // namespace

InversionMaps invert_photo(const image::Map& photo, const SkinInverse& inverse, const image::Map* mask,
                           const InversionOptions& options, std::string_view photo_source,
                           std::string_view mask_source) {
  InversionMaps out;
  invert_photo(out, photo, inverse, mask, options, photo_source, mask_source);
  return out;
}

// Checks, outputs prepared, then rows in chunks: the vectorised pass over each row's clean grid cells
// and the per-pixel path for the rest; then the folds resolved where asked.
void invert_photo(InversionMaps& out, const image::Map& photo, const SkinInverse& inverse,
                  const image::Map* mask, const InversionOptions& options, std::string_view photo_source,
                  std::string_view mask_source) {
  const std::array<int, 3> channel = photo_channels(photo, photo_source);
  check_inversion_inputs(photo, mask, options, photo_source, mask_source);
  const int W = photo.width(), H = photo.height();
  const double saturation = options.saturation_level
                                ? *options.saturation_level
                                : (integer_pixels(photo) ? 0.998 : std::numeric_limits<double>::infinity());
  prepare_inversion_maps(out, W, H);

  const RowPlanes planes{photo.plane(channel[0]), photo.plane(channel[1]),
                         photo.plane(channel[2]), mask ? mask->plane(0) : nullptr,
                         out.melanin.plane(0),    out.haemoglobin.plane(0),
                         out.shading.plane(0),    out.confidence.plane(0),
                         out.confidence.plane(1), out.confidence.plane(2)};
  const float dark = static_cast<float>(options.dark_level);
  const float saturated = static_cast<float>(std::min(saturation, 3.0e38));
  [[maybe_unused]] const GridPass pass = grid_pass(inverse, dark, saturated);
  [[maybe_unused]] const bool vectorised = pass.grid.nodes != nullptr && cpu_has_avx2_fma();
  SharedCounts totals;
  parallel_chunks(H, 8, options.nthreads, [&](int begin, int end) {
    ScalarInversion scalar_pixel(planes, inverse, dark, saturated);
#if defined(PERFUSE_INVERT_AVX2)
    const RowPlanes row_planes = planes;
    std::vector<std::size_t> rest;
#endif
    for (int y = begin; y < end; ++y) {
      std::size_t p = std::size_t(y) * W;
      const std::size_t row_end = p + W;
#if defined(PERFUSE_INVERT_AVX2)
      if (vectorised) {
        rest.clear();
        p = invert_clean_avx2(pass, row_planes, p, row_end, rest, &scalar_pixel.counts.dark,
                              &scalar_pixel.counts.saturated);
        for (const std::size_t q : rest)
          scalar_pixel(q);
      }
#endif
      for (; p < row_end; ++p)
        scalar_pixel(p);
      if (options.progress) options.progress->advance();
    }
    totals.add(scalar_pixel.counts);
  });
  out.counts.pixels = std::int64_t(W) * H;
  totals.store(out.counts);
  if (out.counts.fold > 0 && (options.resolve_folds || options.shading))
    resolve_folds(out, photo, channel, inverse, options);
  else
    out.counts.fold_unresolved = out.counts.fold;
}

}  // namespace perfuse::capture
