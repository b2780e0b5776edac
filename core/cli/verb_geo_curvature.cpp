// perfuse geo curvature — Gaussian, mean and principal curvatures of a mesh, per vertex or texel
// (perfuse/geometry/texel_curvature.h).
// The family's overview: verb_geo.cpp.
#include <iostream>

#include "geo_verbs.h"
#include "perfuse/geometry/texel_curvature.h"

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
  const std::vector<std::string>& names = geo::kCurvatureNames;
  // The mesh method's per-vertex curvatures (the image method's come from the geometry image).
  const std::vector<std::vector<double>> columns =
      options.method == "mesh" ? geo::vertex_curvatures(loaded.mesh) : std::vector<std::vector<double>>{};
  progress.advance();
  if (per == "vertex") {
    write_csv(options.out, names, columns);
    for (std::size_t c = 0; c < names.size(); ++c)
      report[names[c]] = summary(columns[c]);
  } else {
    require_uvs(loaded.mesh, options.mesh, "--per texel");
    const geo::TexelBakeOptions texel =
        texel_options(options.size, options.method, options.padding, options.sigma);
    const image::Map map = geo::texel_curvature(loaded.mesh, texel, columns).map;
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
