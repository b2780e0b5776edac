// inversion_plots.cpp — previews, error heatmaps and the metamerism picture (docs/science.md §3); the
// contract is in perfuse/capture/inversion_plots.h.
#include "perfuse/capture/inversion_plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/capture/curve_plot.h"

namespace perfuse::capture {

namespace {

using Colour = std::array<float, 3>;
const Colour kWhite = {1, 1, 1}, kBlack = {0, 0, 0}, kMagenta = {1, 0, 1}, kGrey = {0.5f, 0.5f, 0.5f};

void put(image::Map& map, int x, int y, const Colour& colour) {
  if (x < 0 || y < 0 || x >= map.width() || y >= map.height()) return;
  for (int c = 0; c < 3; ++c)
    map.at(x, y, c) = colour[c];
}

image::Map canvas(int width, int height, const Colour& background) {
  image::Map map(width, height, {"R", "G", "B"});
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      put(map, x, y, background);
  map.set_color_space("Raw");
  return map;
}

void fill_triangle(image::Map& map, const std::array<std::array<double, 2>, 3>& t, const Colour& colour) {
  const double lx = std::min({t[0][0], t[1][0], t[2][0]}), hx = std::max({t[0][0], t[1][0], t[2][0]});
  const double ly = std::min({t[0][1], t[1][1], t[2][1]}), hy = std::max({t[0][1], t[1][1], t[2][1]});
  const auto edge = [](const std::array<double, 2>& a, const std::array<double, 2>& b, double x, double y) {
    return (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
  };
  const double area = edge(t[0], t[1], t[2][0], t[2][1]);
  for (int y = static_cast<int>(std::floor(ly)); y <= static_cast<int>(std::ceil(hy)); ++y)
    for (int x = static_cast<int>(std::floor(lx)); x <= static_cast<int>(std::ceil(hx)); ++x) {
      const double px = x + 0.5, py = y + 0.5;
      const double a = edge(t[1], t[2], px, py), b = edge(t[2], t[0], px, py), c = edge(t[0], t[1], px, py);
      if ((area > 0 && a >= 0 && b >= 0 && c >= 0) || (area < 0 && a <= 0 && b <= 0 && c <= 0))
        put(map, x, y, colour);
    }
  // Thin triangles still show.
  for (const auto& v : t)
    put(map, static_cast<int>(v[0]), static_cast<int>(v[1]), colour);
}

// The colour a table cell has in every panel of the metamerism picture: melanin → red, haemoglobin → green.
Colour cell_colour(double m, double h, int M, int H) {
  return {static_cast<float>(0.15 + 0.85 * m / (M - 1)), static_cast<float>(0.15 + 0.85 * h / (H - 1)),
          0.45f};
}

void frame(image::Map& map, int x0, int y0, int size, const std::string& title) {
  for (int k = 0; k <= size; ++k) {
    put(map, x0 + k, y0, kBlack), put(map, x0 + k, y0 + size, kBlack);
    put(map, x0, y0 + k, kBlack), put(map, x0 + size, y0 + k, kBlack);
  }
  draw_text(map, x0, y0 - 16, title, kBlack);
}

}  // namespace

std::array<float, 3> viridis(double t) {
  static const float anchors[9][3] = {
      {0.267f, 0.005f, 0.329f}, {0.282f, 0.156f, 0.470f}, {0.244f, 0.289f, 0.538f},
      {0.190f, 0.407f, 0.556f}, {0.149f, 0.512f, 0.558f}, {0.122f, 0.619f, 0.537f},
      {0.208f, 0.718f, 0.473f}, {0.478f, 0.821f, 0.318f}, {0.993f, 0.906f, 0.144f}};
  const double x = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * 8;
  const int i = std::min(static_cast<int>(x), 7);
  const float s = static_cast<float>(x - i);
  return {anchors[i][0] * (1 - s) + anchors[i + 1][0] * s, anchors[i][1] * (1 - s) + anchors[i + 1][1] * s,
          anchors[i][2] * (1 - s) + anchors[i + 1][2] * s};
}

image::Map false_colour(const image::Map& values, int channel, double low, double high, bool logarithmic) {
  if (channel < 0 || channel >= values.channels())
    throw Error(ErrorCode::kChannelNotFound, fmt::format("false_colour: no channel {}", channel));
  if (!(high > low) || (logarithmic && !(low > 0)))
    throw Error(ErrorCode::kInvalidArgument, fmt::format("false_colour: bad range {}..{}", low, high));
  image::Map out = canvas(values.width(), values.height(), kBlack);
  const double span = logarithmic ? std::log(high / low) : high - low;
  const float* v = values.plane(channel);
  for (int y = 0; y < values.height(); ++y)
    for (int x = 0; x < values.width(); ++x) {
      const double value = v[std::size_t(y) * values.width() + x];
      if (!std::isfinite(value)) continue;
      const double t = logarithmic ? std::log(std::max(value, low) / low) / span : (value - low) / span;
      put(out, x, y, viridis(t));
    }
  return out;
}

image::Map with_key(const image::Map& picture, const ColourKey& key) {
  if (picture.channels() != 3) throw Error(ErrorCode::kInvalidArgument, "with_key: expected an RGB picture");
  constexpr int kBar = 14, kText = 10, kGap = 4, kMargin = 6;
  const int bar_width = std::max(picture.width(), 240);
  const int rows = 1 + (key.swatches.empty() ? 0 : 1);  // label line, then the swatches line
  const int key_height = kMargin + kBar + kGap + kText + rows * (kGap + kText) + kMargin;
  // The font advances 8 px a glyph: the canvas is as wide as the longest line of the key.
  int swatches_width = 0;
  for (const auto& swatch : key.swatches)
    swatches_width += kText + 4 + 8 * static_cast<int>(swatch.second.size()) + 12;
  const int text_width = std::max<int>(8 * static_cast<int>(key.label.size()), swatches_width);
  const int width = std::max({picture.width(), bar_width + 2 * kMargin, text_width + 2 * kMargin});
  image::Map out = canvas(width, picture.height() + key_height, kWhite);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < picture.height(); ++y)
      for (int x = 0; x < picture.width(); ++x)
        out.at(x, y, c) = picture.at(x, y, c);
  for (int x = 0; x < width; ++x)  // where the picture ends
    put(out, x, picture.height(), kGrey);
  const int x0 = kMargin, y0 = picture.height() + kMargin;
  for (int x = 0; x < bar_width; ++x) {
    const std::array<float, 3> colour = key.ramp(bar_width > 1 ? double(x) / (bar_width - 1) : 0.0);
    for (int y = 0; y < kBar; ++y)
      put(out, x0 + x, y0 + y, colour);
  }
  int y = y0 + kBar + kGap;
  for (const auto& [t, text] : key.ticks) {
    const int width = 8 * static_cast<int>(text.size());  // the font: 4 px a glyph at 2x
    const int centre = x0 + static_cast<int>(std::lround(std::clamp(t, 0.0, 1.0) * (bar_width - 1)));
    const int left = std::clamp(centre - width / 2, x0, x0 + bar_width - width);
    for (int k = 0; k < kGap; ++k)
      put(out, centre, y0 + kBar + k - kGap / 2, kBlack);
    draw_text(out, left, y, text, kBlack);
  }
  y += kText + kGap;
  draw_text(out, x0, y, key.label, kBlack);
  if (!key.swatches.empty()) {
    y += kText + kGap;
    int x = x0;
    for (const auto& [colour, text] : key.swatches) {
      for (int dy = 0; dy < kText; ++dy)
        for (int dx = 0; dx < kText; ++dx)
          put(out, x + dx, y + dy, colour);
      x += kText + 4;
      x += draw_text(out, x, y, text, kBlack) + 12;
    }
  }
  return out;
}

image::Map error_heatmap(const image::Map& values, double top, const std::string& title, int size) {
  const int bar = 16, label = 56, margin = 24;
  image::Map out = canvas(size + bar + label + 2 * 8, size + margin + 8, kWhite);
  const int x0 = 4, y0 = margin;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int m = std::min(values.width() - 1, x * values.width() / size);
      const int h = std::min(values.height() - 1, (size - 1 - y) * values.height() / size);  // y up
      const float v = values.at(m, h, 0);
      put(out, x0 + x, y0 + y, std::isfinite(v) ? viridis(top > 0 ? v / top : 0) : kGrey);
    }
  const int bx = x0 + size + 8;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < bar; ++x)
      put(out, bx + x, y0 + y, viridis(1.0 - static_cast<double>(y) / (size - 1)));
  draw_text(out, bx + bar + 4, y0, fmt::format("{:.2G}", top), kBlack);
  draw_text(out, bx + bar + 4, y0 + size - 10, "0", kBlack);
  draw_text(out, x0, 4, title, kBlack);
  return out;
}

