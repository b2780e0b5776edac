#include "perfuse/blend/disc_statistics.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "parallel.h"
#include "perfuse/base/error.h"

namespace perfuse::blend {

namespace {

using image::Map;
using image::Roi;

constexpr int kTileWidth = 512;
constexpr int kTileHeight = 64;
constexpr int kLargeTileRadius = 64;  // from this radius on, tiles of 2 kTileWidth × 2 kTileHeight
constexpr int kFloatRadius = 8;       // from this radius on, float running sums (see tile_statistics)

// acc[i] = Σ_p (base[plus_p + i] − base[minus_p + i]): the disc's sum as signed pairs of lookups into
// the running-sum planes (see tile_statistics). The hot loop: for groups of kPairGroup pairs (few
// enough that their cache lines stay in L1), blocks of 4 vectors of outputs stay in registers across
// the group (GCC vector extensions: AVX2 where the CPU has it, two SSE halves elsewhere).
constexpr int kPairGroup = 16;
template <class T>
__attribute__((always_inline)) inline void accumulate_pairs_generic(T* acc, const T* base,
                                                                    const std::ptrdiff_t* plus,
                                                                    const std::ptrdiff_t* minus, int pairs,
                                                                    int width) {
  typedef T Vector __attribute__((vector_size(32)));
  constexpr int kLanes = sizeof(Vector) / sizeof(T);
  constexpr int kVectors = 8;
  constexpr int kBlock = kVectors * kLanes;
  const int blocked = width / kBlock * kBlock;
  for (int group = 0; group < pairs; group += kPairGroup) {
    const int group_end = std::min(group + kPairGroup, pairs);
    for (int i = 0; i < blocked; i += kBlock) {
      Vector a[kVectors];
      for (int v = 0; v < kVectors; ++v) {
        if (group == 0) {
          a[v] = Vector{};
        } else {
          std::memcpy(&a[v], acc + i + v * kLanes, sizeof(Vector));
        }
      }
      for (int p = group; p < group_end; ++p) {
        const T* hi = base + plus[p] + i;
        const T* lo = base + minus[p] + i;
        for (int v = 0; v < kVectors; ++v) {
          Vector x, y;
          std::memcpy(&x, hi + v * kLanes, sizeof(Vector));
          std::memcpy(&y, lo + v * kLanes, sizeof(Vector));
          a[v] += x - y;
        }
      }
      for (int v = 0; v < kVectors; ++v)
        std::memcpy(acc + i + v * kLanes, &a[v], sizeof(Vector));
    }
  }
  for (int i = blocked; i < width; ++i) {
    T sum = 0;
    for (int p = 0; p < pairs; ++p)
      sum += base[plus[p] + i] - base[minus[p] + i];
    acc[i] = sum;
  }
}
__attribute__((target_clones("avx2", "default"))) void accumulate_pairs(float* acc, const float* base,
                                                                        const std::ptrdiff_t* plus,
                                                                        const std::ptrdiff_t* minus,
                                                                        int pairs, int width) {
  accumulate_pairs_generic(acc, base, plus, minus, pairs, width);
}
__attribute__((target_clones("avx2", "default"))) void accumulate_pairs(double* acc, const double* base,
                                                                        const std::ptrdiff_t* plus,
                                                                        const std::ptrdiff_t* minus,
                                                                        int pairs, int width) {
  accumulate_pairs_generic(acc, base, plus, minus, pairs, width);
}

// The largest s with the square [−s, s]² inside the disc (2 s² <= r²).
int inner_square(int radius) {
  int s = static_cast<int>(radius / std::sqrt(2.0)) + 1;
  while (s > 0 && 2 * std::int64_t(s) * s > std::int64_t(radius) * radius)
    --s;
  return s;
}

// The disc as signed pairs of lookups, offsets for the output pixel (0, 0) of a tile whose running-sum
// planes have `rows` source rows and `stride`: the inner square [−s, s]² from the summed-area plane G
// (2 pairs), the rows s < |dy| <= r as chords of the row plane P, and the columns s < |dx| <= r, over
// |dy| <= min(s, h(dx)), as segments of the column plane C. 2 + 4 (r − s) pairs instead of 2r + 1
// chords: about 0.59 of the lookups.
void disc_pairs(int radius, const std::vector<int>& half, int rows, std::ptrdiff_t stride,
                std::vector<std::ptrdiff_t>& plus, std::vector<std::ptrdiff_t>& minus) {
  const int r = radius, s = inner_square(radius);
  const std::ptrdiff_t c_plane = std::ptrdiff_t(rows) * stride,
                       g_plane = std::ptrdiff_t(2 * rows + 1) * stride;
  plus.clear();
  minus.clear();
  auto pair = [&](std::ptrdiff_t a, std::ptrdiff_t b) {
    plus.push_back(a);
    minus.push_back(b);
  };
  pair(g_plane + (r + s + 1) * stride + r + s + 1, g_plane + (r + s + 1) * stride + r - s);
  pair(g_plane + (r - s) * stride + r - s, g_plane + (r - s) * stride + r + s + 1);
  for (int d = s + 1; d <= r; ++d) {
    const int h = half[d], t = std::min(s, half[d]);
    for (int dy : {-d, d})  // a chord of row dy
      pair((r + dy) * stride + r + h + 1, (r + dy) * stride + r - h);
    for (int dx : {-d, d})  // a segment of column dx
      pair(c_plane + (r + t + 1) * stride + r + dx, c_plane + (r - t) * stride + r + dx);
  }
}

struct ChannelPlan {
  const float* values = nullptr;
  const float* mask = nullptr;
  bool any_excluded = false;
};

bool is_valid(const ChannelPlan& plan, std::size_t index) {
  const float v = plan.values[index];
  if (!std::isfinite(v)) return false;
  if (plan.mask) {
    const float m = plan.mask[index];
    if (!(m > 0.0f) || !std::isfinite(m)) return false;
  }
  return true;
}

// Fills the planes C and G of one quantity from its plane P (see tile_statistics). C comes from the
// values as differences of P (the values were added to P as they are, so this is exact to P's own
// rounding), G from P.
template <class T>
__attribute__((always_inline)) inline void column_and_area_planes_generic(T* base, int rows,
                                                                          std::ptrdiff_t stride,
                                                                          int value_columns) {
  T* c = base + std::size_t(rows) * stride;
  T* g = base + std::size_t(2 * rows + 1) * stride;
  std::fill(c, c + stride, T(0));
  std::fill(g, g + stride, T(0));
  for (int k = 0; k < rows; ++k) {
    const T* p = base + std::size_t(k) * stride;
    const T* c_above = c + std::size_t(k) * stride;
    T* c_row = c + std::size_t(k + 1) * stride;
    const T* g_above = g + std::size_t(k) * stride;
    T* g_row = g + std::size_t(k + 1) * stride;
    for (int j = 0; j < value_columns; ++j)
      c_row[j] = c_above[j] + (p[j + 1] - p[j]);
    c_row[value_columns] = T(0);
    for (int j = 0; j < stride; ++j)
      g_row[j] = g_above[j] + p[j];
  }
}
__attribute__((target_clones("avx2", "default"))) void column_and_area_planes(float* base, int rows,
                                                                              std::ptrdiff_t stride,
                                                                              int value_columns) {
  column_and_area_planes_generic(base, rows, stride, value_columns);
}
__attribute__((target_clones("avx2", "default"))) void column_and_area_planes(double* base, int rows,
                                                                              std::ptrdiff_t stride,
                                                                              int value_columns) {
  column_and_area_planes_generic(base, rows, stride, value_columns);
}

// The planes P of the value and of its centred square for `rows` source rows (first source row y_first,
// mirrored), every value valid. Four rows at a time, each running sum in a register: eight independent
// addition chains instead of one chain through memory per row.
template <class T>
void row_running_sums(const float* values, const int* columns, int y_first, int rows, int source_columns,
                      int width, int height, T offset, T square_offset, T* sums, T* squares,
                      std::ptrdiff_t stride) {
  constexpr int kRows = 4;
  bool contiguous = true;  // an interior tile: the mirror maps its columns onto one run of the row
  for (int j = 1; j < source_columns && contiguous; ++j)
    contiguous = columns[j] == columns[0] + j;
  int k = 0;
  for (; k + kRows <= rows; k += kRows) {
    const float* row[kRows];
    T *s[kRows], *q[kRows];
    T run_s[kRows], run_q[kRows];
    for (int r = 0; r < kRows; ++r) {
      row[r] = values + std::size_t(mirror_index(y_first + k + r, height)) * width;
      s[r] = sums + std::ptrdiff_t(k + r) * stride;
      q[r] = squares + std::ptrdiff_t(k + r) * stride;
      s[r][0] = q[r][0] = run_s[r] = run_q[r] = T(0);
    }
    // column(j): the source column of running-sum column j (a direct index where contiguous).
    const auto sweep = [&](auto column) {
      for (int j = 0; j < source_columns; ++j)
        for (int r = 0; r < kRows; ++r) {
          const T v = T(row[r][column(j)]) - offset;
          run_s[r] += v;
          run_q[r] += v * v - square_offset;
          s[r][j + 1] = run_s[r];
          q[r][j + 1] = run_q[r];
        }
    };
    if (contiguous)
      sweep([first = columns[0]](int j) { return first + j; });
    else
      sweep([columns](int j) { return columns[j]; });
  }
  for (; k < rows; ++k) {
    const float* row = values + std::size_t(mirror_index(y_first + k, height)) * width;
    T* s = sums + std::ptrdiff_t(k) * stride;
    T* q = squares + std::ptrdiff_t(k) * stride;
    T run_s = 0, run_q = 0;
    s[0] = q[0] = T(0);
    for (int j = 0; j < source_columns; ++j) {
      const T v = T(row[columns[j]]) - offset;
      run_s += v;
      run_q += v * v - square_offset;
      s[j + 1] = run_s;
      q[j + 1] = run_q;
    }
  }
}

// The centring offsets of one tile: the mean of the valid values its discs touch (source rows from
// y_first, mirrored; `columns` the source column of each of its source_columns), and the mean of their
// squared deviations from it, sampled every 4th row and column. Running sums of (v − offset) and of
// ((v − offset)² − square_offset) then stay small and float keeps its digits.
template <class T>
struct CentringOffsets {
  T offset, square_offset;
};

template <class T>
CentringOffsets<T> centring_offsets(const ChannelPlan& plan, const int* columns, int y_first, int rows,
                                    int source_columns, int width, int height) {
  double offset_sum = 0;
  std::int64_t offset_count = 0;
  std::vector<float> sample;
  for (int k = 0; k < rows; k += 4) {
    const std::size_t row_start = std::size_t(mirror_index(y_first + k, height)) * width;
    for (int j = 0; j < source_columns; j += 4) {
      const std::size_t index = row_start + columns[j];
      if (!plan.any_excluded || is_valid(plan, index)) {
        offset_sum += plan.values[index];
        sample.push_back(plan.values[index]);
        ++offset_count;
      }
    }
  }
  const T offset = offset_count > 0 ? T(offset_sum / offset_count) : T(0);
  double square_sum = 0;
  for (float v : sample)
    square_sum += (double(v) - double(offset)) * (double(v) - double(offset));
  return {offset, offset_count > 0 ? T(square_sum / offset_count) : T(0)};
}

// row_running_sums where some values are excluded: the planes P of the value, its centred square and
// the valid count (`counts`), an excluded value adding 0 to each.
template <class T>
void masked_row_running_sums(const ChannelPlan& plan, const int* columns, int y_first, int rows,
                             int source_columns, int width, int height, T offset, T square_offset, T* sums,
                             T* squares, T* counts, std::ptrdiff_t stride) {
  for (int k = 0; k < rows; ++k) {
    const std::size_t row_start = std::size_t(mirror_index(y_first + k, height)) * width;
    T* s = sums + k * stride;
    T* q = squares + k * stride;
    T* n = counts + k * stride;
    s[0] = q[0] = n[0] = T(0);
    T run_s = 0, run_q = 0, run_n = 0;
    for (int j = 0; j < source_columns; ++j) {
      const std::size_t index = row_start + columns[j];
      const bool valid = is_valid(plan, index);
      const T v = valid ? T(plan.values[index]) - offset : T(0);
      run_s += v;
      run_q += valid ? v * v - square_offset : T(0);
      run_n += valid ? T(1) : T(0);
      s[j + 1] = run_s, q[j + 1] = run_q, n[j + 1] = run_n;
    }
  }
}

// One tile [x0, x1) × [y0, y1) of one channel, with running sums of type T (float for r >= 8, where a
// chord is long enough for float sums to stay within ~1e-6 of the deviation; double below).
template <class T>
void tile_statistics(const ChannelPlan& plan, int width, int height, int radius, const std::vector<int>& half,
                     int x0, int x1, int y0, int y1, float* mean_plane, float* stddev_plane) {
  const int tile_width = x1 - x0, rows = (y1 - y0) + 2 * radius;
  const std::ptrdiff_t stride = tile_width + 2 * radius + 1;
  const int quantities = plan.any_excluded ? 3 : 2;
  // Per quantity three planes of running sums, all with `stride`: P (rows × stride: along each row,
  // P[k][j] = Σ_{j' < j} v[k][j']), C (rows + 1: down each column, C[k][j] = Σ_{k' < k} v[k'][j]) and G
  // (rows + 1: the summed-area table, G[k][j] = Σ_{k' < k} P[k'][j]).
  const std::size_t planes = std::size_t(3 * rows + 2) * stride;
  thread_local std::vector<T> prefix;
  thread_local std::vector<T> acc;
  thread_local std::vector<int> columns;
  thread_local std::vector<std::ptrdiff_t> plus, minus;
  prefix.resize(std::size_t(quantities) * planes);
  disc_pairs(radius, half, rows, stride, plus, minus);
  acc.resize(std::size_t(quantities) * tile_width);
  columns.resize(tile_width + 2 * radius);
  for (int j = 0; j < tile_width + 2 * radius; ++j)
    columns[j] = mirror_index(x0 - radius + j, width);

  // Centred sums keep float's digits (the summed-area plane G adds up a whole tile).
  const int source_columns = tile_width + 2 * radius;
  const auto [offset, square_offset] =
      centring_offsets<T>(plan, columns.data(), y0 - radius, rows, source_columns, width, height);

  // Running sums of each (mirrored) source row the tile's discs touch: value, value², valid count.
  T* sums = prefix.data();
  T* squares = sums + planes;
  T* counts = plan.any_excluded ? squares + planes : nullptr;
  if (counts)
    masked_row_running_sums(plan, columns.data(), y0 - radius, rows, source_columns, width, height, offset,
                            square_offset, sums, squares, counts, stride);
  else
    row_running_sums(plan.values, columns.data(), y0 - radius, rows, source_columns, width, height, offset,
                     square_offset, sums, squares, stride);

  for (T* base : {sums, squares, counts})
    if (base) column_and_area_planes(base, rows, stride, tile_width + 2 * radius);

  const double area = double(disc_area(radius));
  T* acc_sum = acc.data();
  T* acc_square = acc_sum + tile_width;
  T* acc_count = acc_square + tile_width;
  for (int y = y0; y < y1; ++y) {
    const std::ptrdiff_t row = std::ptrdiff_t(y - y0) * stride;  // every plane moves down with y
    const int pairs = static_cast<int>(plus.size());
    accumulate_pairs(acc_sum, sums + row, plus.data(), minus.data(), pairs, tile_width);
    accumulate_pairs(acc_square, squares + row, plus.data(), minus.data(), pairs, tile_width);
    if (counts) accumulate_pairs(acc_count, counts + row, plus.data(), minus.data(), pairs, tile_width);
    float* mean_out = mean_plane + std::size_t(y) * width + x0;
    float* stddev_out = stddev_plane + std::size_t(y) * width + x0;
    if (!counts) {  // every disc is full: one reciprocal, a loop the compiler vectorises
      const T inverse_area = T(1.0 / area);
      for (int i = 0; i < tile_width; ++i) {
        const T m = acc_sum[i] * inverse_area;
        const T variance = acc_square[i] * inverse_area + square_offset - m * m;
        mean_out[i] = static_cast<float>(m + offset);
        stddev_out[i] = static_cast<float>(std::sqrt(variance > T(0) ? variance : T(0)));
      }
      continue;
    }
    for (int i = 0; i < tile_width; ++i) {
      const double n = double(acc_count[i]);
      if (n < 0.5) {
        mean_out[i] = stddev_out[i] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const double m = acc_sum[i] / n;
      const double variance = acc_square[i] / n + double(square_offset) - m * m;
      mean_out[i] = static_cast<float>(m + double(offset));
      stddev_out[i] = static_cast<float>(std::sqrt(std::max(0.0, variance)));
    }
  }
}

void prepare(Map& dst, const Map& src) {
  if (dst.empty()) {
    Map allocated(src.width(), src.height(), src.channel_names());
    allocated.set_color_space(src.color_space());
    allocated.set_unit(src.unit());
    allocated.metadata() = src.metadata();
    dst = std::move(allocated);
  } else if (dst.width() != src.width() || dst.height() != src.height() || dst.channels() != src.channels()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("disc_statistics: destination is {} x {} x {}, expected {} x {} x {}", dst.width(),
                    dst.height(), dst.channels(), src.width(), src.height(), src.channels()));
  }
}

}  // namespace

std::int64_t disc_area(int radius) {
  std::int64_t area = 0;
  for (int dy = -radius; dy <= radius; ++dy)
    area += 2 * disc_half_width(radius, dy) + 1;
  return area;
}

int disc_half_width(int radius, int dy) {
  const std::int64_t rest = std::int64_t(radius) * radius - std::int64_t(dy) * dy;
  if (rest < 0) return -1;
  // Integer square root, exact: floor(sqrt(rest)).
  std::int64_t h = static_cast<std::int64_t>(std::sqrt(double(rest)));
  while (h * h > rest)
    --h;
  while ((h + 1) * (h + 1) <= rest)
    ++h;
  return static_cast<int>(h);
}

std::int64_t disc_statistics(Map& mean, Map& stddev, const Map& src, const DiscStatisticsOptions& options,
                             Roi roi, int nthreads) {
  if (src.empty()) throw Error(ErrorCode::kInvalidArgument, "disc_statistics: the source map is empty");
  if (options.radius < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("disc_statistics: radius must be >= 0, got {}", options.radius));
  }
  if (nthreads < 0) throw Error(ErrorCode::kInvalidArgument, "disc_statistics: nthreads must be >= 0");
  const Map* mask = options.mask;
  if (mask && (mask->width() != src.width() || mask->height() != src.height() || mask->channels() != 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("disc_statistics: mask is {} x {} x {}, expected {} x {} x 1", mask->width(),
                            mask->height(), mask->channels(), src.width(), src.height()));
  }
  const Roi region = src.resolve(roi);
  Map mean_out = std::move(mean), stddev_out = std::move(stddev);
  try {
    prepare(mean_out, src);
    prepare(stddev_out, src);
  } catch (...) {
    mean = std::move(mean_out);
    stddev = std::move(stddev_out);
    throw;
  }

