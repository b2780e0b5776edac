// perfuse/capture/chart.h — a colour chart: its layout (rows × columns, which patches are neutral) and
// the reference reflectance spectrum of every patch on a wavelength grid (docs/science.md §2.1).
//
// Sources of a chart: "colorchecker24" (built in: Ohta 1997 / ISO 17321-1, core/data/charts/), a CSV
// file (`wavelength_nm` then one column per patch, '#' comment lines; optional header lines
// "# rows: R", "# columns: C", "# neutral: 1-based patch numbers"), or a CGATS / IT8 text file with
// SPECTRAL_NM / SPECTRAL_* fields (one set per patch). Patches are numbered row by row from the top left.
// A chart whose wavelengths do not include the grid's is resampled linearly and `resampling_note` says
// so (a 5 nm table read onto a 10 nm grid is exact and has no note).
// Bad input throws perfuse::Error naming the file, the patch and what was expected.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/spectral/spectrum.h"

namespace perfuse::capture {

struct Chart {
  std::string name;                              // "colorchecker24", or the file's stem
  std::string origin;                            // file path or "built-in colorchecker24", for messages
  std::string source;                            // citation, may be empty
  std::string resampling_note;                   // "" when the file was on the grid already
  int rows = 0, columns = 0;                     // rows × columns == patch count
  std::vector<std::string> patch_names;          // rows · columns, row by row
  std::vector<spectral::Spectrum> reflectances;  // rows · columns, on one grid, in [0, ∞)
  std::vector<int> neutral_patches;              // 0-based indices of spectrally flat patches

  int patch_count() const { return rows * columns; }
  const spectral::WavelengthGrid& grid() const { return reflectances.front().grid(); }
  // The mean reflectance of a patch over the grid: the neutral reflectance that docs/science.md §2.1 divides
  // a neutral patch's RGB length by.
  double mean_reflectance(int patch) const;
};

// The chart given as the CLI's --chart: "colorchecker24" or a path (.csv, or CGATS / IT8 .txt / .cgats /
// .it8), on `grid`. Throws Error(kFileNotFound) for a missing file and Error(kInvalidArgument) naming
// the file for a malformed one, a patch count that is not rows × columns, or a chart that does not cover
// the grid.
Chart read_chart(std::string_view chart, const spectral::WavelengthGrid& grid);

// The parsers behind read_chart; `origin` names the text in errors.
Chart parse_chart_csv(std::string_view text, const std::string& origin, const spectral::WavelengthGrid& grid);
Chart parse_chart_cgats(std::string_view text, const std::string& origin,
                        const spectral::WavelengthGrid& grid);

// The layout when a file does not give one: 4 × 6 for 24 patches, else the most nearly square
// rows × columns (rows ≤ columns) whose product is the patch count.
void chart_layout(int patch_count, int* rows, int* columns);

// Patches whose spectrum varies by less than `tolerance` (relative to its mean) over the grid.
std::vector<int> flat_patches(const std::vector<spectral::Spectrum>& reflectances, double tolerance = 0.1);

}  // namespace perfuse::capture
