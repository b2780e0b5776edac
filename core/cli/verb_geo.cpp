// perfuse geo divergence|curvature|fit|eval — the geometric haemoglobin model (docs/science.md §5, §6) on
// meshes:
//   geo divergence --rest N.obj --mesh F.obj [--per vertex|face|texel] [--size 2048] --out D.exr|D.csv
//   geo curvature  --mesh F.obj [--per vertex|texel] [--size 2048] --out K.exr|K.csv
//   geo fit        --divergence 'div.%04d.exr' --haemoglobin 'H.%04d.exr' --frames 0-149 --out beta.exr
//                  [--pcc pcc.exr] [--errors errors.csv] [--channel gaussian]  (curvature as the predictor)
//   geo eval       (--neutral H.exr --beta beta.exr | --rig R.perfuse) --rest N.obj --mesh F.obj --out H.exr
// Every verb refuses an existing output unless --overwrite. Frame patterns: perfuse/base/sequence.h
// (%04d, ####, $F4).
// CSV outputs have a header (`index,divergence`; `index,gaussian,mean,k1,k2`) and one row per vertex or
// face; image outputs one channel per quantity. Mesh problems that do not stop the work (degenerate faces,
// non-manifold edges, faces without UVs) are counted and printed as warnings on stderr (and in --json).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/divergence_fit.h"
#include "perfuse/geometry/divergence_haemoglobin.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_curvature.h"
#include "perfuse/geometry/geometry_image_divergence.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/mesh_report.h"
#include "perfuse/geometry/principal_curvatures.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/surface_divergence.h"
#include "perfuse/geometry/texel_divergence.h"
#include "perfuse/image/io.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/rig_folder.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

namespace geo = perfuse::geometry;

std::string lower_extension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

bool is_csv(const std::string& path) {
  return lower_extension(path) == ".csv";
}

// Signed per-texel data needs a float format: 8-bit previews would clip it to [0, 1].
void require_float_image(const std::string& path, const char* option) {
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

LoadedMesh load_mesh(const std::string& path) {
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

void print_warnings(const std::vector<std::string>& warnings, bool json) {
  if (json) return;
  for (const std::string& warning : warnings)
    std::fprintf(stderr, "perfuse: warning: %s\n", warning.c_str());
}

void require_uvs(const geo::Mesh& mesh, const std::string& path, const char* what) {
  if (!mesh.has_uvs()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: the mesh has no UVs ({} vertices, {} faces): {} needs a UV set", path,
                            mesh.vertex_count(), mesh.face_count(), what));
  }
}

