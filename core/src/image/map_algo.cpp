#include "perfuse/image/map_algo.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"

namespace perfuse::image {

namespace {

// Runs body(y_begin, y_end) over the rows [0, rows), 8 rows at least per chunk.
template <class Body>
void parallel_rows(int rows, int nthreads, const Body& body) {
  parallel_chunks(rows, 8, nthreads, body);
}

// The leaves [begin, end) of splitting [0, count) in halves (at begin + (end - begin) / 2) until a part
// holds at most `grain` rows, in order.
std::vector<std::pair<int, int>> halving_leaves(int count, int grain) {
  std::vector<std::pair<int, int>> leaves;
  std::vector<std::pair<int, int>> stack{{0, count}};
  while (!stack.empty()) {
    const auto [begin, end] = stack.back();
    stack.pop_back();
    if (end - begin <= grain) {
      leaves.emplace_back(begin, end);
      continue;
    }
    const int middle = begin + (end - begin) / 2;
    stack.emplace_back(middle, end);
    stack.emplace_back(begin, middle);
  }
  return leaves;
}

// Joins the leaves' sums in the split tree's order (left.add(right) at every split).
template <class Accumulator>
Accumulator join_halves(int begin, int end, int grain, const std::vector<Accumulator>& sums,
                        std::size_t& next) {
  if (end - begin <= grain) return sums[next++];
  const int middle = begin + (end - begin) / 2;
  Accumulator left = join_halves(begin, middle, grain, sums, next);
  left.add(join_halves(middle, end, grain, sums, next));
  return left;
}

// The one prep helper of every op: validates `nthreads`, allocates an empty destination like `src`
// with the given size, or checks a given destination's size and channels; returns the resolved Roi.
Roi prepare_destination(Map& dst, const Map& src, int width, int height, const Roi& roi, int nthreads,
                        const char* op) {
  if (src.empty()) throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: the source map is empty", op));
  if (nthreads < 0) throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: nthreads must be >= 0", op));
  if (width <= 0 || height <= 0) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: destination size must be positive, got {} x {}", op, width, height));
  }
  if (dst.empty()) {
    Map allocated(width, height, src.channel_names());
    allocated.set_color_space(src.color_space());
    allocated.set_unit(src.unit());
    allocated.metadata() = src.metadata();
    dst = std::move(allocated);
  } else if (dst.width() != width || dst.height() != height || dst.channels() != src.channels()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: destination is {} x {} x {}, expected {} x {} x {}", op, dst.width(),
                            dst.height(), dst.channels(), width, height, src.channels()));
  }
  return dst.resolve(roi);
}

}  // namespace

void resample_bilinear(Map& dst, const Map& src, int width, int height, Roi roi, int nthreads) {
  const Roi region = prepare_destination(dst, src, width, height, roi, nthreads, "resample_bilinear");
  const double scale_x = double(src.width()) / width, scale_y = double(src.height()) / height;
  const int last_x = src.width() - 1, last_y = src.height() - 1;

  // Source columns and weights are the same for every row: compute them once.
  std::vector<int> x0s(region.width()), x1s(region.width());
  std::vector<float> wxs(region.width());
  for (int i = 0; i < region.width(); ++i) {
    const double sx = std::clamp((region.x_begin + i + 0.5) * scale_x - 0.5, 0.0, double(last_x));
    x0s[i] = static_cast<int>(sx);
    x1s[i] = std::min(x0s[i] + 1, last_x);
    wxs[i] = static_cast<float>(sx - x0s[i]);
  }
  parallel_rows(region.height(), nthreads, [&](int row_begin, int row_end) {
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const double sy = std::clamp((y + 0.5) * scale_y - 0.5, 0.0, double(last_y));
      const int y0 = static_cast<int>(sy), y1 = std::min(y0 + 1, last_y);
      const float wy = static_cast<float>(sy - y0);
      for (int c = 0; c < src.channels(); ++c) {
        const float* row0 = src.plane(c) + std::size_t(y0) * src.width();
        const float* row1 = src.plane(c) + std::size_t(y1) * src.width();
        float* out = &dst.at(region.x_begin, y, c);
        for (int i = 0; i < region.width(); ++i) {
          const float top = row0[x0s[i]] + wxs[i] * (row0[x1s[i]] - row0[x0s[i]]);
          const float bottom = row1[x0s[i]] + wxs[i] * (row1[x1s[i]] - row1[x0s[i]]);
          out[i] = top + wy * (bottom - top);
        }
      }
    }
  });
}

Map resample_bilinear(const Map& src, int width, int height, int nthreads) {
  Map dst;
  resample_bilinear(dst, src, width, height, {}, nthreads);
  return dst;
}

