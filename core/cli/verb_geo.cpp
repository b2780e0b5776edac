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
#include <vector>

#include "geo_verbs.h"

namespace perfuse::cli {

namespace {

Run add_geo(CLI::App& app) {
  CLI::App* geo_verb =
      app.add_subcommand("geo", "Geometric model: surface divergence, curvature, fit, evaluation");
  geo_verb->require_subcommand(1);

  return run_chosen({add_geo_divergence(geo_verb), add_geo_curvature(geo_verb), add_geo_fit(geo_verb),
                     add_geo_eval(geo_verb)});
}

const VerbRegistration registration("geo", 40, add_geo);

}  // namespace

}  // namespace perfuse::cli
