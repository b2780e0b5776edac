// perfuse/capture/inversion_outputs.h — how the chromophore inversion's maps are written to files: the
// pixel type and the EXR compression of each kind of map, chosen by measurement on inverted 24-MP maps
// (docs/inversion.md, "Outputs"), and the PNG level of the previews.
//
// Every map is stored losslessly. Melanin, haemoglobin and shading keep float: their low bits are the
// photo's noise, which no lossless coder shrinks much, and half's 2^-11 relative step is below the
// inversion's error only where the photo is clean. The confidence map is half: its flags and solutions
// channels are small integers (half holds every integer to 2048 exactly) and its confidence channel, in
// [0, 1], is kept to 2^-12 absolute (half's rounding at its largest step) — a graded trust, not a
// measurement.
#pragma once

#include <string>

#include "perfuse/image/io.h"

namespace perfuse::capture {

// The write options of one of invert_photo's maps, by its first channel: "melanin", "haemoglobin",
// "shading" (or "irradiance") or "confidence". `compression` non-empty replaces the default compression:
// it must be a lossless OpenEXR one (image::check_exr_compression), else Error(kInvalidArgument) naming
// `what` (the option that gave it). Other channel names: Error(kInvalidArgument).
image::WriteOptions inversion_write_options(const std::string& channel, const std::string& compression = "",
                                            const std::string& what = "--compression");

// The default EXR compression of a map kind (as inversion_write_options).
std::string inversion_compression(const std::string& channel);

// Previews (PNG, 8-bit): zlib level 1, about half the time of libpng's default 6 on a noisy 24-MP preview
// for a file a few per cent larger.
inline constexpr int kPreviewPngLevel = 1;
// ... with zlib's default strategy: its run-length one (Z_RLE, image::WriteOptions::compression "rle") was
// measured on the whole verb at 0.97 of the CPU time for 8 % more bytes (docs/inversion.md, "Outputs"),
// not enough to keep.
inline constexpr const char* kPreviewPngStrategy = "default";

// The largest |error| half-float storage gives a confidence value in [0, 1] (half its ulp at 0.5..1).
inline constexpr double kConfidenceHalfError = 1.0 / 4096;

}  // namespace perfuse::capture