void write_csv(const std::string& path, const std::vector<std::string>& columns,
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

nlohmann::json summary(const std::vector<double>& values) {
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

std::vector<double> map_values(const image::Map& map, int channel) {
  return std::vector<double>(map.plane(channel), map.plane(channel) + map.pixel_count());
}

// A picture of a signed map: blue (−range) through white (0) to red (+range), grey where there is no value.
image::Map diverging_preview(const image::Map& map, double range) {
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

void check_size(int size, const char* option) {
  if (size <= 0 || size > 32768) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{} must be 1..32768, got {}", option, size));
  }
}

// ---------------------------------------------------------------------------------------------------

struct DivergenceOptions {
  std::string rest, mesh, out, per, method = "mesh", preview;
  int size = 2048, padding = 2;
  double sigma = 1.0, preview_range = 0.25;
  bool json = false;
  OutputFlags output;
};

// The per-vertex or per-face divergence as CSV, or the per-texel bake (perfuse/geometry/texel_divergence.h)
// as an image with its optional preview; `report` gets the summary.
void write_divergence(const DivergenceOptions& options, const std::string& per, const LoadedMesh& rest,
                      const LoadedMesh& frame, const geo::DivergenceFrame& result, nlohmann::json& report,
                      std::vector<std::string>& warnings, Progress& progress) {
  if (per == "vertex" || per == "face") {
    const auto& values = per == "vertex" ? result.vertex : result.face;
    write_csv(options.out, {"divergence"}, {values});
    report["divergence"] = summary(values);
    return;
  }
  require_uvs(rest.mesh, options.rest, "--per texel");
  geo::TexelDivergenceOptions texel;
  texel.width = texel.height = options.size;
  texel.method = geo::parse_texel_divergence_method(options.method);
  texel.padding = options.padding;
  texel.sigma = options.sigma;
  const geo::TexelDivergence baked =
      geo::texel_divergence(rest.mesh, frame.mesh.positions, result.vertex, texel);
  progress.advance();
  if (baked.faces_without_uvs > 0) {
    warnings.push_back(fmt::format("{}: {} faces without UVs left out of the texture", options.rest,
                                   baked.faces_without_uvs));
  }
  if (baked.overlapping_texels > 0) {
    warnings.push_back(fmt::format("{}: {} texels covered by overlapping UV charts", options.rest,
                                   baked.overlapping_texels));
  }
  image::write_map(baked.map, options.out);
  if (!options.preview.empty())
    image::write_map(diverging_preview(baked.map, options.preview_range), options.preview);
  report["size"] = options.size;
  report["covered_texels"] = baked.covered_texels;
  report["divergence"] = summary(map_values(baked.map, 0));
}

// The output's form follows --per (default: CSV per vertex, an image per texel).
std::string divergence_per(const DivergenceOptions& options) {
  const std::string per = options.per.empty() ? (is_csv(options.out) ? "vertex" : "texel") : options.per;
  if (per != "texel" && !is_csv(options.out)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("--out {}: per-{} divergence is written as CSV (.csv); use --per texel for images",
                    options.out, per));
  }
  if (per == "texel" && is_csv(options.out)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("--out {}: per-texel divergence is an image (.exr, .tif, ...), not CSV", options.out));
  }
  if (options.method == "image" && per != "texel") {
    throw Error(ErrorCode::kInvalidArgument, "--method image (the geometry-image method) needs --per texel");
  }
  if (per == "texel") {
    check_size(options.size, "--size");
    require_float_image(options.out, "--out");
  }
  return per;
}

void run_divergence(const DivergenceOptions& options) {
  const std::string per = divergence_per(options);
  std::vector<std::filesystem::path> outputs = {options.out};
  if (!options.preview.empty() && per == "texel") outputs.push_back(options.preview);
  check_outputs(outputs, options.output.policy());

  Progress progress("divergence of " + options.mesh, 4);
  LoadedMesh rest = load_mesh(options.rest);
  LoadedMesh frame = load_mesh(options.mesh);
  geo::check_same_topology(rest.mesh, frame.mesh, options.rest, options.mesh);
  progress.advance();
  std::vector<std::string> warnings = rest.warnings;
  const geo::DivergenceOperator divergence(rest.mesh);
  geo::DivergenceFrame result;
  divergence.apply(frame.mesh.positions, result);
  progress.advance();

  nlohmann::json report = {{"rest", options.rest},
                           {"mesh", options.mesh},
                           {"out", options.out},
                           {"per", per},
                           {"method", options.method},
                           {"vertices", rest.mesh.vertex_count()},
                           {"faces", rest.mesh.face_count()},
                           {"degenerate_faces_skipped", divergence.degenerate_face_count()}};
  write_divergence(options, per, rest, frame, result, report, warnings, progress);
  progress.advance();
  progress.finish();
  report["warnings"] = warnings;
  print_warnings(warnings, options.json);
  if (options.json) std::cout << report.dump(2) << "\n";
}

// ---------------------------------------------------------------------------------------------------

struct CurvatureOptions {
  std::string mesh, out, per, method = "mesh";
  int size = 2048, padding = 2;
  double sigma = 1.0;
  bool json = false;
  OutputFlags output;
};

