// perfuse session refine SESSION [--frames 1-150] --out-dir D: D/refined_NNNN.obj, each frame's mesh
// after photometric refinement (docs/science.md §5).
// The verb family's overview: verb_session.cpp.
#include <cstdio>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/capture/mesh_refinement.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/write_mesh.h"
#include "perfuse/image/io.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

void run_refine(const SessionOptions& options) {
  const Session session = read_session(options.session);
  const std::set<int> wanted = parse_frames(options.frames, session);
  const fs::path out_dir(options.out_dir);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  std::vector<FrameOutputs> outputs;
  for (int id : wanted)
    outputs.push_back({id, {out_dir / fmt::format("refined_{:04d}.obj", id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output.policy());
  const auto refine_frame = [&](std::size_t f) {
    const int id = outputs[f].frame;
    const fs::path& target = outputs[f].outputs.front();
    {
      const SessionFrame* frame = session.find_frame(id);
      if (!frame) throw Error(ErrorCode::kInvalidArgument, fmt::format("frame {} is not in the session", id));
      {
        geometry::Mesh mesh = geometry::read_mesh(frame->mesh);
        std::vector<image::Map> images;
        std::vector<const image::Map*> pointers;
        for (const Camera& camera : session.cameras) {
          const auto path = frame->images.find(camera.name);
          if (path == frame->images.end() || !fs::exists(path->second)) {
            throw Error(ErrorCode::kFileNotFound,
                        fmt::format("frame {}: camera {} has no image", id, camera.name));
          }
          images.push_back(image::read_map(path->second));
        }
        for (const auto& image : images)
          pointers.push_back(&image);
        const RefinementResult result = refine_mesh(mesh, session.cameras, pointers);
        mesh.positions = result.positions;
        geometry::write_obj(mesh, target);
        std::fprintf(stderr,
                     "perfuse: frame %d refined (%d iterations, %d vertices refined, last mean movement "
                     "%.4g)\n",
                     id, int(result.iterations), int(result.photometric_vertices),
                     result.mean_movement.back());
      }
    }
  };
  run_frames(outputs, plan, refine_frame, frame_printer(stdout)).throw_if_failed();
}

}  // namespace

Run add_session_refine(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* refine = session->add_subcommand("refine", "Photometric refinement of each frame's mesh");
  refine->add_option("SESSION", options->session, "Session folder or its perfuse_session.json")->required();
  refine->add_option("--frames", options->frames, "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  refine->add_option("--out-dir", options->out_dir, "Folder for refined_NNNN.obj")->required();
  add_output_flags(refine, options->output, true);
  return [refine, options] {
    if (refine->parsed()) run_refine(*options);
  };
}

}  // namespace perfuse::cli
