// photo_degradation.h — what a camera's output pipeline does to a linear photo, shared by the simulated
// chart photos (calibration/chart_simulation.cpp) and the inversion study's camera effects
// (inversion/inversion_evaluation.cpp). Private to perfuse_capture. Each caller keeps its own policy
// (which bit depth means "no rounding"); the operations are these.
#pragma once

#include <filesystem>

#include "perfuse/image/map.h"

namespace perfuse::capture::detail {

// In this order, on every value of `photo` (linear, nominally in [0, 1]):
// - with `gamma`, a wrong transfer curve: v → (max(v, 0)^(1/2.2))^(2.2 + gamma_delta) (encoded for γ 2.2,
//   decoded with γ 2.2 + gamma_delta);
// - with `bits` > 0, rounding to that many bits: clamp(v, 0, 1) → round(v (2^bits − 1)) / (2^bits − 1);
// - with `jpeg_quality` > 0, a round trip through an 8-bit JPEG at that quality written to `jpeg` (the
//   photo's metadata dropped first; the caller rounds to 8 bits before, as a camera does).
// Returns the result; `jpeg` is left on disk for the caller to remove.
image::Map degrade_photo(image::Map photo, bool gamma, double gamma_delta, int bits, int jpeg_quality,
                         const std::filesystem::path& jpeg);

}  // namespace perfuse::capture::detail
