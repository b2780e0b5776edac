// perfuse geo eval — H = H_neutral + β · divergence of a mesh relative to the neutral.
// The family's overview: verb_geo.cpp.
#include <iostream>

#include "geo_verbs.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/divergence_haemoglobin.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/surface_divergence.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/rig_folder.h"

namespace perfuse::cli {

namespace {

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

}  // namespace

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

}  // namespace perfuse::cli
