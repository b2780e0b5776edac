// perfuse/capture/inversion_plots.h — pictures of chromophore inversion (docs/science.md §3): false-colour
// previews of melanin / haemoglobin maps, relative-error heatmaps over (melanin, haemoglobin) with a colour
// bar (thesis Fig 3.12, 3.14–3.17), and the skin manifold in RGB and normalised space with its folds (Fig
// 3.13). Every picture is a linear RGB Map for an 8-bit PNG.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

// A perceptual blue → yellow colour ramp (viridis, 9 anchors), t in [0, 1] (clamped), linear RGB.
std::array<float, 3> viridis(double t);

// Channel `channel` of `values` in false colour: `low` → dark blue, `high` → yellow, on a log scale when
// `logarithmic` (then low > 0); NaN → black.
image::Map false_colour(const image::Map& values, int channel, double low, double high, bool logarithmic);

// A heatmap panel: `values` (one channel, x = melanin index, y = haemoglobin index, drawn with y up)
// scaled to `size` × `size` pixels, coloured 0 → `top`, a colour bar, and `title` above.
image::Map error_heatmap(const image::Map& values, double top, const std::string& title, int size = 256);

// Thesis Fig 3.13 as three panels: (a) the (melanin, haemoglobin) grid coloured by the table's RGB, with
// folded cells outlined in magenta; (b) the table's RGB manifold (orthographic view of the RGB cube);
// (c) the normalised table mesh (`inverse`'s normalisation) with folded triangles in magenta.
image::Map metamerism_picture(const SkinInverse& inverse, int panel_size = 320);

// The key of a picture: its colour ramp with values, what the colours mean and in which unit.
struct ColourKey {
  std::function<std::array<float, 3>(double t)> ramp;  // t in [0, 1], left to right along the bar
  std::vector<std::pair<double, std::string>> ticks;   // (t, text) under the bar
  std::string label;  // the quantity and its unit (the font's alphabet: letters, digits, " .,:+-=()/_%")
  std::vector<std::pair<std::array<float, 3>, std::string>> swatches;  // other colours and what they mean
};

// `picture` with `key` drawn below it on white: the bar (as wide as the picture, at least 240 px), its
// ticks, the label and the swatches. The picture's pixels are unchanged, top-left; the canvas widens for
// the text where the picture is narrower. Throws Error(kInvalidArgument) for a picture that is not RGB.
image::Map with_key(const image::Map& picture, const ColourKey& key);

// Side-by-side panels (same height) into one picture.
image::Map side_by_side(const std::vector<image::Map>& panels, int gap = 8);

}  // namespace perfuse::capture
