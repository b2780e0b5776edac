// perfuse/capture/chart_sampling.h — patch observations from a chart photo (docs/science.md §2.1, patch
// localisation): four user points → homography → every patch centre → a square mask a fixed fraction of
// the patch pitch → robust mean RGB and its spread, with saturated pixels counted.
//
// The four points are the centres of the outer corner patches, in the order top-left, top-right,
// bottom-right, bottom-left (clockwise on the photo; a Choice of docs/science.md §2.1). Bad input throws
// perfuse::Error(kInvalidArgument) naming the point and what was expected.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "perfuse/capture/chart.h"
#include "perfuse/capture/homography.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

struct ChartSamplingOptions {
  double mask_fraction = 0.5;       // mask side / patch pitch, in (0, 1]
  double saturation_level = 0.998;  // a pixel at or above this (in any channel, of full scale) is saturated
  double outlier_mads = 3.0;        // pixels further than this many scaled MADs from the median are dropped
};

struct PatchSample {
  int patch = 0;  // 0-based, row by row
  std::string name;
  Point2 centre;                   // pixels
  std::array<double, 3> rgb{};     // robust mean, full scale = 1
  std::array<double, 3> spread{};  // standard deviation of the kept pixels
  // Standard uncertainty of rgb: sqrt(spread² / kept pixels + step² / 12), step the photo's quantisation
  // step (the smallest gap between distinct values over the photo's R, G, B): a clean 8-bit patch has
  // spread 0 but is still rounded by up to half a step (docs/calibration.md, "Choosing σ").
  std::array<double, 3> uncertainty{};
  int pixels = 0;            // pixels in the mask
  int saturated_pixels = 0;  // of those, at or above the saturation level in some channel
};

struct ChartSamples {
  std::string photo, chart;
  int width = 0, height = 0;
  std::array<Point2, 4> points;
  double mask_fraction = 0.5, saturation_level = 0.998;
  std::vector<PatchSample> patches;  // one per chart patch, in patch order
};

// The homography from chart grid coordinates (patch (row r, column c) centred at (c + 0.5, r + 0.5)) to
// photo pixels. Throws Error(kInvalidArgument) when a point lies outside width × height or the four are
// not a convex quadrilateral in the order top-left, top-right, bottom-right, bottom-left.
Homography chart_homography(const Chart& chart, const std::array<Point2, 4>& points, int width, int height);

// Samples every patch of `chart` in `photo` (its first three channels, R G B, full scale 1).
ChartSamples sample_chart(const image::Map& photo, const Chart& chart, const std::array<Point2, 4>& points,
                          const ChartSamplingOptions& options = {});

// The photo (scaled so its brightest patch is near white, 8-bit-ready) with every mask outlined in green
// (magenta where it holds saturated pixels) and a red cross at each centre: exactly where it sampled.
image::Map sampling_overlay(const image::Map& photo, const Chart& chart, const ChartSamples& samples);

// samples.json (docs/calibration.md). Parsing throws Error(kInvalidArgument) naming `origin`.
std::string samples_json(const ChartSamples& samples);
ChartSamples parse_samples_json(const std::string& text, const std::string& origin);

// "x1,y1,x2,y2,x3,y3,x4,y4" → four points; throws naming the option otherwise.
std::array<Point2, 4> parse_points(const std::string& text);

}  // namespace perfuse::capture
