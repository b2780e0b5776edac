// perfuse geo divergence — surface divergence of a mesh relative to a rest mesh, per vertex, face or texel.
// The family's overview: verb_geo.cpp.
#include <iostream>

#include "geo_verbs.h"
#include "perfuse/geometry/surface_divergence.h"
#include "perfuse/geometry/texel_divergence.h"

namespace perfuse::cli {

namespace {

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
  const geo::TexelBakeOptions texel =
      texel_options(options.size, options.method, options.padding, options.sigma);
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
  check_texel_output(per, options.method, options.size, options.out);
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
  finish_report(progress, report, warnings, options.json);
}

}  // namespace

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

}  // namespace perfuse::cli