// The output's form follows --per (default: CSV per vertex, an image per texel).
std::string curvature_per(const CurvatureOptions& options) {
  const std::string per = options.per.empty() ? (is_csv(options.out) ? "vertex" : "texel") : options.per;
  if (per != "vertex" && per != "texel") {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("--per \"{}\" is not one of vertex, texel", per));
  }
  if ((per == "vertex") != is_csv(options.out)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("--out {}: per-vertex curvature is written as CSV, per-texel as an image", options.out));
  }
  if (options.method != "mesh" && options.method != "image") {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--method \"{}\" is not one of mesh, image", options.method));
  }
  if (options.method == "image" && per != "texel") {
    throw Error(ErrorCode::kInvalidArgument, "--method image (the geometry-image method) needs --per texel");
  }
  if (per == "texel") {
    check_size(options.size, "--size");
    require_float_image(options.out, "--out");
  }
  return per;
}

// Gaussian, mean and the two principal curvatures per vertex (the mesh method; empty for the image one).
std::vector<std::vector<double>> vertex_curvatures(const CurvatureOptions& options, const geo::Mesh& mesh) {
  std::vector<std::vector<double>> columns;
  if (options.method == "mesh") {
    columns.push_back(geo::gaussian_curvature(mesh));
    columns.push_back(geo::mean_curvature(mesh));
    const auto k = geo::principal_curvatures(columns[0], columns[1]);
    columns.emplace_back(k.size());
    columns.emplace_back(k.size());
    for (std::size_t i = 0; i < k.size(); ++i) {
      columns[2][i] = k[i][0];
      columns[3][i] = k[i][1];
    }
  }
  return columns;
}

// The curvatures per texel: the vertex values baked, or the geometry-image method.
image::Map texel_curvatures(const CurvatureOptions& options, const geo::Mesh& mesh,
                            const std::vector<std::vector<double>>& columns,
                            const std::vector<std::string>& names) {
  require_uvs(mesh, options.mesh, "--per texel");
  const bool image_method = options.method == "image";
  const geo::UvRaster raster =
      geo::rasterize_uv(mesh, options.size, options.size, {image_method ? 0 : options.padding});
  image::Map map;
  if (image_method) {
    map = geo::geometry_image_curvature(geo::geometry_image(raster, mesh.positions), {options.sigma});
    geo::dilate_map(map, options.padding + 1);  // second differences leave the border texels empty
  } else {
    map = geo::bake_vertex_values(raster, columns, names);
  }
  return map;
}

void run_curvature(const CurvatureOptions& options) {
  const std::string per = curvature_per(options);
  check_output(options.out, options.output.policy());
  Progress progress("curvature of " + options.mesh, 3);
  LoadedMesh loaded = load_mesh(options.mesh);
  std::vector<std::string> warnings = loaded.warnings;
  progress.advance();
  nlohmann::json report = {{"mesh", options.mesh},
                           {"out", options.out},
                           {"per", per},
                           {"method", options.method},
                           {"vertices", loaded.mesh.vertex_count()},
                           {"faces", loaded.mesh.face_count()}};
  const std::vector<std::string> names = {"gaussian", "mean", "k1", "k2"};
  const std::vector<std::vector<double>> columns = vertex_curvatures(options, loaded.mesh);
  progress.advance();
  if (per == "vertex") {
    write_csv(options.out, names, columns);
    for (std::size_t c = 0; c < names.size(); ++c)
      report[names[c]] = summary(columns[c]);
  } else {
    const image::Map map = texel_curvatures(options, loaded.mesh, columns, names);
    image::write_map(map, options.out);
    report["size"] = options.size;
    for (int c = 0; c < map.channels(); ++c)
      report[names[c]] = summary(map_values(map, c));
  }
  progress.advance();
  progress.finish();
  report["warnings"] = warnings;
  print_warnings(warnings, options.json);
  if (options.json) std::cout << report.dump(2) << "\n";
}

// ---------------------------------------------------------------------------------------------------

// An input sequence: a path with one frame token (perfuse/base/sequence.h).
FramePattern input_sequence(const std::string& path, const char* option) {
  FramePattern pattern = parse_frame_pattern(path, option);
  if (!pattern.has_frame()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} \"{}\" must hold a frame token such as %04d, #### or $F4", option, path));
  }
  return pattern;
}

struct FitOptions {
  std::string divergence, haemoglobin, frames, out, pcc, errors, channel = "divergence";
  bool json = false;
  OutputFlags output;
};