namespace {

// What the three panels of metamerism_picture draw: the table's M x H grid mesh (triangles of grid
// point indices p = h M + m, folded per triangle) into `out`, panels S pixels square.
struct MetamerPanels {
  image::Map& out;
  const NormalisedSkinTable& table;
  const std::vector<std::array<int, 3>>& triangles;
  const std::vector<bool>& folded;
  int M, H, S;

  // Points xy scaled uniformly from their box [lx, hx] x [ly, hy] into the panel at (x0, y0), y up.
  std::vector<std::array<double, 2>> place(const std::vector<std::array<double, 2>>& xy, double lx, double hx,
                                           double ly, double hy, int x0, int y0) const {
    const double scale = (S - 8) / std::max({hx - lx, hy - ly, 1e-300});
    std::vector<std::array<double, 2>> out_xy(xy.size());
    for (std::size_t p = 0; p < xy.size(); ++p)
      out_xy[p] = {x0 + 4 + (xy[p][0] - lx) * scale, y0 + S - 4 - (xy[p][1] - ly) * scale};
    return out_xy;
  }

  // Every triangle at its grid points' screen positions, coloured by its first point's cell (folded:
  // magenta); the folded ones last, on top, when `folds_on_top`.
  void fill(const std::vector<std::array<double, 2>>& screen, bool folds_on_top) const {
    for (int pass = 0; pass < (folds_on_top ? 2 : 1); ++pass)
      for (std::size_t t = 0; t < triangles.size(); ++t) {
        if (folds_on_top && folded[t] != (pass == 1)) continue;
        const int p = triangles[t][0];
        fill_triangle(out, {screen[triangles[t][0]], screen[triangles[t][1]], screen[triangles[t][2]]},
                      folded[t] ? kMagenta : cell_colour(p % M, p / M, M, H));
      }
  }
};

// (a) The (melanin, haemoglobin) grid at (x0, y0), each triangle coloured by its mean cell.
void draw_grid_panel(const MetamerPanels& panels, int x0, int y0) {
  const int M = panels.M, H = panels.H, S = panels.S;
  for (std::size_t t = 0; t < panels.triangles.size(); ++t) {
    std::array<std::array<double, 2>, 3> corners;
    double mean_m = 0, mean_h = 0;
    for (int c = 0; c < 3; ++c) {
      const int p = panels.triangles[t][c];
      corners[c] = {x0 + (p % M + 0.5) * S / M, y0 + S - (p / M + 0.5) * S / H};
      mean_m += (p % M) / 3.0, mean_h += (p / M) / 3.0;
    }
    fill_triangle(panels.out, corners, panels.folded[t] ? kMagenta : cell_colour(mean_m, mean_h, M, H));
  }
  frame(panels.out, x0, y0, S, "(A) MELANIN X, HAEMOGLOBIN Y");
}

// (b) The RGB manifold at (x0, y0): an orthographic view from (1, 0.6, 0.35) with blue up.
void draw_rgb_panel(const MetamerPanels& panels, int x0, int y0) {
  std::array<double, 3> view = {1, 0.6, 0.35};
  const double vl = std::sqrt(view[0] * view[0] + view[1] * view[1] + view[2] * view[2]);
  for (double& v : view)
    v /= vl;
  // Screen axes: u = normalise(up × view)... with up = blue.
  const std::array<double, 3> up = {0, 0, 1};
  std::array<double, 3> u = {up[1] * view[2] - up[2] * view[1], up[2] * view[0] - up[0] * view[2],
                             up[0] * view[1] - up[1] * view[0]};
  const double ul = std::hypot(u[0], u[1], u[2]);
  for (double& v : u)
    v /= ul;
  const std::array<double, 3> w = {view[1] * u[2] - view[2] * u[1], view[2] * u[0] - view[0] * u[2],
                                   view[0] * u[1] - view[1] * u[0]};
  const std::size_t count = panels.table.points().size();
  std::vector<std::array<double, 2>> screen(count);
  double lo_u = INFINITY, hi_u = -INFINITY, lo_w = INFINITY, hi_w = -INFINITY;
  for (std::size_t p = 0; p < count; ++p) {
    const auto k = panels.table.rgb(static_cast<double>(p % panels.M), static_cast<double>(p / panels.M));
    screen[p] = {k[0] * u[0] + k[1] * u[1] + k[2] * u[2], k[0] * w[0] + k[1] * w[1] + k[2] * w[2]};
    lo_u = std::min(lo_u, screen[p][0]), hi_u = std::max(hi_u, screen[p][0]);
    lo_w = std::min(lo_w, screen[p][1]), hi_w = std::max(hi_w, screen[p][1]);
  }
  panels.fill(panels.place(screen, lo_u, hi_u, lo_w, hi_w, x0, y0), false);
  frame(panels.out, x0, y0, panels.S, "(B) RGB MANIFOLD");
}

// (c) The normalised mesh at (x0, y0), folds on top.
void draw_normalised_panel(const MetamerPanels& panels, int x0, int y0) {
  const auto& points = panels.table.points();
  double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
  for (const auto& p : points) {
    lx = std::min(lx, p[0]), hx = std::max(hx, p[0]);
    ly = std::min(ly, p[1]), hy = std::max(hy, p[1]);
  }
  panels.fill(panels.place(points, lx, hx, ly, hy, x0, y0), true);
  frame(panels.out, x0, y0, panels.S,
        panels.table.normalisation() == Normalisation::kCotton ? "(C) COTTON G/R, B/R"
                                                               : "(C) SPHERICAL (TANGENT PLANE)");
}

}  // namespace

