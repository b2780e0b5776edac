// What the `perfuse geo` verbs share (one file per verb, verb_geo_<verb>.cpp; the family's overview and
// registration: verb_geo.cpp): output forms, mesh loading with its warnings, CSV and summaries.
#pragma once

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/mesh_report.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/texel_bake.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace geo = perfuse::geometry;

inline std::string lower_extension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

inline bool is_csv(const std::string& path) {
  return lower_extension(path) == ".csv";
}

// Signed per-texel data needs a float format: 8-bit previews would clip it to [0, 1].
inline void require_float_image(const std::string& path, const char* option) {
  const std::string extension = lower_extension(path);
  if (extension == ".png" || extension == ".jpg" || extension == ".jpeg") {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{} {}: signed values need a float image (.exr, .tif); for a picture use --preview",
                    option, path));
  }
}

// Reads a mesh, reports what is wrong with it (warnings on stderr), and refuses non-finite positions.
struct LoadedMesh {
  geo::Mesh mesh;
  std::vector<std::string> warnings;
};

inline LoadedMesh load_mesh(const std::string& path) {
  LoadedMesh loaded{geo::read_mesh(path), {}};
  const geo::MeshReport report = geo::mesh_report(loaded.mesh);
  if (!report.non_finite_vertices.empty()) {
    const int v = report.non_finite_vertices[0];
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: vertex {} has a NaN or infinite position ({} such vertices)", path, v,
                            report.non_finite_vertices.size()));
  }
  for (const std::string& warning : report.warnings())
    loaded.warnings.push_back(fmt::format("{}: {}", path, warning));
  return loaded;
}

inline void print_warnings(const std::vector<std::string>& warnings, bool json) {
  if (json) return;
  for (const std::string& warning : warnings)
    std::fprintf(stderr, "perfuse: warning: %s\n", warning.c_str());
}

// The end of a geo verb that reports: the last progress step, the warnings (in the JSON report with
// --json, on stderr otherwise) and the report printed with --json.
inline void finish_report(Progress& progress, nlohmann::json& report,
                          const std::vector<std::string>& warnings, bool json) {
  progress.advance();
  progress.finish();
  report["warnings"] = warnings;
  print_warnings(warnings, json);
  if (json) std::cout << report.dump(2) << "\n";
}

inline void require_uvs(const geo::Mesh& mesh, const std::string& path, const char* what) {
  if (!mesh.has_uvs()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: the mesh has no UVs ({} vertices, {} faces): {} needs a UV set", path,
                            mesh.vertex_count(), mesh.face_count(), what));
  }
}

inline void write_csv(const std::string& path, const std::vector<std::string>& columns,
                      const std::vector<std::vector<double>>& values) {
  std::string text = "index";
  for (const std::string& column : columns)
    text += "," + column;
  text += "\n";
  const std::size_t rows = values.empty() ? 0 : values[0].size();
  for (std::size_t i = 0; i < rows; ++i) {
    fmt::format_to(std::back_inserter(text), "{}", i);
    for (const auto& column : values)
      fmt::format_to(std::back_inserter(text), ",{:.9g}", column[i]);
    text += "\n";
  }
  write_text_atomically(path, text);
}

inline nlohmann::json summary(const std::vector<double>& values) {
  double lo = INFINITY, hi = -INFINITY, sum = 0;
  std::size_t count = 0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    sum += v;
    ++count;
  }
  if (count == 0) return {{"count", 0}};
  return {{"count", count}, {"min", lo}, {"max", hi}, {"mean", sum / count}};
}

inline std::vector<double> map_values(const image::Map& map, int channel) {
  return std::vector<double>(map.plane(channel), map.plane(channel) + map.pixel_count());
}

// A picture of a signed map: blue (−range) through white (0) to red (+range), grey where there is no value.
inline image::Map diverging_preview(const image::Map& map, double range) {
  image::Map rgb(map.width(), map.height(), {"R", "G", "B"});
  rgb.set_color_space("sRGB");
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x) {
      const float value = map.at(x, y, 0);
      float r = 0.5f, g = 0.5f, b = 0.5f;
      if (std::isfinite(value)) {
        const float t = float(std::clamp(value / range, -1.0, 1.0));
        r = t < 0 ? 1 + t : 1.0f;
        g = 1 - std::abs(t);
        b = t > 0 ? 1 - t : 1.0f;
      }
      rgb.at(x, y, 0) = r;
      rgb.at(x, y, 1) = g;
      rgb.at(x, y, 2) = b;
    }
  return rgb;
}

inline void check_size(int size, const char* option) {
  if (size <= 0 || size > 32768) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{} must be 1..32768, got {}", option, size));
  }
}

// The checks a per-texel output shares (geo divergence, geo curvature): the geometry-image method only
// per texel, and a per-texel output's --size and float image format.
inline void check_texel_output(const std::string& per, const std::string& method, int size,
                               const std::string& out) {
  if (method == "image" && per != "texel") {
    throw Error(ErrorCode::kInvalidArgument, "--method image (the geometry-image method) needs --per texel");
  }
  if (per == "texel") {
    check_size(size, "--size");
    require_float_image(out, "--out");
  }
}

// A per-texel bake's options (perfuse/geometry/texel_bake.h) from a verb's --size, --method, --padding and
// --sigma.
inline geo::TexelBakeOptions texel_options(int size, const std::string& method, int padding, double sigma) {
  geo::TexelBakeOptions texel;
  texel.width = texel.height = size;
  texel.method = geo::parse_texel_method(method);
  texel.padding = padding;
  texel.sigma = sigma;
  return texel;
}

// Each verb of the family adds its subcommand to `geo` and returns what runs it when chosen.
Run add_geo_divergence(CLI::App* geo_verb);
Run add_geo_curvature(CLI::App* geo_verb);
Run add_geo_fit(CLI::App* geo_verb);
Run add_geo_eval(CLI::App* geo_verb);

}  // namespace perfuse::cli
