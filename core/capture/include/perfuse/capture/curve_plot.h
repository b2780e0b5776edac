// perfuse/capture/curve_plot.h — a line plot of spectral curves as an RGB Map (for PNG): axes with ticks
// and numbers, a title, a legend; true curves solid, recovered curves dashed (thesis Fig 3.7b–3.11).
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "perfuse/image/map.h"
#include "perfuse/spectral/spectrum.h"

namespace perfuse::capture {

struct PlotSeries {
  spectral::Spectrum curve;
  std::string label;            // legend text (letters, digits, " .,:+-=()/_%")
  std::array<float, 3> colour;  // linear RGB in [0, 1]
  bool dashed = false;
};

// All series on one grid. x: wavelength in nm, ticks every 50 nm; y: the values, 0 to 1.1 × the largest.
// Throws Error(kInvalidArgument) for no series or series on different grids.
image::Map plot_curves(const std::vector<PlotSeries>& series, const std::string& title,
                       const std::string& y_label = "RELATIVE SENSITIVITY", int width = 720,
                       int height = 420);

// Draws `text` (the legend alphabet above, upper case) into an RGB map with the plots' 3 × 5 font at 2×,
// top-left at (x, y); returns its width in pixels. For figure labels elsewhere (inversion heatmaps).
int draw_text(image::Map& rgb, int x, int y, const std::string& text, const std::array<float, 3>& colour);
// The width in pixels draw_text would draw `text` at (characters outside the alphabet are skipped).
int text_width(const std::string& text);

// A false-colour map of a field over a chart's patch grid (the irradiance of docs/science.md §2.1) with a
// scale bar: field(x, y) in patches (x = column + ½ at a patch centre), each patch outlined and labelled with
// its value from patch_values (row by row), the `marked` patches (the neutral ones) outlined thick in white.
// Throws Error(kInvalidArgument) when patch_values (or a non-empty marked) is not rows × columns long.
image::Map plot_chart_field(int rows, int columns, const std::function<double(double, double)>& field,
                            const std::vector<double>& patch_values, const std::vector<bool>& marked,
                            const std::string& title, const std::string& scale_label = "IRRADIANCE",
                            int cell = 80);

}  // namespace perfuse::capture
