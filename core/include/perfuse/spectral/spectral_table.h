// perfuse/spectral/spectral_table.h — tabulated curves on their own wavelengths (data files, camera
// curves, lights), and their explicit resampling onto a WavelengthGrid.
//
// File format (read_spectral_table): CSV, '#' lines are comments, a header row `wavelength_nm,NAME,...`,
// then one row per wavelength, strictly increasing, every value finite. The tables Perfuse carries
// (core/data/spectra/, compiled into the library) are in this format with their citation in the
// comment lines "# source: ...".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

struct SpectralTable {
  std::string origin;                        // file path or "built-in NAME", for messages
  std::string source;                        // citation ("# source:" comment), may be empty
  std::vector<double> wavelengths_nm;        // N, strictly increasing
  std::vector<std::string> column_names;     // C (without wavelength_nm)
  std::vector<std::vector<double>> columns;  // C × N

  // Index of a column by name (case-insensitive); throws Error(kInvalidArgument) listing the columns.
  int column(std::string_view name) const;
  // True when the samples are exactly the grid's wavelengths (no resampling needed).
  bool on_grid(const WavelengthGrid& grid) const;
  // Column `name` linearly interpolated onto `grid`. Throws Error(kInvalidArgument) naming the origin
  // and both ranges when the table does not cover the grid.
  Spectrum resampled(std::string_view name, const WavelengthGrid& grid) const;
  // "" when on_grid(grid), else "ORIGIN: resampled from A–B nm (N samples) to FIRST:LAST:STEP".
  std::string resampling_note(const WavelengthGrid& grid) const;
};

// Parses the CSV text of a table; `origin` names it in errors (which also give the line).
SpectralTable parse_spectral_table(std::string_view text, const std::string& origin);
// Reads a table file. Throws Error(kFileNotFound / kFileRead) for a missing or unreadable file and
// Error(kInvalidArgument) naming the file and line for malformed contents or negative / NaN values.
SpectralTable read_spectral_table(const std::filesystem::path& path);

// Tables carried by the library: "haemoglobin_molar_extinction" (oxy, deoxy; cm^-1/M; Prahl 1999),
// "cie1931_2deg_observer" (xbar, ybar, zbar; CIE 015:2018), "cie_illuminants" (A, D65; CIE 015:2018).
// Parsed once, then shared. Throws Error(kInvalidArgument) for any other name.
const SpectralTable& builtin_spectral_table(std::string_view name);

}  // namespace perfuse::spectral
