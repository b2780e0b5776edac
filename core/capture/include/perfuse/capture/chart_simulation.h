// perfuse/capture/chart_simulation.h — a synthetic photo of a colour chart, for evaluation and tests:
// known layout, a perspective, uneven illumination, n-bit quantisation and the noise of docs/science.md
// Eq 3.12.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>

#include "perfuse/capture/chart.h"
#include "perfuse/capture/homography.h"
#include "perfuse/image/map.h"
#include "perfuse/spectral/camera_response.h"

namespace perfuse::capture {

struct ChartPhotoOptions {
  int patch_pitch_px = 48;      // distance between patch centres, pixels (before perspective)
  double patch_fraction = 0.8;  // printed patch side / pitch
  double perspective = 0.15;    // the left edge is this much shorter than the right
  // Irradiance 1 − falloff · u² − falloff_vertical · v², u and v from an off-centre point (1 at the far
  // edges): a light to one side by default.
  double illumination_falloff = 0.1;
  double illumination_falloff_vertical = 0;
  double exposure = 0.9;               // the brightest patch's brightest channel, of full scale
  double surround_reflectance = 0.03;  // the chart board between patches
  int bits = 16;                       // quantisation, 1…16
  double noise_photon = 0;             // σp of Eq 3.12 (relative to full scale)
  double noise_thermal = 0;            // σt of Eq 3.12
  bool bayer = false;  // noise on an RGGB mosaic, then bilinear demosaicing (docs/science.md §2.2)
  std::uint64_t seed = 1;
};

struct ChartPhoto {
  image::Map image;                      // R, G, B in [0, 1]
  std::array<Point2, 4> corner_centres;  // the four points for sample_chart (TL, TR, BR, BL)
  std::vector<double> irradiance;        // per patch, at its centre (the truth for the correction)
  double snr_db = 0;                     // 20 log10(mean signal / std noise); +inf without noise
};

// P_c = exposure · E(x, y) · Σ R F_c Δλ (Eq 3.6) per pixel, then noise (per RGB sample, or on the RGGB
// mosaic with `bayer`, then demosaiced) and quantisation. Throws
// Error(kInvalidArgument) for out-of-range options or filters on another grid than the chart's.
ChartPhoto simulate_chart_photo(const Chart& chart, const spectral::CameraResponse& filters,
                                const ChartPhotoOptions& options = {});

// The capture degradations of the thesis' §3.3 experiments, applied to a simulated chart photo
// (`perfuse evaluate calibration`): a gamma mismatch (encoded with 1 / 2.2, decoded with 2.2 + δ, Eq 3.11),
// then n-bit quantisation (values clamped to [0, 1], rounded to (2^n − 1) levels), then a JPEG round trip
// through OpenImageIO at `jpeg_quality` (8 bit first). 16 bits and no JPEG leave the values as they are.
struct ChartDegradation {
  int bits = 16;         // 1…16
  int jpeg_quality = 0;  // 0: none; else 1…100, and the photo is quantised to 8 bits first
  bool gamma = false;
  double gamma_delta = 0;
};
// `jpeg` is where the JPEG is written (atomically; left in place), needed when jpeg_quality > 0. Throws
// Error(kInvalidArgument) naming the parameter for bits or a quality out of range.
image::Map degrade_chart_photo(const image::Map& photo, const ChartDegradation& degradation,
                               const std::filesystem::path& jpeg = {});

}  // namespace perfuse::capture
