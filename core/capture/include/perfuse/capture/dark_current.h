// perfuse/capture/dark_current.h — the sensor's dark signal as a linear function of temperature
// (docs/science.md §2.3, thesis App. C): N(x, y) = S(x, y) · T + B(x, y), fitted per pixel by least squares
// from lens-cap frames at several temperatures, and subtracted from raw frames before demosaicing.
#pragma once

#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::capture {

// frames: lens-cap frames, all the same size and channels; temperatures_c: one per frame (°C, or any
// unit used consistently with subtract_dark_current). Returns a Map with, for every frame channel NAME,
// "NAME.scale" (S, per degree) and "NAME.bias" (B). When every temperature is the same, S = 0 and B is
// the average dark frame (docs/science.md §2.3). Throws Error(kInvalidArgument) for no frames, a count
// mismatch, frames of mixed sizes or channels (naming the frame), or non-finite temperatures.
image::Map fit_dark_current(const std::vector<image::Map>& frames, const std::vector<double>& temperatures_c);

// raw − (S · temperature + B), per pixel and channel, clamped at 0. `dark` comes from fit_dark_current.
// Throws Error(kInvalidArgument) when the sizes differ or a channel of `raw` has no scale / bias.
image::Map subtract_dark_current(const image::Map& raw, const image::Map& dark, double temperature_c);

}  // namespace perfuse::capture