image::Map metamerism_picture(const SkinInverse& inverse, int panel_size) {
  const NormalisedSkinTable& table = inverse.table();
  const int pad = 28, S = panel_size;
  image::Map out = canvas(3 * S + 4 * pad, S + 2 * pad, kWhite);
  const MetamerPanels panels{out,
                             table,
                             inverse.mesh_triangles(),
                             inverse.folded_triangles(),
                             table.melanin_count(),
                             table.haemoglobin_count(),
                             S};
  draw_grid_panel(panels, pad, pad);
  draw_rgb_panel(panels, 2 * pad + S, pad);
  draw_normalised_panel(panels, 3 * pad + 2 * S, pad);
  draw_text(out, pad, S + pad + 8, "MAGENTA: FOLDED (METAMERS)", kBlack);
  return out;
}

image::Map side_by_side(const std::vector<image::Map>& panels, int gap) {
  int width = 0, height = 0;
  for (const auto& p : panels)
    width += p.width() + gap, height = std::max(height, p.height());
  image::Map out = canvas(std::max(1, width - gap), std::max(1, height), kWhite);
  int x0 = 0;
  for (const auto& p : panels) {
    for (int y = 0; y < p.height(); ++y)
      for (int x = 0; x < p.width(); ++x)
        for (int c = 0; c < 3; ++c)
          out.at(x0 + x, y, c) = p.at(x, y, std::min(c, p.channels() - 1));
    x0 += p.width() + gap;
  }
  return out;
}

}  // namespace perfuse::capture
