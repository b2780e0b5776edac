// perfuse/blend/disc_statistics.h — local mean and standard deviation over a disc (docs/science.md §4,
// Eq 4.9–4.10).
//
// The disc of radius r is the discrete set of offsets (dx, dy) with dx² + dy² ≤ r² (r = 0: the pixel
// alone); every offset weighs the same, so the statistics are exact for that footprint, not an
// approximation of a continuous disc. Borders are mirrored with the edge pixel repeated
// (… c b a | a b c d | d c b …: OpenCV's BORDER_REFLECT, scipy's "reflect"), periodically, so any radius
// works on any map size.
//
// Masked pixels — a mask value <= 0 or non-finite, or a non-finite source value — take no part: the mean
// and standard deviation are those of the valid pixels in the disc (population standard deviation);
// where a disc holds no valid pixel both are NaN. The statistics are computed at every pixel of the
// region, masked or not.
//
// Method: running sums give any row chord, column segment or rectangle of the disc in two or four
// lookups. The disc is split, exactly, into its inner square [−s, s]² (2 s² <= r², from a summed-area
// table), the rows s < |dy| <= r (row chords) and the columns s < |dx| <= r (column segments):
// 2 + 4 (r − s) ≈ 1.17 r pairs of lookups per pixel, O(r), vectorised, in tiles that stay in cache
// (docs/blend.md has the measurements, and why not an FFT).
//
// Follows the contract of perfuse/image/map_algo.h (dst, inputs, options, roi, nthreads).
#pragma once

#include <cstdint>

#include "perfuse/image/map.h"

namespace perfuse::blend {

struct DiscStatisticsOptions {
  int radius = 16;  // r >= 0, in pixels
  // Optional W × H × 1 mask (nullptr: none): pixels where it is <= 0 or non-finite are excluded.
  const image::Map* mask = nullptr;
};

// mean, stddev: W × H × C (C = src.channels(), same channel names and tags as src).
struct DiscStatistics {
  image::Map mean;
  image::Map stddev;
  std::int64_t excluded_count = 0;  // source values excluded (masked or non-finite), all channels
};

// Fills `mean` and `stddev` (allocated when empty, else checked to be W × H × C) inside `roi`.
// Returns the number of excluded source values. Throws Error(kInvalidArgument) for an empty source, a
// negative radius, or a mask that is not W × H × 1.
std::int64_t disc_statistics(image::Map& mean, image::Map& stddev, const image::Map& src,
                             const DiscStatisticsOptions& options, image::Roi roi = {}, int nthreads = 0);
DiscStatistics disc_statistics(const image::Map& src, const DiscStatisticsOptions& options, int nthreads = 0);

// The number of offsets in the discrete disc of radius r (1, 5, 13, 29, 49, …).
std::int64_t disc_area(int radius);

// The half-width of the disc's chord at row offset dy: floor(sqrt(r² − dy²)) for |dy| <= r.
int disc_half_width(int radius, int dy);

// Mirrored index of i into [0, n) with the edge repeated, periodic with period 2n.
inline int mirror_index(int i, int n) {
  const int period = 2 * n;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - 1 - i;
}

}  // namespace perfuse::blend