// The fit's summary as JSON (--json).
void print_fit(const FitOptions& options, const std::vector<int>& frames, const image::Map& beta,
               const geo::DivergenceFit& fit) {
  nlohmann::json out = {{"out", options.out},
                        {"frames", frames.size()},
                        {"width", beta.width()},
                        {"height", beta.height()},
                        {"fitted_texels", fit.fitted_texels},
                        {"beta", summary(map_values(fit.beta, 0))},
                        {"pearson", summary(map_values(fit.pearson, 0))},
                        {"frame_rms_error", fit.frame_rms_error},
                        {"frame_rms_change", fit.frame_rms_change}};
  std::cout << out.dump(2) << "\n";
}

void run_fit(const FitOptions& options) {
  require_float_image(options.out, "--out");
  if (!options.pcc.empty()) require_float_image(options.pcc, "--pcc");
  const FramePattern divergence = input_sequence(options.divergence, "--divergence");
  const FramePattern haemoglobin = input_sequence(options.haemoglobin, "--haemoglobin");
  std::vector<std::filesystem::path> outputs = {options.out};
  for (const std::string& optional : {options.pcc, options.errors})
    if (!optional.empty()) outputs.push_back(optional);
  check_outputs(outputs, options.output.policy());
  const std::vector<int> frames = parse_frame_list(options.frames, {"--frames", true});
  if (frames.size() < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--frames \"{}\": the fit needs at least 2 frames", options.frames));
  }
  // Streaming: frames are read one at a time (a sequence of 2048² maps does not fit in memory), and read
  // again for the per-frame reconstruction error when it is asked for.
  const bool errors_wanted = !options.errors.empty() || options.json;
  Progress progress("fitting " + options.out, std::int64_t(frames.size()) * (errors_wanted ? 2 : 1) + 1);
  auto read_frame = [&](int frame) {
    return std::pair{read_checked_quantity(divergence.path(frame), options.channel, "geo fit --divergence"),
                     read_checked_quantity(haemoglobin.path(frame), "haemoglobin", "geo fit --haemoglobin")};
  };
  geo::DivergenceFitAccumulator accumulator;
  std::string unit;
  for (int frame : frames) {
    const auto [x, y] = read_frame(frame);
    if (unit.empty()) unit = y.unit();
    accumulator.add(x, y);
    progress.advance();
  }
  geo::DivergenceFit fit = accumulator.finish();
  if (errors_wanted) {
    for (int frame : frames) {
      const auto [x, y] = read_frame(frame);
      const auto [error, change] = accumulator.frame_rms_error(fit, x, y);
      fit.frame_rms_error.push_back(error);
      fit.frame_rms_change.push_back(change);
      progress.advance();
    }
  }
  image::Map beta = fit.beta;
  beta.set_unit(unit);
  image::write_map(beta, options.out);
  if (!options.pcc.empty()) image::write_map(fit.pearson, options.pcc);
  if (!options.errors.empty()) {
    std::vector<double> frame_numbers(frames.begin(), frames.end());
    write_csv(options.errors, {"frame", "rms_error", "rms_change"},
              {frame_numbers, fit.frame_rms_error, fit.frame_rms_change});
  }
  progress.advance();
  progress.finish();
  if (options.json) print_fit(options, frames, beta, fit);
}

// ---------------------------------------------------------------------------------------------------

struct EvalOptions {
  std::string neutral, beta, rig, rest, mesh, out;
  int padding = 2;
  bool json = false;
  OutputFlags output;
};