void downsample_box(Map& dst, const Map& src, int factor, Roi roi, int nthreads) {
  if (factor < 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("downsample_box: factor must be >= 1, got {}", factor));
  }
  const int width = (src.width() + factor - 1) / factor, height = (src.height() + factor - 1) / factor;
  const Roi region = prepare_destination(dst, src, width, height, roi, nthreads, "downsample_box");
  parallel_rows(region.height(), nthreads, [&](int row_begin, int row_end) {
    std::vector<double> sums(region.width());
    for (int r = row_begin; r < row_end; ++r) {
      const int y = region.y_begin + r;
      const int sy_begin = y * factor, sy_end = std::min(sy_begin + factor, src.height());
      for (int c = 0; c < src.channels(); ++c) {
        // Sum the block's rows, then divide each block by the pixels it has.
        std::fill(sums.begin(), sums.end(), 0.0);
        for (int sy = sy_begin; sy < sy_end; ++sy) {
          const float* row = src.plane(c) + std::size_t(sy) * src.width();
          for (int i = 0; i < region.width(); ++i) {
            const int sx_begin = (region.x_begin + i) * factor,
                      sx_end = std::min(sx_begin + factor, src.width());
            double sum = 0;
            for (int sx = sx_begin; sx < sx_end; ++sx)
              sum += row[sx];
            sums[i] += sum;
          }
        }
        float* out = &dst.at(region.x_begin, y, c);
        for (int i = 0; i < region.width(); ++i) {
          const int sx_begin = (region.x_begin + i) * factor,
                    sx_end = std::min(sx_begin + factor, src.width());
          out[i] = static_cast<float>(sums[i] / (double(sx_end - sx_begin) * (sy_end - sy_begin)));
        }
      }
    }
  });
}

Map downsample_box(const Map& src, int factor, int nthreads) {
  Map dst;
  downsample_box(dst, src, factor, {}, nthreads);
  return dst;
}

std::vector<ChannelStats> channel_stats(const Map& src, Roi roi, int nthreads) {
  if (src.empty()) throw Error(ErrorCode::kInvalidArgument, "channel_stats: the map is empty");
  const Roi region = src.resolve(roi);
  struct Accumulator {
    double min = std::numeric_limits<double>::infinity(), max = -std::numeric_limits<double>::infinity();
    double sum = 0, sum_squares = 0;
    std::int64_t finite = 0, nan = 0, inf = 0;
    void add(const Accumulator& other) {
      min = std::min(min, other.min);
      max = std::max(max, other.max);
      sum += other.sum;
      sum_squares += other.sum_squares;
      finite += other.finite;
      nan += other.nan;
      inf += other.inf;
    }
  };
  std::vector<ChannelStats> result;
  for (int c = 0; c < src.channels(); ++c) {
    auto accumulate_rows = [&](int row_begin, int row_end, Accumulator acc) {
      for (int y = region.y_begin + row_begin; y < region.y_begin + row_end; ++y) {
        const float* row = src.plane(c) + std::size_t(y) * src.width();
        for (int x = region.x_begin; x < region.x_end; ++x) {
          const double v = row[x];
          if (std::isnan(v)) {
            ++acc.nan;
          } else if (std::isinf(v)) {
            ++acc.inf;
          } else {
            acc.min = std::min(acc.min, v);
            acc.max = std::max(acc.max, v);
            acc.sum += v;
            acc.sum_squares += v * v;
            ++acc.finite;
          }
        }
      }
      return acc;
    };
    Accumulator total;
    if (nthreads == 1) {
      total = accumulate_rows(0, region.height(), {});
    } else {
      // A deterministic reduction: the rows split in halves down to 16-row leaves, the leaves summed in
      // parallel, then joined in the fixed tree order, so the result does not depend on the threads.
      const std::vector<std::pair<int, int>> leaves = halving_leaves(region.height(), 16);
      std::vector<Accumulator> sums(leaves.size());
      parallel_chunks(static_cast<int>(leaves.size()), 1, nthreads, [&](int begin, int end) {
        for (int i = begin; i < end; ++i)
          sums[i] = accumulate_rows(leaves[i].first, leaves[i].second, {});
      });
      std::size_t next = 0;
      total = join_halves(0, region.height(), 16, sums, next);
    }
    ChannelStats stats;
    stats.finite_count = total.finite;
    stats.nan_count = total.nan;
    stats.inf_count = total.inf;
    if (total.finite > 0) {
      stats.min = total.min;
      stats.max = total.max;
      stats.mean = total.sum / total.finite;
      stats.stddev = std::sqrt(std::max(0.0, total.sum_squares / total.finite - stats.mean * stats.mean));
    }
    result.push_back(stats);
  }
  return result;
}

}  // namespace perfuse::image
