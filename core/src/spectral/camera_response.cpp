// camera_response.cpp — camera curves and Eq 3.6; the contract is in perfuse/spectral/camera_response.h.
#include "perfuse/spectral/camera_response.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/base/text.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::spectral {

namespace {

constexpr const char* kChannelNames[3] = {"R", "G", "B"};

// A numeric array member of `object`, every entry a finite number >= 0 (`what` names it in errors).
std::vector<double> number_array(const nlohmann::json& object, const char* key, const std::string& what,
                                 const std::string& origin) {
  if (!object.contains(key) || !object[key].is_array()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} must be an array of numbers (a camera.json from 'perfuse calibrate')",
                            origin, what));
  }
  std::vector<double> out;
  for (const nlohmann::json& v : object[key]) {
    if (!v.is_number()) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {} entry {} must be a number, got {}", origin,
                                                           what, out.size() + 1, v.dump()));
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < 0) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: {} entry {} must be a finite number >= 0, got {}", origin, what,
                              out.size() + 1, x));
    }
    out.push_back(x);
  }
  return out;
}

SpectralTable parse_camera_json(const std::string& text, const std::string& origin) {
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw Error(ErrorCode::kFileRead, fmt::format("{}: not valid JSON ({})", origin, e.what()));
  }
  if (!in.is_object() || !in.contains("format") || !in["format"].is_string() ||
      in["format"].get<std::string>() != kCameraJsonFormat) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: expected a camera.json written by 'perfuse calibrate' (\"format\": \"{}\")",
                            origin, kCameraJsonFormat));
  }
  SpectralTable table;
  table.origin = origin;
  table.wavelengths_nm = number_array(in, "wavelengths_nm", "\"wavelengths_nm\"", origin);
  if (table.wavelengths_nm.size() < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: \"wavelengths_nm\" must have >= 2 values, got {}", origin,
                            table.wavelengths_nm.size()));
  }
  for (std::size_t i = 1; i < table.wavelengths_nm.size(); ++i) {
    if (!(table.wavelengths_nm[i] > table.wavelengths_nm[i - 1])) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: \"wavelengths_nm\" must increase strictly, got {} after {}", origin,
                              table.wavelengths_nm[i], table.wavelengths_nm[i - 1]));
    }
  }
  if (!in.contains("curves") || !in["curves"].is_object()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: \"curves\" must be an object with arrays R, G and B", origin));
  }
  for (const char* name : kChannelNames) {
    table.column_names.push_back(name);
    table.columns.push_back(number_array(in["curves"], name, fmt::format("curve {}", name), origin));
    if (table.columns.back().size() != table.wavelengths_nm.size()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: curve {} has {} values for {} wavelengths", origin, name,
                              table.columns.back().size(), table.wavelengths_nm.size()));
    }
  }
  return table;
}

}  // namespace

namespace {

// The header row of a CSV: its first line that is neither blank nor a '#' comment, split at commas
// (empty when the file cannot be read: read_spectral_table says why).
std::vector<std::string> csv_header(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::vector<std::string> cells;
  for (std::string line; std::getline(file, line);) {
    const std::string trimmed = trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    std::stringstream row(trimmed);
    for (std::string cell; std::getline(row, cell, ',');)
      cells.push_back(trim(cell));
    break;
  }
  return cells;
}

}  // namespace

CameraResponse read_camera_response(const std::filesystem::path& path, const WavelengthGrid& grid) {
  SpectralTable table;
  std::string extension = path.extension().string();
  for (char& c : extension)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".json") {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      throw Error(ErrorCode::kFileNotFound, fmt::format("{}: no such file", path.string()));
    }
    if (std::filesystem::is_directory(path, ec)) {
      throw Error(ErrorCode::kFileRead,
                  fmt::format("{}: is a folder, expected a camera.json file", path.string()));
    }
    check_json_file_size(path);
    std::ifstream file(path, std::ios::binary);
    std::ostringstream text;
    text << file.rdbuf();
    if (!file) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
    table = parse_camera_json(text.str(), path.string());
  } else {
    // A spectral table without R, G or B gets the table's own "no column" message, which names the column.
    if (const std::string kind = csv_kind_of(csv_header(path)); kind != "spectra")
      check_file_kind(path.string(), kind, {"camera_curves"}, "--camera");
    table = read_spectral_table(path);
  }
  CameraResponse camera;
  camera.origin = path.string();
  for (int c = 0; c < 3; ++c)
    camera.curves[c] = table.resampled(kChannelNames[c], grid);
  camera.resampling_note = table.resampling_note(grid);
  return camera;
}

CameraResponse combined_with_light(const CameraResponse& camera, const Spectrum& light) {
  CameraResponse combined = camera;
  for (Spectrum& curve : combined.curves)
    curve *= light;
  return combined;
}

std::array<double, 3> camera_rgb(const Spectrum& reflectance, const CameraResponse& filters) {
  return {camera_integral(reflectance, filters.curves[0]), camera_integral(reflectance, filters.curves[1]),
          camera_integral(reflectance, filters.curves[2])};
}

}  // namespace perfuse::spectral
