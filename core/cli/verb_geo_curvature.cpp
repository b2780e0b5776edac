// perfuse geo curvature — Gaussian, mean and principal curvatures of a mesh, per vertex or texel.
// The family's overview: verb_geo.cpp.
#include <iostream>

#include "geo_verbs.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/dilate_map.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_curvature.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/principal_curvatures.h"
#include "perfuse/geometry/rasterize_uv.h"

namespace perfuse::cli {

namespace {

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
  check_texel_output(per, options.method, options.size, options.out);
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
  finish_report(progress, report, warnings, options.json);
}

}  // namespace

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

}  // namespace perfuse::cli
