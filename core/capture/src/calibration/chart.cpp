// Colour charts: layout and per-patch reference spectra (docs/science.md §2.1).
#include "perfuse/capture/chart.h"
#include "perfuse/base/text.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::capture {

namespace detail {
extern const char* const kColorChecker24;  // core/data/charts/colorchecker24.csv, compiled in
}

namespace {

int parse_positive_int(const std::string& text, const std::string& origin, const std::string& key) {
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  // Above INT_MAX the value would wrap in the cast below (4294967297 rows would read as 1).
  if (text.empty() || end != text.c_str() + text.size() || value <= 0 || value > INT_MAX)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: '{}' must be a positive whole number, got '{}'", origin, key, text));
  return static_cast<int>(value);
}

std::vector<int> parse_neutral_list(const std::string& text, const std::string& origin) {
  std::vector<int> patches;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ','))
    patches.push_back(parse_positive_int(trim(item), origin, "neutral") - 1);
  return patches;
}

// Fills in the layout (given or default), checks it, and resamples the columns onto the grid.
Chart make_chart(const spectral::SpectralTable& table, int rows, int columns, std::vector<int> neutral,
                 const std::string& name, const spectral::WavelengthGrid& grid) {
  Chart chart;
  chart.name = name;
  chart.origin = table.origin;
  chart.source = table.source;
  const int count = static_cast<int>(table.column_names.size());
  if (count < 1) throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: no patch columns", table.origin));
  if (rows == 0 && columns == 0) {
    chart_layout(count, &rows, &columns);
  } else if (rows == 0 || columns == 0) {
    const int known = rows ? rows : columns;
    (rows ? columns : rows) = count / known;
  }
  // In 64 bits: two declared sides of 65536 overflow int (UBSan in tests/fuzz/chart_csv_fuzz).
  const long long layout = static_cast<long long>(rows) * columns;
  if (layout != count)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: the layout is {} rows x {} columns = {} patches, but the file has {} patch "
                            "columns (a patch is missing or extra)",
                            table.origin, rows, columns, layout, count));
  chart.rows = rows;
  chart.columns = columns;
  chart.patch_names = table.column_names;
  for (int p = 0; p < count; ++p)
    chart.reflectances.push_back(table.resampled(table.column_names[p], grid));
  // Every grid wavelength among the table's: the "resampling" only picks samples, exactly.
  bool exact = true;
  for (int k = 0; k < grid.size(); ++k)
    exact = exact && std::any_of(table.wavelengths_nm.begin(), table.wavelengths_nm.end(),
                                 [&](double nm) { return std::abs(nm - grid.nm(k)) < 1e-9; });
  if (!exact) chart.resampling_note = table.resampling_note(grid);
  if (neutral.empty()) neutral = flat_patches(chart.reflectances);
  for (int patch : neutral)
    if (patch < 0 || patch >= count)
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: neutral patch {} is not a patch number 1..{}",
                                                           table.origin, patch + 1, count));
  chart.neutral_patches = neutral;
  return chart;
}

}  // namespace

double Chart::mean_reflectance(int patch) const {
  const auto& values = reflectances.at(patch).values();
  double sum = 0;
  for (double v : values)
    sum += v;
  return sum / values.size();
}

void chart_layout(int patch_count, int* rows, int* columns) {
  if (patch_count == 24) {
    *rows = 4, *columns = 6;
    return;
  }
  int best = 1;
  for (int r = 1; r * r <= patch_count; ++r)
    if (patch_count % r == 0) best = r;
  *rows = best;
  *columns = patch_count / best;
}

std::vector<int> flat_patches(const std::vector<spectral::Spectrum>& reflectances, double tolerance) {
  std::vector<int> flat;
  for (std::size_t p = 0; p < reflectances.size(); ++p) {
    const auto& values = reflectances[p].values();
    double sum = 0, low = values.front(), high = values.front();
    for (double v : values)
      sum += v, low = std::min(low, v), high = std::max(high, v);
    const double mean = sum / values.size();
    if (mean > 0 && (high - low) <= tolerance * mean) flat.push_back(static_cast<int>(p));
  }
  return flat;
}

