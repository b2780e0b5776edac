// perfuse/image/map_algo.h — image operations on Maps, in the manner of OpenImageIO's ImageBufAlgo.
//
// Contract for every operation here:
// - Each is a free function `op(dst, inputs..., options, roi = {}, nthreads = 0)` returning nothing,
//   with a value-returning twin `op(inputs..., options, roi, nthreads)`.
// - `roi` is a region of the destination (the default is the whole of it); pixels outside it are left
//   as they were. An empty destination is allocated by the op (size from the op, channels, tags and
//   metadata from the first input).
// - `nthreads` 0 uses the process default (perfuse::set_default_threads), 1 runs on the calling thread.
// - Bad arguments throw perfuse::Error(kInvalidArgument) naming the parameter; nothing is half-done
//   to a destination the op allocated.
// - Float arithmetic only; NaN and Inf propagate unless an op says otherwise.
#pragma once

#include <cstdint>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::image {

// Bilinear resampling to width × height. Pixel centres are aligned (source coordinate of destination
// pixel x is (x + 0.5) · W_src / W_dst − 0.5), and the border is clamped (edge pixels extend).
void resample_bilinear(Map& dst, const Map& src, int width, int height, Roi roi = {}, int nthreads = 0);
Map resample_bilinear(const Map& src, int width, int height, int nthreads = 0);

// Box-filter downsampling by an integer factor: each destination pixel is the mean of a factor × factor
// block; blocks cut by the right or bottom border average the pixels they have. Size ceil(W/f) × ceil(H/f).
void downsample_box(Map& dst, const Map& src, int factor, Roi roi = {}, int nthreads = 0);
Map downsample_box(const Map& src, int factor, int nthreads = 0);

// Per-channel statistics over the finite values of a region (as `oiiotool --stats` reports them:
// NaN and Inf are counted, not averaged). stddev is the population standard deviation.
struct ChannelStats {
  double min = 0, max = 0, mean = 0, stddev = 0;
  std::int64_t finite_count = 0, nan_count = 0, inf_count = 0;
};
std::vector<ChannelStats> channel_stats(const Map& src, Roi roi = {}, int nthreads = 0);

}  // namespace perfuse::image
