// perfuse session align SESSION [--frames 1-150] --out-dir D: D/align_NNNN.json per frame, the rigid
// transform (point-to-plane ICP) taking that frame's mesh onto the first frame's.
// The verb family's overview: verb_session.cpp.
#include <cstdio>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/capture/mesh_icp.h"
#include "perfuse/geometry/read_mesh.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

void run_align(const SessionOptions& options) {
  const Session session = read_session(options.session);
  const std::set<int> wanted = parse_frames(options.frames, session);
  const fs::path out_dir(options.out_dir);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  const SessionFrame& reference = session.frames.front();
  const geometry::Mesh target = geometry::read_mesh(reference.mesh);
  std::FILE* progress = options.json ? stderr : stdout;
  nlohmann::ordered_json report = nlohmann::ordered_json::array();
  std::vector<FrameOutputs> outputs;
  for (int id : wanted)
    outputs.push_back({id, {out_dir / fmt::format("align_{:04d}.json", id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output.policy());
  const auto align_frame = [&](std::size_t f) {
    const int id = outputs[f].frame;
    const fs::path& target_file = outputs[f].outputs.front();
    const SessionFrame* frame = session.find_frame(id);
    if (!frame) throw Error(ErrorCode::kInvalidArgument, fmt::format("frame {} is not in the session", id));
    {
      {
        const IcpResult result = rigid_icp(geometry::read_mesh(frame->mesh).positions, target);
        nlohmann::ordered_json doc{
            {"frame", id},
            {"reference_frame", reference.id},
            {"description", "X_reference = R X_frame + t (R row-major), point-to-plane ICP"},
            {"rotation", result.transform.rotation},
            {"translation", result.transform.translation},
            {"rms_distance", result.rms_distance},
            {"iterations", result.iterations},
            {"converged", result.converged}};
        const std::string text = doc.dump(2) + "\n";
        write_text_atomically(target_file, text);
        report.push_back(doc);
      }
    }
  };
  const SequenceReport sequence = run_frames(outputs, plan, align_frame, frame_printer(progress));
  if (options.json) std::cout << nlohmann::ordered_json{{"frames", report}}.dump(2) << "\n";
  sequence.throw_if_failed();
}

}  // namespace

Run add_session_align(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* align = session->add_subcommand("align", "Rigid ICP of each frame's mesh to the first frame's");
  align->add_option("SESSION", options->session, "Session folder or its perfuse_session.json")->required();
  align->add_option("--frames", options->frames, "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  align->add_option("--out-dir", options->out_dir, "Folder for align_NNNN.json")->required();
  add_output_flags(align, options->output, true);
  align->add_flag("--json", options->json, "Machine-readable summary on stdout");
  return [align, options] {
    if (align->parsed()) run_align(*options);
  };
}

}  // namespace perfuse::cli
