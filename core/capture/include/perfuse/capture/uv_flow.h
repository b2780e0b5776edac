// perfuse/capture/uv_flow.h — tracking UV frames to the first one by dense optical flow (docs/science.md §5,
// thesis §8.2.3).
//
// The flow between consecutive UV frames is OpenCV's DIS optical flow (Kroeger et al. 2016, Debian's
// libopencv-video); the per-frame flows are composed so every frame is aligned to frame 0. Flow maps
// have channels "flow_x", "flow_y" in texels: pixel x of the reference is at x + flow(x) in the other
// frame, so reference(x) ≈ other(x + flow(x)).
#pragma once

#include <string>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::capture {

struct FlowOptions {
  std::string channel;  // channel to track; empty: the mean of every channel
  int preset = 2;       // DIS preset: 0 ultrafast, 1 fast, 2 medium
  // Grey levels: values in [low, high] map to 0 … 255 (both 0: the 0.5 % and 99.5 % quantiles of the
  // reference frame). NaN texels become 0.
  float low = 0, high = 0;
};

// The flow from `reference` to `other` (same size). Throws Error naming the channel or the sizes.
image::Map optical_flow(const image::Map& reference, const image::Map& other,
                        const FlowOptions& options = {});

// φ_n(x) = φ_{n−1}(x) + f(x + φ_{n−1}(x)), f sampled bilinearly: the flow from frame 0 to frame n from
// the flow 0 → n−1 (`accumulated`) and the flow n−1 → n (`step`).
image::Map compose_flow(const image::Map& accumulated, const image::Map& step);

// `image` resampled at x + flow(x) (bilinear; NaN outside): frame n brought onto frame 0's texels.
image::Map warp_by_flow(const image::Map& image, const image::Map& flow);

// Flows from frame 0 to every frame (frames[0] gets zero flow), composed from consecutive flows.
std::vector<image::Map> track_to_first(const std::vector<image::Map>& frames,
                                       const FlowOptions& options = {});

}  // namespace perfuse::capture
