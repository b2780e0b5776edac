// Patch sampling from four user points (docs/science.md §2.1, patch localisation).
#include "perfuse/capture/chart_sampling.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

const char* const kPointNames[4] = {"top-left", "top-right", "bottom-right", "bottom-left"};

// The smallest gap between two distinct values (one quantisation step of an n-bit photo); 0 when all equal.
double value_resolution(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  double step = 0;
  for (std::size_t i = 1; i < values.size(); ++i) {
    const double gap = values[i] - values[i - 1];
    if (gap > 0 && (step == 0 || gap < step)) step = gap;
  }
  return step;
}

double median(std::vector<double> values) {
  const std::size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  double result = values[middle];
  if (values.size() % 2 == 0)
    result = 0.5 * (result + *std::max_element(values.begin(), values.begin() + middle));
  return result;
}

// The photo pixels whose centres fall inside a patch's mask (a square of side `fraction` in grid units).
std::vector<std::pair<int, int>> mask_pixels(const Homography& to_photo, const Homography& to_chart, int row,
                                             int column, double fraction, int width, int height) {
  const double half = 0.5 * fraction, u = column + 0.5, v = row + 0.5;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Point2 corner : {Point2{u - half, v - half}, Point2{u + half, v - half},
                              Point2{u + half, v + half}, Point2{u - half, v + half}}) {
    const Point2 p = to_photo.apply(corner);
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  std::vector<std::pair<int, int>> pixels;
  for (int y = std::max(0, int(std::floor(y0))); y <= std::min(height - 1, int(std::ceil(y1))); ++y)
    for (int x = std::max(0, int(std::floor(x0))); x <= std::min(width - 1, int(std::ceil(x1))); ++x) {
      const Point2 g = to_chart.apply({x + 0.5, y + 0.5});
      if (std::abs(g.x - u) <= half && std::abs(g.y - v) <= half) pixels.emplace_back(x, y);
    }
  return pixels;
}

}  // namespace

Homography chart_homography(const Chart& chart, const std::array<Point2, 4>& points, int width, int height) {
  for (int i = 0; i < 4; ++i)
    if (!(points[i].x >= 0 && points[i].x < width && points[i].y >= 0 && points[i].y < height))
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--points: point {} ({} patch centre) at ({}, {}) is outside the {} x {} photo",
                              i + 1, kPointNames[i], points[i].x, points[i].y, width, height));
  // Clockwise on the photo (y down): every turn has a positive cross product.
  for (int i = 0; i < 4; ++i) {
    const Point2 a = points[i], b = points[(i + 1) % 4], c = points[(i + 2) % 4];
    const double cross = (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
    if (!(cross > 0))
      throw Error(
          ErrorCode::kInvalidArgument,
          "--points: the four points are not the centres of the top-left, top-right, bottom-right and "
          "bottom-left patches in that order (expected a convex quadrilateral, clockwise on the photo)");
  }
  const std::array<Point2, 4> grid = {Point2{0.5, 0.5}, Point2{chart.columns - 0.5, 0.5},
                                      Point2{chart.columns - 0.5, chart.rows - 0.5},
                                      Point2{0.5, chart.rows - 0.5}};
  return homography(grid, points);
}

namespace {

// A patch's robust mean and spread from its pixels' values per channel; returns the pixels kept.
int robust_patch_mean(const std::array<std::vector<double>, 3>& values, const ChartSamplingOptions& options,
                      PatchSample& sample) {
  const std::size_t count = values[0].size();
  // Robust mean: drop pixels further than outlier_mads scaled MADs from the median in any channel. The
  // MAD is taken as at least the values' resolution (one quantisation step): in an 8-bit or JPEG photo
  // of a clean patch most pixels share one value, the MAD is 0, and without the floor every pixel a
  // step away would be dropped, leaving the mode — the JPEG's artefacts and any dither averaged away
  // (issue 23: JPEG q80, q90 and q100 gave identical patch values).
  std::array<double, 3> centre{}, limit{};
  for (int k = 0; k < 3; ++k) {
    centre[k] = median(values[k]);
    std::vector<double> deviations;
    for (double v : values[k])
      deviations.push_back(std::abs(v - centre[k]));
    const double mad = std::max(1.4826 * median(deviations), value_resolution(values[k]));
    limit[k] = std::max(options.outlier_mads * mad, 1e-4);
  }
  std::array<double, 3> sum{}, squares{};
  int kept = 0;
  for (std::size_t i = 0; i < count; ++i) {
    bool inlier = true;
    for (int k = 0; k < 3; ++k)
      inlier = inlier && std::abs(values[k][i] - centre[k]) <= limit[k];
    if (!inlier) continue;
    ++kept;
    for (int k = 0; k < 3; ++k)
      sum[k] += values[k][i], squares[k] += values[k][i] * values[k][i];
  }
  for (int k = 0; k < 3; ++k) {
    sample.rgb[k] = sum[k] / kept;
    sample.spread[k] = std::sqrt(std::max(0.0, squares[k] / kept - sample.rgb[k] * sample.rgb[k]));
  }
  return kept;
}

// The uncertainty of each mean: the pixels' scatter over their count, and the rounding to the photo's
// step (uniform over ±½ step: variance step² / 12), which a clean patch's pixels share and do not average.
// The step: the smallest gap between distinct values over the whole photo and its three channels (a
// chart's few patch values alone need not hold two neighbouring levels).
void set_uncertainties(const image::Map& photo, const std::vector<int>& kept_pixels, ChartSamples& samples) {
  std::vector<double> photo_values;
  photo_values.reserve(static_cast<std::size_t>(photo.width()) * photo.height() * 3);
  for (int y = 0; y < photo.height(); ++y)
    for (int x = 0; x < photo.width(); ++x)
      for (int k = 0; k < 3; ++k)
        photo_values.push_back(photo.at(x, y, k));
  const double step = value_resolution(std::move(photo_values));
  for (int k = 0; k < 3; ++k) {
    for (std::size_t p = 0; p < samples.patches.size(); ++p) {
      PatchSample& sample = samples.patches[p];
      if (kept_pixels[p] <= 0) continue;
      sample.uncertainty[k] =
          std::sqrt(sample.spread[k] * sample.spread[k] / kept_pixels[p] + step * step / 12);
    }
  }
}

}  // namespace

