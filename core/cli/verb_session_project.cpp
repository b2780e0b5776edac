// perfuse session project SESSION --frames 1-150 --out-dir D …: every camera into UV space, one EXR
// per frame (D/frame_NNNN.exr, atomically; --skip-existing keeps what is there).
// The verb family's overview: verb_session.cpp.
#include <cstdio>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "perfuse/capture/session_projection.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/io.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

void run_project(const SessionOptions& options) {
  const Session session = read_session(options.session);
  const std::set<int> wanted = parse_frames(options.frames, session);
  std::vector<const SessionFrame*> frames;
  std::vector<int> missing;
  for (int id : wanted) {
    const SessionFrame* frame = session.find_frame(id);
    frame ? frames.push_back(frame) : missing.push_back(id);
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 20; ++i)
      list += (i ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > 20) list += fmt::format(", … ({} in all)", missing.size());
    if (!options.allow_missing_frames) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: frames not in the session: {} (--allow-missing-frames skips them)",
                              session.manifest.string(), list));
    }
    std::fprintf(stderr, "perfuse: warning: skipping frames not in the session: %s\n", list.c_str());
  }
  const fs::path out_dir(options.out_dir);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  ProjectionOptions projection;
  projection.width = session.uv_width, projection.height = session.uv_height;
  if (!options.uv_size.empty())
    std::tie(projection.width, projection.height) = parse_size(options.uv_size, "--uv-size");
  projection.max_views = options.views;
  projection.weight_power = options.power;
  std::FILE* progress = options.json ? stderr : stdout;
  nlohmann::ordered_json report = nlohmann::ordered_json::array();
  ProjectionCache cache;  // frames sharing their UV layout reuse one raster
  SessionProjectionOptions session_projection;
  session_projection.projection = projection;
  session_projection.allow_missing_views = options.allow_missing_views;
  session_projection.uv = options.uv;
  session_projection.facing_camera = options.facing_camera;
  // The per-texel chromophore inversion (docs/science.md §3) of the projected colour, when there is a skin
  // LUT: haemoglobin, melanin, confidence, and the inversion's shading as the irradiance.
  ProjectedFrameStep invert;
  std::optional<SkinInverse> inverse;
  const fs::path lut = !options.lut.empty()   ? fs::path(options.lut)
                       : session.lookup_table ? *session.lookup_table
                                              : fs::path();
  if (!options.no_inversion && !lut.empty()) {
    if (!fs::exists(lut)) {
      throw Error(ErrorCode::kFileNotFound,
                  fmt::format("{}: no such lookup table ({})", lut.string(),
                              options.lut.empty() ? "the manifest's lookup_table" : "--lut"));
    }
    check_image_kind(lut.string(), {"skin_table"},
                     options.lut.empty() ? "the manifest's lookup_table" : "session project --lut");
    NormalisedSkinTable table(image::read_map(lut), Normalisation::kSpherical, lut.string());
    inverse.emplace(std::move(table), InverseOptions{});
    invert = [&](const ProjectedFrame& projected) {
      InversionOptions inversion;
      inversion.resolve_folds = !options.no_fold_continuity;
      InversionMaps maps =
          invert_photo(projected.colour, *inverse, nullptr, inversion, "the projected frame");
      maps.shading.set_channel_name(0, "irradiance");
      image::Map confidence = maps.confidence.select_channels({"confidence"});
      return std::vector<image::Map>{std::move(maps.haemoglobin), std::move(maps.melanin),
                                     std::move(maps.shading), std::move(confidence)};
    };
  }
  std::vector<FrameOutputs> outputs;
  for (const SessionFrame* frame : frames)
    outputs.push_back({frame->id, {out_dir / fmt::format("frame_{:04d}.exr", frame->id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output.policy());
  std::vector<ProjectionStats> stats(frames.size());
  const SequenceReport sequence = run_frames(
      outputs, plan,
      [&](std::size_t f) {
        const SessionFrame* frame = frames[f];
        stats[f] = project_session_frame(session, *frame, session_projection, invert,
                                         outputs[f].outputs.front(), &cache);
        for (std::size_t c = 0; c < stats[f].camera_texels.size(); ++c) {
          if (stats[f].camera_texels[c] == 0 && frame->images.count(session.cameras[c].name)) {
            std::fprintf(stderr, "perfuse: warning: frame %d: camera %s sees no texel of the mesh\n",
                         frame->id, session.cameras[c].name.c_str());
          }
        }
      },
      [&](const FrameResult& result, std::size_t done, std::size_t total) {
        if (result.status == FrameStatus::kFailed)
          std::fprintf(stderr, "perfuse: error: frame %d: %s\n", result.frame, result.message.c_str());
        std::fprintf(progress, "progress: %zu/%zu frame %d %s %.3f s\n", done, total, result.frame,
                     frame_status_name(result.status), result.seconds);
        std::fflush(progress);
        const ProjectionStats& s = stats[done - 1];
        report.push_back({{"frame", result.frame},
                          {"status", frame_status_name(result.status)},
                          {"file", outputs[done - 1].outputs.front().string()},
                          {"seconds", result.seconds},
                          {"texels", s.texels},
                          {"texels_seen", s.texels_seen},
                          {"rays", s.rays},
                          {"message", result.message}});
      });
  if (options.json) std::cout << nlohmann::ordered_json{{"frames", report}}.dump(2) << "\n";
  sequence.throw_if_failed();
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
