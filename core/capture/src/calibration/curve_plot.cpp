// Line plots of spectral curves with a 3 × 5 pixel font drawn at 2×: no plotting dependency.
#include "perfuse/capture/curve_plot.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <map>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

const std::map<char, std::array<const char*, 5>>& glyphs() {
  static const std::map<char, std::array<const char*, 5>> table = {
      {'0', {"111", "101", "101", "101", "111"}}, {'1', {"010", "110", "010", "010", "111"}},
      {'2', {"111", "001", "111", "100", "111"}}, {'3', {"111", "001", "111", "001", "111"}},
      {'4', {"101", "101", "111", "001", "001"}}, {'5', {"111", "100", "111", "001", "111"}},
      {'6', {"111", "100", "111", "101", "111"}}, {'7', {"111", "001", "001", "001", "001"}},
      {'8', {"111", "101", "111", "101", "111"}}, {'9', {"111", "101", "111", "001", "111"}},
      {'.', {"000", "000", "000", "000", "010"}}, {',', {"000", "000", "000", "010", "100"}},
      {':', {"000", "010", "000", "010", "000"}}, {'-', {"000", "000", "111", "000", "000"}},
      {'+', {"000", "010", "111", "010", "000"}}, {'=', {"000", "111", "000", "111", "000"}},
      {'(', {"010", "100", "100", "100", "010"}}, {')', {"010", "001", "001", "001", "010"}},
      {'/', {"001", "001", "010", "100", "100"}}, {' ', {"000", "000", "000", "000", "000"}},
      {'_', {"000", "000", "000", "000", "111"}}, {'%', {"101", "001", "010", "100", "101"}},
      {'A', {"010", "101", "111", "101", "101"}}, {'B', {"110", "101", "110", "101", "110"}},
      {'C', {"111", "100", "100", "100", "111"}}, {'D', {"110", "101", "101", "101", "110"}},
      {'E', {"111", "100", "110", "100", "111"}}, {'F', {"111", "100", "110", "100", "100"}},
      {'G', {"111", "100", "101", "101", "111"}}, {'H', {"101", "101", "111", "101", "101"}},
      {'I', {"111", "010", "010", "010", "111"}}, {'J', {"001", "001", "001", "101", "111"}},
      {'K', {"101", "101", "110", "101", "101"}}, {'L', {"100", "100", "100", "100", "111"}},
      {'M', {"101", "111", "111", "101", "101"}}, {'N', {"111", "101", "101", "101", "101"}},
      {'O', {"111", "101", "101", "101", "111"}}, {'P', {"111", "101", "111", "100", "100"}},
      {'Q', {"111", "101", "101", "111", "001"}}, {'R', {"110", "101", "110", "101", "101"}},
      {'S', {"111", "100", "111", "001", "111"}}, {'T', {"111", "010", "010", "010", "010"}},
      {'U', {"101", "101", "101", "101", "111"}}, {'V', {"101", "101", "101", "101", "010"}},
      {'W', {"101", "101", "111", "111", "101"}}, {'X', {"101", "101", "010", "101", "101"}},
      {'Y', {"101", "101", "010", "010", "010"}}, {'Z', {"111", "001", "010", "100", "111"}},
  };
  return table;
}

struct Canvas {
  image::Map& map;
  void pixel(int x, int y, const std::array<float, 3>& colour) {
    if (x < 0 || y < 0 || x >= map.width() || y >= map.height()) return;
    for (int c = 0; c < 3; ++c)
      map.at(x, y, c) = colour[c];
  }
  void line(double x0, double y0, double x1, double y1, const std::array<float, 3>& colour, int thickness = 1,
            bool dashed = false) {
    const int steps = std::max(1, static_cast<int>(std::ceil(std::hypot(x1 - x0, y1 - y0) * 2)));
    for (int s = 0; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const double x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
      if (dashed && static_cast<int>(std::floor((x + y) / 6)) % 2) continue;
      for (int dy = 0; dy < thickness; ++dy)
        for (int dx = 0; dx < thickness; ++dx)
          pixel(static_cast<int>(x) + dx, static_cast<int>(y) + dy, colour);
    }
  }
  // Text at 2×; returns its width in pixels.
  int text(int x, int y, const std::string& text, const std::array<float, 3>& colour,
           bool measure_only = false) {
    int pen = x;
    for (char raw : text) {
      const auto found = glyphs().find(static_cast<char>(std::toupper(static_cast<unsigned char>(raw))));
      if (found == glyphs().end()) continue;
      if (!measure_only)
        for (int r = 0; r < 5; ++r)
          for (int c = 0; c < 3; ++c)
            if (found->second[r][c] == '1')
              for (int d = 0; d < 4; ++d)
                pixel(pen + 2 * c + d % 2, y + 2 * r + d / 2, colour);
      pen += 8;
    }
    return pen - x;
  }
};

}  // namespace