ChartSamples sample_chart(const image::Map& photo, const Chart& chart, const std::array<Point2, 4>& points,
                          const ChartSamplingOptions& options) {
  if (photo.channels() < 3)
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format(
            "chart sample: the photo has {} channel(s), expected R, G, B (demosaic a raw frame first)",
            photo.channels()));
  if (!(options.mask_fraction > 0 && options.mask_fraction <= 1))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--mask-fraction must be in (0, 1], got {}", options.mask_fraction));
  const Homography to_photo = chart_homography(chart, points, photo.width(), photo.height());
  const Homography to_chart = to_photo.inverse();
  ChartSamples samples;
  samples.chart = chart.origin;
  samples.width = photo.width();
  samples.height = photo.height();
  samples.points = points;
  samples.mask_fraction = options.mask_fraction;
  samples.saturation_level = options.saturation_level;
  std::vector<int> kept_pixels;  // per patch
  for (int r = 0; r < chart.rows; ++r)
    for (int c = 0; c < chart.columns; ++c) {
      PatchSample sample;
      sample.patch = r * chart.columns + c;
      sample.name = chart.patch_names[sample.patch];
      sample.centre = to_photo.apply({c + 0.5, r + 0.5});
      const auto pixels =
          mask_pixels(to_photo, to_chart, r, c, options.mask_fraction, photo.width(), photo.height());
      sample.pixels = static_cast<int>(pixels.size());
      if (pixels.empty()) {
        samples.patches.push_back(sample);
        kept_pixels.push_back(0);
        continue;
      }
      std::array<std::vector<double>, 3> values;
      for (const auto& [x, y] : pixels) {
        bool saturated = false;
        for (int k = 0; k < 3; ++k) {
          values[k].push_back(photo.at(x, y, k));
          saturated = saturated || photo.at(x, y, k) >= options.saturation_level;
        }
        sample.saturated_pixels += saturated;
      }
      kept_pixels.push_back(robust_patch_mean(values, options, sample));
      samples.patches.push_back(sample);
    }
  set_uncertainties(photo, kept_pixels, samples);
  return samples;
}