Chart parse_chart_csv(std::string_view text, const std::string& origin,
                      const spectral::WavelengthGrid& grid) {
  // Layout header lines ("# rows: 4"), then the table itself in the spectral module's format.
  int rows = 0, columns = 0;
  std::vector<int> neutral;
  std::string name;
  std::stringstream stream{std::string(text)};
  std::string line;
  while (std::getline(stream, line)) {
    const std::string trimmed = trim(line);
    if (trimmed.empty() || trimmed[0] != '#') continue;
    const std::string comment = trim(std::string_view(trimmed).substr(1));
    const std::size_t colon = comment.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = lowercase(trim(std::string_view(comment).substr(0, colon)));
    const std::string value = trim(std::string_view(comment).substr(colon + 1));
    if (key == "rows") rows = parse_positive_int(value, origin, "rows");
    if (key == "columns") columns = parse_positive_int(value, origin, "columns");
    if (key == "neutral") neutral = parse_neutral_list(value, origin);
    if (key == "name") name = value;
  }
  const spectral::SpectralTable table = spectral::parse_spectral_table(text, origin);
  if (name.empty()) name = std::filesystem::path(origin).stem().string();
  return make_chart(table, rows, columns, std::move(neutral), name, grid);
}

namespace {

// A CGATS.17 / IT8.7 file's parts: keywords, BEGIN_DATA_FORMAT field names END_DATA_FORMAT, BEGIN_DATA
// rows END_DATA (each row one word per field).
struct CgatsFile {
  std::vector<std::string> format;             // the field names, in order
  std::vector<std::vector<std::string>> rows;  // #patches by #fields
  int declared_sets = -1;                      // NUMBER_OF_SETS, -1 when absent
  int columns = 0;                             // LGOROWLENGTH, 0 when absent
  std::string source;                          // ORIGINATOR, else DESCRIPTOR
};

// Fails on a keyword that is not a positive integer and on a data row whose value count is not the
// format's, naming the line.
CgatsFile read_cgats(std::string_view text, const std::string& origin) {
  CgatsFile file;
  std::stringstream stream{std::string(text)};
  std::string line;
  enum { kHeader, kFormat, kData } state = kHeader;
  int line_number = 0;
  while (std::getline(stream, line)) {
    ++line_number;
    std::string trimmed = trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    std::stringstream fields(trimmed);
    std::vector<std::string> words;
    std::string word;
    while (fields >> word)
      words.push_back(word);
    if (state == kHeader) {
      // One format block, before the data: a second one would give the rows read before it fewer values
      // than the fields (a heap overflow found by the 10-minute chart_cgats_fuzz run).
      if (words[0] == "BEGIN_DATA_FORMAT" && (!file.format.empty() || !file.rows.empty()))
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: line {}: a second BEGIN_DATA_FORMAT (expected one, before BEGIN_DATA)",
                                origin, line_number));
      if (words[0] == "BEGIN_DATA_FORMAT")
        state = kFormat;
      else if (words[0] == "BEGIN_DATA")
        state = kData;
      else if (words[0] == "NUMBER_OF_SETS" && words.size() > 1)
        file.declared_sets = parse_positive_int(words[1], origin, "NUMBER_OF_SETS");
      else if (words[0] == "LGOROWLENGTH" && words.size() > 1)
        file.columns = parse_positive_int(words[1], origin, "LGOROWLENGTH");
      else if ((words[0] == "ORIGINATOR" || words[0] == "DESCRIPTOR") && file.source.empty())
        file.source = trim(std::string_view(trimmed).substr(words[0].size()));
    } else if (state == kFormat) {
      if (words[0] == "END_DATA_FORMAT")
        state = kHeader;
      else
        file.format.insert(file.format.end(), words.begin(), words.end());
    } else {
      if (words[0] == "END_DATA") {
        state = kHeader;
        continue;
      }
      if (words.size() != file.format.size())
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: line {}: {} values, expected {} (one per DATA_FORMAT field): a value is "
                                "missing",
                                origin, line_number, words.size(), file.format.size()));
      file.rows.push_back(words);
    }
  }
  return file;
}

// The spectral fields, (wavelength in nm, field index) sorted by wavelength: SPECTRAL_NM380 (or
// SPECTRAL_NM_380, SPECTRAL_380, NM_380); and the patch-name field (SAMPLE_NAME, else SAMPLE_ID; -1:
// none). Fails with fewer than two spectral fields.
struct CgatsFields {
  std::vector<std::pair<double, int>> spectral;
  int name = -1;
};

