// spectral_table.cpp — tabulated curves and their resampling; the contract is in
// perfuse/spectral/spectral_table.h.
#include "perfuse/spectral/spectral_table.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/text.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <system_error>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"

namespace perfuse::spectral {

namespace detail {
// The texts of core/data/spectra/*.csv, generated from builtin_spectra.cpp.in.
extern const char* const kHaemoglobinMolarExtinction;
extern const char* const kCie1931Observer;
extern const char* const kCieIlluminants;
}  // namespace detail

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      fields.push_back(trim(field));
      field.clear();
    } else {
      field += c;
    }
  }
  fields.push_back(trim(field));
  return fields;
}

}  // namespace

int SpectralTable::column(std::string_view name) const {
  const std::string wanted = lowercase(std::string(name));
  for (std::size_t c = 0; c < column_names.size(); ++c) {
    if (lowercase(column_names[c]) == wanted) return static_cast<int>(c);
  }
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("{}: no column \"{}\" (columns: {})", origin, name, fmt::join(column_names, ", ")));
}

bool SpectralTable::on_grid(const WavelengthGrid& grid) const {
  if (static_cast<int>(wavelengths_nm.size()) != grid.size()) return false;
  for (int i = 0; i < grid.size(); ++i) {
    if (std::abs(wavelengths_nm[i] - grid.nm(i)) > 1e-6) return false;
  }
  return true;
}

Spectrum SpectralTable::resampled(std::string_view name, const WavelengthGrid& grid) const {
  const std::vector<double>& values = columns[column(name)];
  const double first = wavelengths_nm.front(), last = wavelengths_nm.back();
  if (grid.first_nm() < first - 1e-9 || grid.last_nm() > last + 1e-9) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: covers {}–{} nm, which does not cover the model's wavelengths {}–{} nm",
                            origin, first, last, grid.first_nm(), grid.last_nm()));
  }
  // Linear interpolation between the bracketing samples (exact at shared wavelengths).
  Spectrum out(grid);
  std::size_t below = 0;
  for (int i = 0; i < grid.size(); ++i) {
    const double nm = std::clamp(grid.nm(i), first, last);
    while (below + 2 < wavelengths_nm.size() && wavelengths_nm[below + 1] <= nm)
      ++below;
    if (wavelengths_nm.size() == 1) {
      out[i] = values[0];
      continue;
    }
    const double w0 = wavelengths_nm[below], w1 = wavelengths_nm[below + 1];
    const double t = std::clamp((nm - w0) / (w1 - w0), 0.0, 1.0);
    out[i] = values[below] * (1 - t) + values[below + 1] * t;
  }
  return out;
}

std::string SpectralTable::resampling_note(const WavelengthGrid& grid) const {
  if (on_grid(grid)) return "";
  return fmt::format("{}: resampled (linear interpolation) from {}–{} nm ({} samples) to {}", origin,
                     wavelengths_nm.front(), wavelengths_nm.back(), wavelengths_nm.size(), grid.to_string());
}

SpectralTable parse_spectral_table(std::string_view text, const std::string& origin) {
  SpectralTable table;
  table.origin = origin;
  std::istringstream stream{std::string(text)};
  std::string line;
  int line_number = 0;
  bool have_header = false;
  while (std::getline(stream, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string trimmed = trim(line);
    if (trimmed.empty()) continue;
    if (trimmed[0] == '#') {
      const std::string comment = trim(std::string_view(trimmed).substr(1));
      if (comment.rfind("source:", 0) == 0 && table.source.empty()) table.source = trim(comment.substr(7));
      continue;
    }
    const std::vector<std::string> fields = split_csv(trimmed);
    if (!have_header) {
      if (fields.size() < 2 || lowercase(fields[0]).rfind("wavelength", 0) != 0) {
        check_file_kind(origin, csv_kind_of(fields), {"spectra", "camera_curves"}, "a spectral input");
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}:{}: expected a header row \"wavelength_nm,NAME,...\", got \"{}\"", origin,
                                line_number, trimmed));
      }
      check_column_count(origin, fields.size() - 1);
      table.column_names.assign(fields.begin() + 1, fields.end());
      table.columns.resize(table.column_names.size());
      have_header = true;
      continue;
    }
    if (fields.size() != table.column_names.size() + 1) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}:{}: expected {} values, got {}", origin, line_number,
                              table.column_names.size() + 1, fields.size()));
    }
    for (std::size_t f = 0; f < fields.size(); ++f) {
      char* end = nullptr;
      const double value = std::strtod(fields[f].c_str(), &end);
      const bool parsed = !fields[f].empty() && end == fields[f].c_str() + fields[f].size();
      const std::string name = f == 0 ? "wavelength_nm" : table.column_names[f - 1];
      if (!parsed || !std::isfinite(value)) {
        throw Error(ErrorCode::kInvalidArgument, fmt::format("{}:{}: {} must be a finite number, got \"{}\"",
                                                             origin, line_number, name, fields[f]));
      }
      if (value < 0) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}:{}: {} must be >= 0, got {}", origin, line_number, name, value));
      }
      if (f == 0) {
        if (!table.wavelengths_nm.empty() && value <= table.wavelengths_nm.back()) {
          throw Error(ErrorCode::kInvalidArgument,
                      fmt::format("{}:{}: wavelengths must increase strictly, got {} after {}", origin,
                                  line_number, value, table.wavelengths_nm.back()));
        }
        table.wavelengths_nm.push_back(value);
      } else {
        table.columns[f - 1].push_back(value);
      }
    }
  }
  if (!have_header || table.wavelengths_nm.empty()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: no data (expected a header row \"wavelength_nm,NAME,...\" and rows)", origin));
  }
  return table;
}

SpectralTable read_spectral_table(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
  }
  if (std::filesystem::is_directory(path, ec)) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: is a folder, expected a CSV file", path.string()));
  }
  check_text_file_size(path);
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  if (!file) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  return parse_spectral_table(text.str(), path.string());
}

const SpectralTable& builtin_spectral_table(std::string_view name) {
  static const std::map<std::string, const char*, std::less<>> texts = {
      {"haemoglobin_molar_extinction", detail::kHaemoglobinMolarExtinction},
      {"cie1931_2deg_observer", detail::kCie1931Observer},
      {"cie_illuminants", detail::kCieIlluminants}};
  static std::map<std::string, SpectralTable, std::less<>> parsed;
  static std::mutex mutex;
  const auto text = texts.find(name);
  if (text == texts.end()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("no built-in spectral table \"{}\" (haemoglobin_molar_extinction, "
                            "cie1931_2deg_observer, cie_illuminants)",
                            name));
  }
  std::lock_guard<std::mutex> lock(mutex);
  auto found = parsed.find(name);
  if (found == parsed.end()) {
    found =
        parsed.emplace(std::string(name), parse_spectral_table(text->second, "built-in " + std::string(name)))
            .first;
  }
  return found->second;
}

}  // namespace perfuse::spectral