void run_eval(const EvalOptions& options) {
  require_float_image(options.out, "--out");
  check_output(options.out, options.output.policy());
  Progress progress("evaluating " + options.mesh, 4);
  if (options.rig.empty() == (options.neutral.empty() || options.beta.empty())) {
    throw Error(ErrorCode::kInvalidArgument, "geo eval: give --rig, or both --neutral and --beta");
  }
  image::Map neutral, beta;
  if (!options.rig.empty()) {
    rig::Rig rig = rig::read_rig(options.rig);
    if (!rig.beta) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--rig {}: no fitted β (build the rig with --beta BETA.exr)", options.rig));
    }
    neutral = std::move(rig.neutral_haemoglobin);
    beta = std::move(*rig.beta);
  } else {
    neutral = read_checked_quantity(options.neutral, "haemoglobin", "geo eval --neutral");
    beta = read_checked_quantity(options.beta, "beta", "geo eval --beta");
  }
  if (beta.width() != neutral.width() || beta.height() != neutral.height()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--beta {} is {} x {} but --neutral {} is {} x {}", options.beta, beta.width(),
                            beta.height(), options.neutral, neutral.width(), neutral.height()));
  }
  progress.advance();
  LoadedMesh rest = load_mesh(options.rest);
  LoadedMesh frame = load_mesh(options.mesh);
  geo::check_same_topology(rest.mesh, frame.mesh, options.rest, options.mesh);
  require_uvs(rest.mesh, options.rest, "geo eval");
  progress.advance();
  const geo::DivergenceOperator divergence(rest.mesh);
  geo::DivergenceFrame result;
  divergence.apply(frame.mesh.positions, result);
  const geo::UvRaster raster =
      geo::rasterize_uv(rest.mesh, neutral.width(), neutral.height(), {options.padding});
  const image::Map div = geo::bake_vertex_values(raster, {result.vertex}, {"divergence"});
  progress.advance();
  const image::Map h = geo::divergence_haemoglobin(neutral, beta, div);
  image::write_map(h, options.out);
  progress.advance();
  progress.finish();
  print_warnings(rest.warnings, options.json);
  if (options.json) {
    nlohmann::json out = {{"out", options.out},
                          {"width", h.width()},
                          {"height", h.height()},
                          {"haemoglobin", summary(map_values(h, 0))},
                          {"divergence", summary(result.vertex)},
                          {"warnings", rest.warnings}};
    std::cout << out.dump(2) << "\n";
  }
}

// ---------------------------------------------------------------------------------------------------

// `geo divergence`: its options.
Run add_geo_divergence(CLI::App* geo_verb) {
  auto div = std::make_shared<DivergenceOptions>();
  CLI::App* d =
      geo_verb->add_subcommand("divergence", "Surface divergence of a mesh relative to a rest mesh");
  d->add_option("--rest", div->rest, "Rest (neutral) mesh, .obj or .ply")->required();
  d->add_option("--mesh", div->mesh, "Deformed mesh with the rest mesh's topology")->required();
  d->add_option("--out", div->out, "Output: .csv (per vertex or face) or an image (per texel)")->required();
  d->add_option("--per", div->per, "vertex, face or texel (default: from --out)")
      ->check(CLI::IsMember({"vertex", "face", "texel"}));
  d->add_option("--size", div->size, "Texture size for --per texel (square)");
  d->add_option("--padding", div->padding, "Texels of seam-aware padding around UV charts")
      ->check(CLI::NonNegativeNumber);
  d->add_option("--method", div->method, "mesh (deformation gradient) or image (geometry-image method)")
      ->check(CLI::IsMember({"mesh", "image"}));
  d->add_option("--sigma", div->sigma, "Geometry-image method: orthogonal smoothing in texels");
  d->add_option("--preview", div->preview,
                "Also write a colour picture (PNG): blue compresses, red stretches");
  d->add_option("--preview-range", div->preview_range, "Divergence shown as full blue / red in --preview")
      ->check(CLI::PositiveNumber);
  d->add_flag("--json", div->json, "Machine-readable summary on stdout");
  add_output_flags(d, div->output);
  return [d, div] {
    if (d->parsed()) run_divergence(*div);
  };
}

