#include "perfuse/rig/weights_curve.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/text.h"

namespace perfuse::rig {

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) {
    cells.push_back(trim(cell));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

double parse_number(const std::string& text, const std::string& where) {
  const std::optional<double> value = parse_finite_double(text);
  if (!value)
    throw Error(ErrorCode::kFileRead, fmt::format("{}: \"{}\" is not a finite number", where, text));
  return *value;
}

}  // namespace

std::map<std::string, double> WeightsCurve::at(int frame) const {
  if (frames.empty() || frame < frames.front() || frame > frames.back()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("frame {} is outside the weights curve ({} … {})", frame,
                            frames.empty() ? 0 : frames.front(), frames.empty() ? 0 : frames.back()));
  }
  std::size_t k = 0;
  while (k + 1 < frames.size() && frames[k + 1] <= frame)
    ++k;
  std::map<std::string, double> weights;
  const double t = k + 1 < frames.size() ? double(frame - frames[k]) / (frames[k + 1] - frames[k]) : 0.0;
  for (std::size_t j = 0; j < names.size(); ++j) {
    const double a = rows[k][j], b = k + 1 < frames.size() ? rows[k + 1][j] : a;
    weights[names[j]] = a + t * (b - a);
  }
  return weights;
}

namespace {

// The file's text; fails naming the file when it is missing, unreadable or too large.
std::string read_curve_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code ec;
    throw Error(std::filesystem::exists(path, ec) ? ErrorCode::kFileRead : ErrorCode::kFileNotFound,
                fmt::format("{}: {}", path.string(),
                            std::filesystem::exists(path, ec) ? "cannot be read" : "no such file"));
  }
  check_text_file_size(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// Appends a key (frame, one weight per curve.names) to the curve; fails (naming `where`) unless the
// frame follows the last one.
void add_frame(WeightsCurve& curve, int frame, std::vector<double> row, const std::string& where) {
  if (!curve.frames.empty() && frame <= curve.frames.back()) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: frame {} does not follow frame {}", where, frame, curve.frames.back()));
  }
  curve.frames.push_back(frame);
  curve.rows.push_back(std::move(row));
}

// A JSON curve: [{"frame": N, name: weight, …}, …]; the names are every key but "frame" (sorted), a
// name an entry leaves out weighs 0 there.
WeightsCurve weights_curve_from_json(const std::string& text, const std::filesystem::path& path) {
  const std::string name = path.string();
  check_json_file_size(path);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: not valid JSON at byte {}", name, e.byte));
  } catch (const nlohmann::json::exception& e) {  // e.g. a number too large for a double
    throw Error(ErrorCode::kFileRead, fmt::format("{}: not valid JSON: {}", name, e.what()));
  }
  if (!doc.is_array() || doc.empty()) {
    throw Error(ErrorCode::kFileRead,
                fmt::format("{}: expected an array of {{\"frame\": N, name: weight}}", name));
  }
  std::set<std::string> names;
  for (const auto& row : doc) {
    if (!row.is_object())
      throw Error(ErrorCode::kFileRead, fmt::format("{}: every entry must be an object", name));
    for (const auto& [key, value] : row.items())
      if (key != "frame") names.insert(key);
  }
  check_column_count(name, names.size());
  check_table_size(name, doc.size(), names.size());
  WeightsCurve curve;
  curve.names.assign(names.begin(), names.end());
  for (std::size_t k = 0; k < doc.size(); ++k) {
    const std::string where = fmt::format("{}: entry {}", name, k);
    const auto& row = doc[k];
    if (!row.contains("frame") || !row["frame"].is_number_integer() ||
        std::abs(row["frame"].get<double>()) > 1e9) {
      throw Error(ErrorCode::kFileRead,
                  fmt::format("{}: \"frame\" must be an integer (|frame| <= 1e9)", where));
    }
    std::vector<double> values;
    for (const auto& n : curve.names) {
      if (!row.contains(n)) {
        values.push_back(0.0);
        continue;
      }
      if (!row[n].is_number())
        throw Error(ErrorCode::kFileRead, fmt::format("{}: \"{}\" must be a number", where, n));
      values.push_back(row[n].get<double>());
    }
    add_frame(curve, row["frame"].get<int>(), values, where);
  }
  return curve;
}

// A CSV curve: the header "frame,<expression>,…", then one row per key; blank and '#' lines skipped.
WeightsCurve weights_curve_from_csv(const std::string& text, const std::string& name) {
  WeightsCurve curve;
  std::stringstream lines(text);
  std::string line;
  int line_number = 0;
  while (std::getline(lines, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const std::vector<std::string> cells = split(line);
    const std::string where = fmt::format("{}:{}", name, line_number);
    if (curve.names.empty() && curve.frames.empty()) {
      if (cells.size() < 2 || cells[0] != "frame") {
        check_file_kind(name, csv_kind_of(cells), {"weights_curve"}, "rig eval --curve");
        throw Error(ErrorCode::kFileRead,
                    fmt::format("{}: expected the header \"frame,<expression>,…\"", where));
      }
      check_column_count(name, cells.size() - 1);
      curve.names.assign(cells.begin() + 1, cells.end());
      continue;
    }
    if (cells.size() != curve.names.size() + 1) {
      throw Error(ErrorCode::kFileRead,
                  fmt::format("{}: {} values, expected {} (frame and one per expression)", where,
                              cells.size(), curve.names.size() + 1));
    }
    const double frame = parse_number(cells[0], where);
    if (frame != std::floor(frame) || std::abs(frame) > 1e9) {
      throw Error(ErrorCode::kFileRead, fmt::format("{}: frame \"{}\" must be an integer", where, cells[0]));
    }
    std::vector<double> row;
    for (std::size_t j = 1; j < cells.size(); ++j)
      row.push_back(parse_number(cells[j], where));
    add_frame(curve, static_cast<int>(frame), row, where);
  }
  if (curve.frames.empty()) throw Error(ErrorCode::kFileRead, fmt::format("{}: no frames", name));
  return curve;
}

}  // namespace

WeightsCurve read_weights_curve(const std::filesystem::path& path) {
  const std::string text = read_curve_text(path);
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && (text[first] == '[' || text[first] == '{'))
    return weights_curve_from_json(text, path);
  return weights_curve_from_csv(text, path.string());
}

}  // namespace perfuse::rig