image::Map sampling_overlay(const image::Map& photo, const Chart& chart, const ChartSamples& samples) {
  const int width = photo.width(), height = photo.height();
  image::Map overlay(width, height, {"R", "G", "B"});
  overlay.set_color_space("Raw");
  double brightest = 1e-6;
  for (const auto& patch : samples.patches)
    for (double v : patch.rgb)
      brightest = std::max(brightest, v);
  for (int k = 0; k < 3; ++k)
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        overlay.at(x, y, k) =
            static_cast<float>(std::min(1.0, photo.at(x, y, std::min(k, photo.channels() - 1)) / brightest));
  auto paint = [&](double x, double y, std::array<float, 3> colour) {
    const int px = static_cast<int>(std::floor(x)), py = static_cast<int>(std::floor(y));
    if (px < 0 || py < 0 || px >= width || py >= height) return;
    for (int k = 0; k < 3; ++k)
      overlay.at(px, py, k) = colour[k];
  };
  const Homography to_photo = chart_homography(chart, samples.points, width, height);
  const double half = 0.5 * samples.mask_fraction;
  for (const auto& patch : samples.patches) {
    const int r = patch.patch / chart.columns, c = patch.patch % chart.columns;
    const std::array<float, 3> outline =
        patch.saturated_pixels > 0 ? std::array<float, 3>{1, 0, 1} : std::array<float, 3>{0, 1, 0};
    const Point2 corners[4] = {{c + 0.5 - half, r + 0.5 - half},
                               {c + 0.5 + half, r + 0.5 - half},
                               {c + 0.5 + half, r + 0.5 + half},
                               {c + 0.5 - half, r + 0.5 + half}};
    for (int e = 0; e < 4; ++e)
      for (int s = 0; s <= 400; ++s) {
        const double t = s / 400.0;
        const Point2 a = corners[e], b = corners[(e + 1) % 4];
        const Point2 p = to_photo.apply({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
        paint(p.x, p.y, outline);
      }
    for (int d = -4; d <= 4; ++d) {
      paint(patch.centre.x + d, patch.centre.y, {1, 0, 0});
      paint(patch.centre.x, patch.centre.y + d, {1, 0, 0});
    }
  }
  return overlay;
}

std::string samples_json(const ChartSamples& samples) {
  nlohmann::json out;
  out["format"] = "perfuse chart samples 1";
  out["photo"] = samples.photo;
  out["chart"] = samples.chart;
  out["width"] = samples.width;
  out["height"] = samples.height;
  out["points"] = nlohmann::json::array();
  for (const Point2& p : samples.points)
    out["points"].push_back({p.x, p.y});
  out["mask_fraction"] = samples.mask_fraction;
  out["saturation_level"] = samples.saturation_level;
  out["patches"] = nlohmann::json::array();
  for (const PatchSample& s : samples.patches)
    out["patches"].push_back({{"patch", s.patch + 1},
                              {"name", s.name},
                              {"centre", {s.centre.x, s.centre.y}},
                              {"rgb", s.rgb},
                              {"spread", s.spread},
                              {"uncertainty", s.uncertainty},
                              {"pixels", s.pixels},
                              {"saturated_pixels", s.saturated_pixels}});
  return out.dump(2) + "\n";
}

ChartSamples parse_samples_json(const std::string& text, const std::string& origin) {
  // A whole-number field in [0, INT_MAX - 1]: nlohmann's get<int> of 1e300 or of 2^40 does not survive the
  // cast, and patch - 1 of INT_MIN overflows (UBSan, tests/fuzz/chart_samples_fuzz).
  const auto count = [&](const nlohmann::json& value, const char* key) {
    if (!value.is_number_integer() || value.get<long long>() < 0 || value.get<long long>() >= INT_MAX)
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: \"{}\" must be a whole number 0 … {}, got {}",
                                                           origin, key, INT_MAX - 1, value.dump()));
    return static_cast<int>(value.get<long long>());
  };
  try {
    const nlohmann::json in = nlohmann::json::parse(text);
    if (in.value("format", "") != "perfuse chart samples 1")
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: expected samples written by 'perfuse chart sample' (format 'perfuse chart "
                              "samples 1')",
                              origin));
    ChartSamples samples;
    samples.photo = in.value("photo", "");
    samples.chart = in.value("chart", "");
    samples.width = count(in.at("width"), "width");
    samples.height = count(in.at("height"), "height");
    for (int i = 0; i < 4; ++i)
      samples.points[i] = {in.at("points").at(i).at(0), in.at("points").at(i).at(1)};
    samples.mask_fraction = in.at("mask_fraction");
    samples.saturation_level = in.at("saturation_level");
    for (const auto& patch : in.at("patches")) {
      PatchSample s;
      s.patch = count(patch.at("patch"), "patch") - 1;
      s.name = patch.value("name", "");
      s.centre = {patch.at("centre").at(0), patch.at("centre").at(1)};
      s.rgb = patch.at("rgb").get<std::array<double, 3>>();
      s.spread = patch.at("spread").get<std::array<double, 3>>();
      s.pixels = count(patch.at("pixels"), "pixels");
      s.saturated_pixels = count(patch.at("saturated_pixels"), "saturated_pixels");
      // Absent in samples written before it: the scatter of the mean alone.
      if (patch.contains("uncertainty")) {
        s.uncertainty = patch.at("uncertainty").get<std::array<double, 3>>();
      } else {
        for (int k = 0; k < 3; ++k)
          s.uncertainty[k] = s.pixels > 0 ? s.spread[k] / std::sqrt(static_cast<double>(s.pixels)) : 0.0;
      }
      if (s.patch != static_cast<int>(samples.patches.size()))
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: patch {} is out of order (expected patch {})", origin, s.patch + 1,
                                samples.patches.size() + 1));
      samples.patches.push_back(s);
    }
    return samples;
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: malformed samples JSON ({})", origin, e.what()));
  }
}

std::array<Point2, 4> parse_points(const std::string& text) {
  std::vector<double> numbers;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    char* end = nullptr;
    const double value = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(value))
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--points: '{}' is not a number", item));
    numbers.push_back(value);
  }
  if (numbers.size() != 8)
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("--points: expected 8 numbers x1,y1,...,x4,y4 (top-left, top-right, bottom-right, "
                    "bottom-left patch centres), got {}",
                    numbers.size()));
  std::array<Point2, 4> points;
  for (int i = 0; i < 4; ++i)
    points[i] = {numbers[2 * i], numbers[2 * i + 1]};
  return points;
}

}  // namespace perfuse::capture