image::Map plot_curves(const std::vector<PlotSeries>& series, const std::string& title,
                       const std::string& y_label, int width, int height) {
  if (series.empty()) throw Error(ErrorCode::kInvalidArgument, "plot: no curves");
  const spectral::WavelengthGrid& grid = series.front().curve.grid();
  double top_value = 0;
  for (const PlotSeries& s : series) {
    if (s.curve.grid() != grid) throw Error(ErrorCode::kInvalidArgument, "plot: curves on different grids");
    top_value = std::max(top_value, s.curve.max_value());
  }
  top_value = top_value > 0 ? 1.1 * top_value : 1.0;
  image::Map map(width, height, {"R", "G", "B"}, 1.0f);
  map.set_color_space("Raw");
  Canvas canvas{map};
  const std::array<float, 3> black{0, 0, 0}, grey{0.8f, 0.8f, 0.8f};
  const int left = 70, right = width - 190, top = 40, bottom = height - 60;
  auto to_x = [&](double nm) {
    return left + (nm - grid.first_nm()) / (grid.last_nm() - grid.first_nm()) * (right - left);
  };
  auto to_y = [&](double v) { return bottom - v / top_value * (bottom - top); };
  // Grid lines, axes, ticks and their numbers.
  const double first_tick = std::ceil(grid.first_nm() / 50) * 50;
  for (double nm = first_tick; nm <= grid.last_nm() + 1e-9; nm += 50) {
    canvas.line(to_x(nm), top, to_x(nm), bottom, grey);
    const std::string label = fmt::format("{:.0f}", nm);
    canvas.text(static_cast<int>(to_x(nm)) - canvas.text(0, 0, label, black, true) / 2, bottom + 8, label,
                black);
  }
  // A round tick step: 1, 2, 2.5 or 5 × 10^k, about four ticks.
  const double raw_step = top_value / 4, magnitude = std::pow(10.0, std::floor(std::log10(raw_step)));
  double y_step = 5 * magnitude;
  for (double factor : {1.0, 2.0, 2.5, 5.0})
    if (factor * magnitude >= raw_step) {
      y_step = factor * magnitude;
      break;
    }
  for (int k = 0; k * y_step <= top_value + 1e-12; ++k) {
    const double v = k * y_step;
    canvas.line(left, to_y(v), right, to_y(v), grey);
    const std::string label = fmt::format("{:.2g}", v);
    canvas.text(left - 8 - canvas.text(0, 0, label, black, true), static_cast<int>(to_y(v)) - 5, label,
                black);
  }
  canvas.line(left, top, left, bottom, black, 2);
  canvas.line(left, bottom, right, bottom, black, 2);
  const std::string x_label = "WAVELENGTH (NM)";
  canvas.text((left + right) / 2 - canvas.text(0, 0, x_label, black, true) / 2, bottom + 30, x_label, black);
  canvas.text(left, top - 16, y_label, black);
  canvas.text(left + (right - left) / 2 - canvas.text(0, 0, title, black, true) / 2, 8, title, black);
  // Curves and legend.
  for (std::size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    for (int k = 0; k + 1 < grid.size(); ++k)
      canvas.line(to_x(grid.nm(k)), to_y(s.curve[k]), to_x(grid.nm(k + 1)), to_y(s.curve[k + 1]), s.colour, 2,
                  s.dashed);
    const int legend_y = top + 10 + 22 * static_cast<int>(i);
    canvas.line(right + 15, legend_y + 4, right + 45, legend_y + 4, s.colour, 2, s.dashed);
    canvas.text(right + 52, legend_y, s.label, black);
  }
  return map;
}

int draw_text(image::Map& rgb, int x, int y, const std::string& text, const std::array<float, 3>& colour) {
  if (rgb.channels() < 3) throw Error(ErrorCode::kInvalidArgument, "draw_text: needs an RGB map");
  return Canvas{rgb}.text(x, y, text, colour);
}

int text_width(const std::string& text) {
  int width = 0;
  for (char raw : text)
    if (glyphs().count(static_cast<char>(std::toupper(static_cast<unsigned char>(raw))))) width += 8;
  return width;
}

namespace {

// Viridis at 9 stops (display values: the plots are written as they are, colour space "Raw").
std::array<float, 3> false_colour(double t) {
  static const double stops[9][3] = {{0.267, 0.005, 0.329}, {0.279, 0.175, 0.483}, {0.230, 0.322, 0.546},
                                     {0.173, 0.449, 0.558}, {0.128, 0.567, 0.551}, {0.153, 0.683, 0.503},
                                     {0.369, 0.789, 0.383}, {0.678, 0.864, 0.190}, {0.993, 0.906, 0.144}};
  t = std::clamp(t, 0.0, 1.0) * 8;
  const int k = std::min(7, static_cast<int>(t));
  const double f = t - k;
  std::array<float, 3> colour{};
  for (int c = 0; c < 3; ++c) {
    const double v = stops[k][c] + f * (stops[k + 1][c] - stops[k][c]);
    colour[c] = static_cast<float>(v);
  }
  return colour;
}

}  // namespace

