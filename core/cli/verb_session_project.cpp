// perfuse session project SESSION --frames 1-150 --out-dir D …: every camera into UV space, one EXR
// per frame (D/frame_NNNN.exr, atomically; --skip-existing keeps what is there): parsed into
// capture::project_session (perfuse/capture/project_session.h), which does the work.
// The verb family's overview: verb_session.cpp.
#include <cstdio>
#include <iostream>
#include <string>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/capture/project_session.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

void run_project(const SessionOptions& options) {
  const Session session = read_session(options.session);
  ProjectSessionOptions run;
  run.frames = parse_frames(options.frames, session);
  run.allow_missing_frames = options.allow_missing_frames;
  run.out_dir = options.out_dir;
  SessionProjectionOptions& projection = run.projection;
  if (!options.uv_size.empty())
    std::tie(projection.projection.width, projection.projection.height) =
        parse_size(options.uv_size, "--uv-size");
  else
    projection.projection.width = projection.projection.height = 0;  // the session's
  projection.projection.max_views = options.views;
  projection.projection.weight_power = options.power;
  projection.allow_missing_views = options.allow_missing_views;
  projection.uv = options.uv;
  projection.facing_camera = options.facing_camera;
  run.lookup_table = options.lut;
  run.invert = !options.no_inversion;
  run.resolve_folds = !options.no_fold_continuity;
  run.output = options.output.policy();
  run.warn = [](const std::string& warning) {
    std::fprintf(stderr, "perfuse: warning: %s\n", warning.c_str());
  };
  // One line per frame on stdout (stderr with --json), a failed frame's error on stderr.
  std::FILE* progress = options.json ? stderr : stdout;
  const ProjectSessionResult result = project_session(
      session, run, [&](const ProjectedSessionFrame& frame, std::size_t done, std::size_t total) {
        frame_printer(progress)(
            {frame.frame, frame.status, frame.message, ErrorCode::kInvalidArgument, frame.seconds}, done,
            total);
      });
  if (options.json) {
    nlohmann::ordered_json report = nlohmann::ordered_json::array();
    for (const ProjectedSessionFrame& frame : result.frames)
      report.push_back({{"frame", frame.frame},
                        {"status", frame_status_name(frame.status)},
                        {"file", frame.file.string()},
                        {"seconds", frame.seconds},
                        {"texels", frame.stats.texels},
                        {"texels_seen", frame.stats.texels_seen},
                        {"rays", frame.stats.rays},
                        {"message", frame.message}});
    std::cout << nlohmann::ordered_json{{"frames", report}}.dump(2) << "\n";
  }
  result.report.throw_if_failed();
}

}  // namespace

Run add_session_project(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* project =
      session->add_subcommand("project", "Project every camera into UV space, one EXR per frame");
  project->add_option("SESSION", options->session, "Session folder or its perfuse_session.json")->required();
  project->add_option("--frames", options->frames, "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  project->add_option("--out-dir", options->out_dir, "Folder for frame_NNNN.exr")->required();
  add_output_flags(project, options->output, true);
  project->add_flag("--allow-missing-frames", options->allow_missing_frames,
                    "Skip frame ids the session lacks instead of failing");
  project->add_flag("--allow-missing-views", options->allow_missing_views,
                    "Project a frame from the cameras that have an image instead of failing");
  project->add_option("--views", options->views, "Views blended per texel (k)")->check(CLI::Range(1, 64));
  project->add_option("--power", options->power, "p in the view weight (n.v)^p")
      ->check(CLI::Range(0.01, 1000.0));
  project->add_option("--uv-size", options->uv_size, "UV map size W or WxH (default: the session's)");
  project
      ->add_option("--uv", options->uv,
                   "mesh: the meshes' UVs; cylindrical: ICP to the first frame, axes, cylindrical map")
      ->check(CLI::IsMember({"mesh", "cylindrical"}));
  project->add_option("--facing-camera", options->facing_camera,
                      "With --uv cylindrical: the camera facing the face (default: the mean of all)");
  project->add_option("--lut", options->lut,
                      "Skin LUT for the per-texel inversion (default: the manifest's lookup_table)");
  project->add_flag("--no-fold-continuity", options->no_fold_continuity,
                    "At a fold, keep the dominant sheet's answer instead of choosing by continuity with "
                    "the texels around it");
  project->add_flag("--no-inversion", options->no_inversion,
                    "Project colour only, even when the session names a lookup table");
  project->add_flag("--json", options->json, "Machine-readable summary on stdout");
  return [project, options] {
    if (project->parsed()) run_project(*options);
  };
}

}  // namespace perfuse::cli