  const int radius = options.radius;
  std::vector<int> half(radius + 1);
  for (int dy = 0; dy <= radius; ++dy)
    half[dy] = disc_half_width(radius, dy);

  std::int64_t excluded_total = 0;
  // From r = 64 on, tiles twice as wide and high: the running sums cover the tile and r around it, so
  // at r = 128 a 512 × 64 tile builds 7.5 times its area of them, a 1024 × 128 one 3.75 times (about 30 % of
  // the time at r = 128 was those planes; docs/blend.md measures the change).
  const bool large_tiles = radius >= kLargeTileRadius;
  const int tile_width = large_tiles ? 2 * kTileWidth : kTileWidth;
  const int tile_height = large_tiles ? 2 * kTileHeight : kTileHeight;
  const int tiles_x = (region.width() + tile_width - 1) / tile_width;
  const int tiles_y = (region.height() + tile_height - 1) / tile_height;
  for (int c = 0; c < src.channels(); ++c) {
    ChannelPlan plan;
    plan.values = src.plane(c);
    plan.mask = mask ? mask->plane(0) : nullptr;
    std::atomic<std::int64_t> excluded{0};
    detail::parallel_chunks(src.height(), 64, nthreads, [&](int begin, int end) {
      std::int64_t count = 0;
      for (std::size_t i = std::size_t(begin) * src.width(), last = std::size_t(end) * src.width(); i < last;
           ++i)
        count += !is_valid(plan, i);
      excluded += count;
    });
    excluded_total += excluded;
    plan.any_excluded = excluded > 0;
    float* mean_plane = mean_out.plane(c);
    float* stddev_plane = stddev_out.plane(c);
    detail::parallel_chunks(tiles_x * tiles_y, 1, nthreads, [&](int begin, int end) {
      for (int t = begin; t < end; ++t) {
        const int x0 = region.x_begin + (t % tiles_x) * tile_width;
        const int y0 = region.y_begin + (t / tiles_x) * tile_height;
        const int x1 = std::min(x0 + tile_width, region.x_end), y1 = std::min(y0 + tile_height, region.y_end);
        if (radius >= kFloatRadius) {
          tile_statistics<float>(plan, src.width(), src.height(), radius, half, x0, x1, y0, y1, mean_plane,
                                 stddev_plane);
        } else {
          tile_statistics<double>(plan, src.width(), src.height(), radius, half, x0, x1, y0, y1, mean_plane,
                                  stddev_plane);
        }
      }
    });
  }
  mean = std::move(mean_out);
  stddev = std::move(stddev_out);
  return excluded_total;
}

DiscStatistics disc_statistics(const Map& src, const DiscStatisticsOptions& options, int nthreads) {
  DiscStatistics result;
  result.excluded_count = disc_statistics(result.mean, result.stddev, src, options, {}, nthreads);
  return result;
}

}  // namespace perfuse::blend