image::Map plot_chart_field(int rows, int columns, const std::function<double(double, double)>& field,
                            const std::vector<double>& patch_values, const std::vector<bool>& marked,
                            const std::string& title, const std::string& scale_label, int cell) {
  if (rows < 1 || columns < 1 || static_cast<int>(patch_values.size()) != rows * columns ||
      (!marked.empty() && marked.size() != patch_values.size()))
    throw Error(ErrorCode::kInvalidArgument, fmt::format("plot: expected {} x {} patch values, got {}", rows,
                                                         columns, patch_values.size()));
  cell = std::max(cell, 48);
  const int left = 60, top = 40, map_width = columns * cell, map_height = rows * cell;
  const int bar_left = left + map_width + 30, bar_width = 24;
  const int label_width = 8 * static_cast<int>(scale_label.size());
  const int width = std::max(bar_left + bar_width + 110, bar_left + bar_width / 2 + label_width / 2 + 10);
  const int height = top + map_height + 70;
  image::Map map(width, height, {"R", "G", "B"}, 1.0f);
  map.set_color_space("Raw");
  Canvas canvas{map};
  const std::array<float, 3> black{0, 0, 0}, white{1, 1, 1};
  // The value range: the field over the map and the patch values, widened to at least ±0.5 % of the mean.
  double low = *std::min_element(patch_values.begin(), patch_values.end());
  double high = *std::max_element(patch_values.begin(), patch_values.end());
  for (int y = 0; y < map_height; y += 4)
    for (int x = 0; x < map_width; x += 4) {
      const double v = field((x + 0.5) / cell, (y + 0.5) / cell);
      low = std::min(low, v), high = std::max(high, v);
    }
  const double middle = 0.5 * (low + high), half = std::max(0.5 * (high - low), 0.005 * std::abs(middle));
  low = middle - half, high = middle + half;
  auto normalised = [&](double v) { return (v - low) / (high - low); };
  for (int y = 0; y < map_height; ++y)
    for (int x = 0; x < map_width; ++x)
      canvas.pixel(left + x, top + y, false_colour(normalised(field((x + 0.5) / cell, (y + 0.5) / cell))));
  // Patch outlines (thick white for the marked ones), values, row and column numbers.
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const int p = r * columns + c, x0 = left + c * cell, y0 = top + r * cell;
      const bool mark = !marked.empty() && marked[p];
      const int inset = mark ? 4 : 1;
      const std::array<float, 3> outline = mark ? white : std::array<float, 3>{0.3f, 0.3f, 0.3f};
      canvas.line(x0 + inset, y0 + inset, x0 + cell - inset, y0 + inset, outline, mark ? 2 : 1);
      canvas.line(x0 + cell - inset, y0 + inset, x0 + cell - inset, y0 + cell - inset, outline, mark ? 2 : 1);
      canvas.line(x0 + inset, y0 + cell - inset, x0 + cell - inset, y0 + cell - inset, outline, mark ? 2 : 1);
      canvas.line(x0 + inset, y0 + inset, x0 + inset, y0 + cell - inset, outline, mark ? 2 : 1);
      const std::string label = fmt::format("{:.3f}", patch_values[p]);
      const std::array<float, 3> ink = normalised(patch_values[p]) > 0.6 ? black : white;
      canvas.text(x0 + cell / 2 - canvas.text(0, 0, label, ink, true) / 2, y0 + cell / 2 - 5, label, ink);
    }
  for (int c = 0; c < columns; ++c) {
    const std::string label = std::to_string(c + 1);
    canvas.text(left + c * cell + cell / 2 - canvas.text(0, 0, label, black, true) / 2, top + map_height + 8,
                label, black);
  }
  for (int r = 0; r < rows; ++r) {
    const std::string label = std::to_string(r + 1);
    canvas.text(left - 12 - canvas.text(0, 0, label, black, true), top + r * cell + cell / 2 - 5, label,
                black);
  }
  const std::string x_label = "CHART COLUMN";
  canvas.text(left + map_width / 2 - canvas.text(0, 0, x_label, black, true) / 2, top + map_height + 30,
              x_label, black);
  canvas.text(4, top - 16, "ROW", black);
  canvas.text(left + map_width / 2 - canvas.text(0, 0, title, black, true) / 2, 8, title, black);
  // Scale bar with five ticks.
  for (int y = 0; y < map_height; ++y)
    for (int x = 0; x < bar_width; ++x)
      canvas.pixel(bar_left + x, top + y, false_colour(1.0 - static_cast<double>(y) / (map_height - 1)));
  canvas.line(bar_left, top, bar_left + bar_width, top, black);
  canvas.line(bar_left, top + map_height, bar_left + bar_width, top + map_height, black);
  canvas.line(bar_left, top, bar_left, top + map_height, black);
  canvas.line(bar_left + bar_width, top, bar_left + bar_width, top + map_height, black);
  for (int k = 0; k <= 4; ++k) {
    const double v = low + (high - low) * k / 4;
    const int y = top + map_height - static_cast<int>(std::lround(static_cast<double>(map_height) * k / 4));
    canvas.line(bar_left + bar_width, y, bar_left + bar_width + 6, y, black);
    canvas.text(bar_left + bar_width + 10, y - 5, fmt::format("{:.3f}", v), black);
  }
  canvas.text(bar_left + bar_width / 2 - label_width / 2, top + map_height + 30, scale_label, black);
  return map;
}

}  // namespace perfuse::capture