CgatsFields cgats_fields(const std::vector<std::string>& format, const std::string& origin) {
  CgatsFields fields;
  for (std::size_t f = 0; f < format.size(); ++f) {
    const std::string field = format[f];
    if (field == "SAMPLE_NAME" || (field == "SAMPLE_ID" && fields.name < 0))
      fields.name = static_cast<int>(f);
    std::string digits;
    for (const char* prefix : {"SPECTRAL_NM_", "SPECTRAL_NM", "SPECTRAL_", "NM_"})
      if (field.rfind(prefix, 0) == 0) {
        digits = field.substr(std::string(prefix).size());
        break;
      }
    if (digits.empty()) continue;
    char* end = nullptr;
    const double nm = std::strtod(digits.c_str(), &end);
    if (end == digits.c_str() + digits.size()) fields.spectral.push_back({nm, static_cast<int>(f)});
  }
  if (fields.spectral.size() < 2)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: no SPECTRAL_NM... / SPECTRAL_... fields in BEGIN_DATA_FORMAT (expected a "
                            "CGATS / IT8 file with spectral data)",
                            origin));
  return fields;
}

// The reflectances as a spectral table, one column per patch (#spectral fields each, 0 … 1: values are
// percent when any exceeds 1.5). Fails on a value that is not a non-negative number, naming the patch.
spectral::SpectralTable cgats_table(const CgatsFile& file, CgatsFields fields, const std::string& origin) {
  std::sort(fields.spectral.begin(), fields.spectral.end());
  spectral::SpectralTable table;
  table.origin = origin;
  table.source = file.source;
  for (const auto& field : fields.spectral)
    table.wavelengths_nm.push_back(field.first);
  double largest = 0;
  for (std::size_t p = 0; p < file.rows.size(); ++p) {
    table.column_names.push_back(fields.name >= 0 ? file.rows[p][fields.name]
                                                  : fmt::format("patch{}", p + 1));
    std::vector<double> column;
    for (const auto& field : fields.spectral) {
      const std::string& cell = file.rows[p][field.second];
      char* end = nullptr;
      const double value = std::strtod(cell.c_str(), &end);
      if (end != cell.c_str() + cell.size() || !std::isfinite(value) || value < 0)
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: patch {} ({}) at {} nm: '{}' is not a non-negative number", origin,
                                p + 1, table.column_names.back(), field.first, cell));
      column.push_back(value);
      largest = std::max(largest, value);
    }
    table.columns.push_back(std::move(column));
  }
  if (largest > 1.5)  // percent reflectance (CGATS's usual unit)
    for (auto& column : table.columns)
      for (double& v : column)
        v /= 100.0;
  return table;
}

}  // namespace

Chart parse_chart_cgats(std::string_view text, const std::string& origin,
                        const spectral::WavelengthGrid& grid) {
  // CGATS.17 / IT8.7: keywords, BEGIN_DATA_FORMAT field names END_DATA_FORMAT, BEGIN_DATA rows END_DATA.
  // Spectral fields are SPECTRAL_NM380 (or SPECTRAL_380, nm_380) in %; values > 1.5 mean percent.
  const CgatsFile file = read_cgats(text, origin);
  CgatsFields fields = cgats_fields(file.format, origin);
  if (file.rows.empty())
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: no BEGIN_DATA rows", origin));
  if (file.declared_sets >= 0 && file.declared_sets != static_cast<int>(file.rows.size()))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: NUMBER_OF_SETS is {} but BEGIN_DATA holds {} patches (a patch is missing)",
                            origin, file.declared_sets, file.rows.size()));
  const spectral::SpectralTable table = cgats_table(file, std::move(fields), origin);
  const int rows = file.columns > 0 ? static_cast<int>(file.rows.size()) / file.columns : 0;
  return make_chart(table, rows, file.columns, {}, std::filesystem::path(origin).stem().string(), grid);
}

Chart read_chart(std::string_view chart, const spectral::WavelengthGrid& grid) {
  if (lowercase(std::string(chart)) == "colorchecker24") {
    return parse_chart_csv(detail::kColorChecker24, "built-in colorchecker24", grid);
  }
  const std::filesystem::path path{std::string(chart)};
  if (!std::filesystem::exists(path))
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("chart '{}': no such file (expected colorchecker24, a CSV or a CGATS / IT8 file)",
                            path.string()));
  check_text_file_size(path);
  std::ifstream file(path, std::ios::binary);
  std::stringstream contents;
  contents << file.rdbuf();
  if (!file && !file.eof()) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot read", path.string()));
  const std::string text = contents.str();
  const std::string extension = lowercase(path.extension().string());
  const bool cgats = extension == ".txt" || extension == ".cgats" || extension == ".it8" ||
                     extension == ".cie" || text.find("BEGIN_DATA_FORMAT") != std::string::npos;
  return cgats ? parse_chart_cgats(text, path.string(), grid) : parse_chart_csv(text, path.string(), grid);
}

}  // namespace perfuse::capture