// `geo curvature`: its options.
Run add_geo_curvature(CLI::App* geo_verb) {
  auto curv = std::make_shared<CurvatureOptions>();
  CLI::App* c = geo_verb->add_subcommand("curvature", "Gaussian, mean and principal curvatures of a mesh");
  c->add_option("--mesh", curv->mesh, "Mesh, .obj or .ply")->required();
  c->add_option("--out", curv->out, "Output: .csv (per vertex) or an image (per texel)")->required();
  c->add_option("--per", curv->per, "vertex or texel (default: from --out)")
      ->check(CLI::IsMember({"vertex", "texel"}));
  c->add_option("--size", curv->size, "Texture size for --per texel (square)");
  c->add_option("--padding", curv->padding, "Texels of seam-aware padding around UV charts")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--method", curv->method,
                "mesh (angle defect, cotangent Laplacian) or image (geometry image)")
      ->check(CLI::IsMember({"mesh", "image"}));
  c->add_option("--sigma", curv->sigma, "Geometry-image method: orthogonal smoothing in texels");
  c->add_flag("--json", curv->json, "Machine-readable summary on stdout");
  add_output_flags(c, curv->output);
  return [c, curv] {
    if (c->parsed()) run_curvature(*curv);
  };
}

// `geo fit`: its options.
Run add_geo_fit(CLI::App* geo_verb) {
  auto fit = std::make_shared<FitOptions>();
  CLI::App* f =
      geo_verb->add_subcommand("fit", "Per-texel β (haemoglobin per unit divergence) from frame sequences");
  f->add_option("--divergence", fit->divergence, "Divergence maps, a pattern such as 'div.%04d.exr'")
      ->required();
  f->add_option("--haemoglobin", fit->haemoglobin, "Haemoglobin maps, a pattern such as 'H.%04d.exr'")
      ->required();
  f->add_option("--frames", fit->frames,
                "Frames: N, A-B, A-BxSTEP (or A-B:STEP), comma-separated; the first is the reference")
      ->required();
  f->add_option(
      "--channel", fit->channel,
      "Predictor channel of multi-channel maps (divergence; gaussian or mean to fit curvature instead)");
  f->add_option("--out", fit->out, "β map to write")->required();
  f->add_option("--pcc", fit->pcc, "Per-texel Pearson correlation map to write");
  f->add_option("--errors", fit->errors, "Per-frame reconstruction error CSV to write");
  f->add_flag("--json", fit->json, "Machine-readable summary on stdout");
  add_output_flags(f, fit->output);
  return [f, fit] {
    if (f->parsed()) run_fit(*fit);
  };
}

// `geo eval`: its options.
Run add_geo_eval(CLI::App* geo_verb) {
  auto eval = std::make_shared<EvalOptions>();
  CLI::App* e =
      geo_verb->add_subcommand("eval", "H = H_neutral + β · divergence of a mesh relative to the neutral");
  e->add_option("--neutral", eval->neutral, "Neutral haemoglobin map (or --rig)");
  e->add_option("--beta", eval->beta, "β map (from geo fit), the neutral's size (or --rig)");
  e->add_option("--rig", eval->rig, "A rig folder holding the neutral and a fitted β (rig build --beta)");
  e->add_option("--rest", eval->rest, "Neutral mesh with UVs")->required();
  e->add_option("--mesh", eval->mesh, "Deformed mesh")->required();
  e->add_option("--out", eval->out, "Haemoglobin map to write")->required();
  e->add_option("--padding", eval->padding, "Texels of seam-aware padding around UV charts")
      ->check(CLI::NonNegativeNumber);
  e->add_flag("--json", eval->json, "Machine-readable summary on stdout");
  add_output_flags(e, eval->output);
  return [e, eval] {
    if (e->parsed()) run_eval(*eval);
  };
}

Run add_geo(CLI::App& app) {
  CLI::App* geo_verb =
      app.add_subcommand("geo", "Geometric model: surface divergence, curvature, fit, evaluation");
  geo_verb->require_subcommand(1);

  const std::vector<Run> runs = {add_geo_divergence(geo_verb), add_geo_curvature(geo_verb),
                                 add_geo_fit(geo_verb), add_geo_eval(geo_verb)};
  return [runs] {
    for (const Run& run : runs)
      run();
  };
}

const VerbRegistration registration("geo", 40, add_geo);

}  // namespace

}  // namespace perfuse::cli
