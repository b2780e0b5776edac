// perfuse session validate | project | align | refine | track | multiplex | simulate | from-take — capture
// sessions into UV space (docs/sessions.md).
//
//   perfuse session validate SESSION [--frames 1-150] [--allow-missing-views] [--json]
//   perfuse session project SESSION --frames 1-150 --out-dir D [--skip-existing | --overwrite]
//   [--allow-missing-frames]
//       [--allow-missing-views] [--views 3] [--power 4] [--uv-size W[xH]] [--uv mesh|cylindrical]
//       [--facing-camera NAME] [--json]
//   perfuse session align SESSION [--frames 1-150] --out-dir D [--skip-existing | --overwrite] [--json]
//   perfuse session track IN_DIR [--frames 1-150] --out-dir D [--channel G] [--skip-existing | --overwrite]
//   perfuse session refine SESSION [--frames 1-150] --out-dir D [--skip-existing | --overwrite]
//   perfuse session multiplex IN_DIR --capture-period P --expression-period T --out-dir D [--overwrite]
//   perfuse session simulate --out-dir D [--frames 3] [--cameras 4] [--image-size 320x256] [--uv-size 256]
//       [--k1 -0.2] [--k2 0.08] [--rig colmap|opencv] [--overwrite]
//
// Every verb that writes refuses an existing output unless --overwrite; the per-frame ones keep what is
// there with --skip-existing (perfuse/base/sequence.h).
//   perfuse session from-take TAKE --rig RIG --meshes PATTERN [--out-dir D] [--camera REC=RIG ...]
//       [--dark REC=DARK.exr ...] [--frames RANGE] [--lut LUT.exr] [--calibration camera.json]
//       [--uv-size N] [--frames-in-flight N] [--chunk | --merge] [--overwrite] [--json]
//
// `from-take` makes a recorder take (session.json, raw TIFFs) into a session: every raw frame developed
// (dark model, data numbers scaled, bilinear demosaicing) into images/RIG_CAMERA/NNNN.exr, the rig and
// meshes copied in, a contact sheet, perfuse_session.json written last (take_session.h); one progress
// line per frame group on stderr. A raw frame that cannot be developed is left out, listed, and makes
// the exit code 1. Frames are developed --frames-in-flight at a time; over a farm, each task runs
// `--chunk --frames RANGE` (no manifest: a chunk record under chunks/), then one `--merge` with the same
// options writes the contact sheet and the manifest, the same bytes as one run (take_session.h).
//
// `project` writes one EXR per frame, D/frame_NNNN.exr, atomically; frames already there are kept with
// --skip-existing (a farm task that is retried redoes only what is missing). It prints one line per frame,
//   progress: DONE/TOTAL frame ID written|skipped|failed SECONDS s
// (stdout, or stderr with --json), goes on past a failed frame and exits 1 when any frame failed.
// `align` writes D/align_NNNN.json per frame: the rigid transform (point-to-plane ICP) taking that frame's
// mesh onto the first frame's. `track` reads `project`'s frame_NNNN.exr, computes DIS optical flow between
// `refine` writes D/refined_NNNN.obj: the frame's mesh after photometric refinement (docs/science.md §5,
// Eq 7.2–7.5). `track` reads `project`'s frame_NNNN.exr, computes DIS optical flow between consecutive
// frames, composes it to the first frame of the range and writes D/tracked_NNNN.exr: every channel warped
// onto the first frame's texels, plus flow_x, flow_y (sequential: one task per range).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "name_values.h"
#include "output_flags.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/sequence.h"
#include "perfuse/base/version.h"
#include "perfuse/capture/mesh_icp.h"
#include "perfuse/capture/mesh_refinement.h"
#include "perfuse/capture/session_manifest.h"
#include "perfuse/capture/session_projection.h"
#include "perfuse/capture/session_simulation.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/capture/take_session.h"
#include "perfuse/capture/time_multiplex.h"
#include "perfuse/capture/uv_flow.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/write_mesh.h"
#include "perfuse/image/io.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

struct SessionOptions {
  std::string session;
  std::string frames;
  std::string out_dir;
  bool json = false;
  OutputFlags output;
  bool allow_missing_frames = false;
  bool allow_missing_views = false;
  int views = 3;
  double power = 4.0;
  std::string uv_size;
  // simulate
  int simulate_frames = 3, cameras = 4;
  std::string image_size = "320x256";
  int simulate_uv = 256;
  double k1 = -0.2, k2 = 0.08;
  std::string rig = "colmap";
  std::string channel;
  std::string uv = "mesh", facing_camera;
  double capture_period = 0, expression_period = 0;
  // project: the chromophore inversion of the projected colour (the manifest's lookup_table, or --lut)
  std::string lut;
  bool no_inversion = false;
  bool no_fold_continuity = false;
  // from-take
  std::string rig_path, meshes, calibration;
  std::vector<std::string> camera_names, darks;
  // --camera and --dark split in the parse callback (a malformed one is a usage error, exit 2).
  std::vector<std::pair<std::string, std::string>> parsed_cameras, parsed_darks;
  int frames_in_flight = 0;
  bool chunk = false, merge = false;
};

// "1-150", "7", "1-10,20,30-40x2" (perfuse/base/frame_list.h) → the sorted set of ids.
std::set<int> parse_frame_ids(const std::string& text) {
  const std::vector<int> frames = parse_frame_list(text);
  return std::set<int>(frames.begin(), frames.end());
}

// As parse_frame_ids; empty: every frame of the session.
std::set<int> parse_frames(const std::string& text, const Session& session) {
  if (!text.empty()) return parse_frame_ids(text);
  std::set<int> ids;
  for (const SessionFrame& frame : session.frames)
    ids.insert(frame.id);
  return ids;
}

std::pair<int, int> parse_size(const std::string& text, const char* option) {
  int width = 0, height = 0;
  char x = 0, extra = 0;
  const int fields = std::sscanf(text.c_str(), "%d%c%d%c", &width, &x, &height, &extra);
  if (fields == 1) height = width;
  if (!((fields == 1) || (fields == 3 && (x == 'x' || x == 'X'))) || width < 1 || height < 1 ||
      width > 65536 || height > 65536) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} \"{}\": expected W or WxH, each 1 … 65536", option, text));
  }
  return {width, height};
}

// The per-frame line of project, align and refine: "progress: DONE/TOTAL frame ID written|skipped|failed
// SECONDS s" on `stream`, and a failed frame's error on stderr.
FrameCallback frame_printer(std::FILE* stream) {
  return [stream](const FrameResult& result, std::size_t done, std::size_t total) {
    if (result.status == FrameStatus::kFailed)
      std::fprintf(stderr, "perfuse: error: frame %d: %s\n", result.frame, result.message.c_str());
    std::fprintf(stream, "progress: %zu/%zu frame %d %s %.3f s\n", done, total, result.frame,
                 frame_status_name(result.status), result.seconds);
    std::fflush(stream);
  };
}

void run_validate(const SessionOptions& options) {
  const Session session = read_session(options.session);
  const std::set<int> wanted = parse_frames(options.frames, session);
  std::vector<SessionProblem> problems = check_session_files(session, *wanted.begin(), *wanted.rbegin());
  // With --allow-missing-views a camera the manifest gives no image for a frame (a frame the recorder
  // lost) is what `project --allow-missing-views` expects: listed, not a problem.
  std::vector<SessionProblem> missing_views;
  if (options.allow_missing_views) {
    const auto is_missing_view = [](const SessionProblem& p) { return p.message == kNoImageInManifest; };
    std::copy_if(problems.begin(), problems.end(), std::back_inserter(missing_views), is_missing_view);
    problems.erase(std::remove_if(problems.begin(), problems.end(), is_missing_view), problems.end());
  }
  std::vector<int> missing_frames;
  for (int id : wanted) {
    if (!session.find_frame(id)) missing_frames.push_back(id);
  }
  if (options.json) {
    nlohmann::ordered_json doc;
    doc["session"] = session.manifest.string();
    doc["cameras"] = nlohmann::ordered_json::array();
    for (const Camera& camera : session.cameras)
      doc["cameras"].push_back(camera.name);
    doc["frames"] = session.frames.size();
    doc["missing_frames"] = missing_frames;
    doc["problems"] = nlohmann::ordered_json::array();
    for (const SessionProblem& p : problems)
      doc["problems"].push_back({{"frame", p.frame}, {"camera", p.camera}, {"message", p.message}});
    if (options.allow_missing_views) {
      doc["missing_views"] = nlohmann::ordered_json::array();
      for (const SessionProblem& p : missing_views)
        doc["missing_views"].push_back({{"frame", p.frame}, {"camera", p.camera}});
    }
    doc["valid"] = problems.empty() && missing_frames.empty();
    std::cout << doc.dump(2) << "\n";
  } else {
    std::cout << fmt::format("session {}: {} cameras, {} frames (ids {}–{}), UV {} × {}\n",
                             session.manifest.string(), session.cameras.size(), session.frames.size(),
                             session.frames.front().id, session.frames.back().id, session.uv_width,
                             session.uv_height);
    for (int id : missing_frames)
      std::cout << fmt::format("missing: frame {} is not in the manifest\n", id);
    for (const SessionProblem& p : missing_views)
      std::cout << fmt::format("missing view: frame {}: camera {} has no image (allowed)\n", p.frame,
                               p.camera);
    for (const SessionProblem& p : problems) {
      std::cout << fmt::format("problem: {}{}{}\n", p.frame >= 0 ? fmt::format("frame {}: ", p.frame) : "",
                               p.camera.empty() ? "" : fmt::format("camera {}: ", p.camera), p.message);
    }
  }
  if (!problems.empty() || !missing_frames.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: {} problem(s), {} missing frame(s)", session.manifest.string(),
                            problems.size(), missing_frames.size()));
  }
}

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

void run_simulate(const SessionOptions& options) {
  SessionSimulationOptions simulation;
  simulation.frames = options.simulate_frames;
  simulation.cameras = options.cameras;
  std::tie(simulation.image_width, simulation.image_height) = parse_size(options.image_size, "--image-size");
  simulation.uv_size = options.simulate_uv;
  simulation.k1 = options.k1, simulation.k2 = options.k2;
  simulation.rig_format = options.rig;
  // A simulated session is a folder of many files: replaced whole (made beside, then swapped in) with
  // --overwrite, refused otherwise.
  const fs::path folder = fs::absolute(options.out_dir).lexically_normal();
  std::error_code ec;
  const bool occupied = fs::exists(folder, ec) && !(fs::is_directory(folder, ec) && fs::is_empty(folder, ec));
  if (occupied && !options.output.overwrite) check_output(folder, options.output.policy());
  Session session;
  if (!occupied) {
    session = simulate_session(folder, simulation);
  } else {
    const fs::path fresh = temporary_path_beside(folder), old = temporary_path_beside(folder);
    try {
      simulate_session(fresh, simulation);
      fs::rename(folder, old);
      fs::rename(fresh, folder);
    } catch (...) {
      fs::remove_all(fresh, ec);
      throw;
    }
    fs::remove_all(old, ec);
    session = read_session(folder);
  }
  if (options.json) {
    std::cout << nlohmann::ordered_json{{"session", session.manifest.string()},
                                        {"frames", session.frames.size()},
                                        {"cameras", session.cameras.size()}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << fmt::format("wrote {} ({} frames × {} cameras, ground truth texture.exr and truth.json)\n",
                             session.manifest.string(), session.frames.size(), session.cameras.size());
  }
}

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

void run_track(const SessionOptions& options) {
  const fs::path in_dir(options.session);
  std::set<int> wanted;
  if (options.frames.empty()) {
    for (const auto& entry : fs::directory_iterator(in_dir)) {
      int id = 0;
      char extra = 0;
      if (std::sscanf(entry.path().filename().c_str(), "frame_%d.ex%c", &id, &extra) == 2) wanted.insert(id);
    }
  } else {
    Session none;
    wanted = parse_frames(options.frames, none);
  }
  if (wanted.empty()) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no frame_NNNN.exr (the output of session project)", in_dir.string()));
  }
  const fs::path out_dir(options.out_dir);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  // Tracking composes the flow frame to frame, so every frame is read; the policy decides what is written.
  std::vector<FrameOutputs> outputs;
  for (int id : wanted)
    outputs.push_back({id, {out_dir / fmt::format("tracked_{:04d}.exr", id)}});
  const std::vector<FrameAction> plan = plan_frames(outputs, options.output.policy());
  FlowOptions flow_options;
  flow_options.channel = options.channel;
  image::Map previous, accumulated;
  std::size_t done = 0;
  for (int id : wanted) {
    const auto start = std::chrono::steady_clock::now();
    const fs::path source = in_dir / fmt::format("frame_{:04d}.exr", id);
    if (!fs::exists(source)) {
      throw Error(ErrorCode::kFileNotFound,
                  fmt::format("{}: no such file (tracking needs every frame of the range, in order)",
                              source.string()));
    }
    image::Map frame = image::read_map(source);
    if (flow_options.channel.empty()) {
      // Track the colour channels (R, G, B where present), not the geometry or bookkeeping ones.
      image::Map colour =
          frame.find_channel("R") >= 0 && frame.find_channel("G") >= 0 && frame.find_channel("B") >= 0
              ? frame.select_channels({"R", "G", "B"})
              : frame;
      accumulated = previous.empty()
                        ? image::Map(frame.width(), frame.height(), {"flow_x", "flow_y"}, 0.0f)
                        : compose_flow(accumulated, optical_flow(previous, colour, flow_options));
      previous = std::move(colour);
    } else {
      accumulated = previous.empty() ? image::Map(frame.width(), frame.height(), {"flow_x", "flow_y"}, 0.0f)
                                     : compose_flow(accumulated, optical_flow(previous, frame, flow_options));
      previous = frame;
    }
    const fs::path target = outputs[done].outputs.front();
    std::string status = "written";
    if (plan[done] == FrameAction::kSkip) {
      status = "skipped";
    } else {
      image::Map warped = warp_by_flow(frame, accumulated);
      std::vector<std::string> names = warped.channel_names();
      names.push_back("flow_x"), names.push_back("flow_y");
      image::Map out(frame.width(), frame.height(), names);
      out.set_color_space(frame.color_space());
      const std::size_t plane = out.pixel_count();
      std::copy(warped.data(), warped.data() + plane * warped.channels(), out.data());
      std::copy(accumulated.data(), accumulated.data() + 2 * plane, out.data() + plane * warped.channels());
      out.metadata() = frame.metadata();
      out.metadata()["perfuse:TrackedTo"] = image::MetadataValue::from_int(*wanted.begin());
      image::write_map(out, target);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stdout, "progress: %zu/%zu frame %d %s %.3f s\n", ++done, wanted.size(), id, status.c_str(),
                 seconds);
    std::fflush(stdout);
  }
}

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

// The frame ids of a folder's frame_NNNN.exr, ascending.
std::vector<int> frame_files(const fs::path& folder) {
  std::set<int> ids;
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      int id = 0;
      char extra = 0;
      if (std::sscanf(entry.path().filename().c_str(), "frame_%d.ex%c", &id, &extra) == 2) ids.insert(id);
    }
  }
  if (ids.empty()) {
    throw Error(ErrorCode::kFileNotFound,
                fmt::format("{}: no frame_NNNN.exr (the output of session project)", folder.string()));
  }
  return {ids.begin(), ids.end()};
}

void run_multiplex(const SessionOptions& options) {
  const fs::path in_dir(options.session), out_dir(options.out_dir);
  const std::vector<int> ids = frame_files(in_dir);
  const auto order =
      time_multiplex_order(static_cast<int>(ids.size()), options.capture_period, options.expression_period);
  if (!fs::is_directory(out_dir)) fs::create_directories(out_dir);
  std::vector<fs::path> outputs = {out_dir / "multiplex.json"};
  for (std::size_t k = 0; k < order.size(); ++k)
    outputs.push_back(out_dir / fmt::format("phase_{:04d}.exr", k));
  check_outputs(outputs, options.output.policy());
  nlohmann::ordered_json doc;
  doc["capture_period_s"] = options.capture_period;
  doc["expression_period_s"] = options.expression_period;
  doc["step_s"] = time_multiplex_step(options.capture_period, options.expression_period);
  doc["samples"] = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int id = ids[order[k].capture];
    const fs::path target = out_dir / fmt::format("phase_{:04d}.exr", k);
    image::Map frame = image::read_map(in_dir / fmt::format("frame_{:04d}.exr", id));
    frame.metadata()["perfuse:Phase"] = image::MetadataValue::from_float(static_cast<float>(order[k].phase));
    frame.metadata()["perfuse:Frame"] = image::MetadataValue::from_int(id);
    image::write_map(frame, target);
    doc["samples"].push_back(
        {{"sample", k}, {"frame", id}, {"phase_s", order[k].phase}, {"file", target.filename().string()}});
    std::fprintf(stdout, "progress: %zu/%zu frame %d written phase %.4f s\n", k + 1, order.size(), id,
                 order[k].phase);
  }
  const std::string text = doc.dump(2) + "\n";
  write_text_atomically(out_dir / "multiplex.json", text);
}

// Exit 1 after the summary when a raw frame the recorder wrote could not be developed: the session is
// written without it, but a technician must see that something on disk is bad.
void throw_if_views_failed(const TakeSessionReport& report) {
  if (const std::size_t failed = report.failures()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{} raw frame(s) could not be developed and were left out of {} (listed above)",
                            failed, report.session.manifest.string()));
  }
}

// The options of from-take as the core takes them: their syntax first (usage errors), then the files.
TakeSessionOptions take_session_options(const SessionOptions& options) {
  TakeSessionOptions conversion;
  conversion.rig = options.rig_path;
  conversion.meshes = options.meshes;
  conversion.out_dir = options.out_dir;
  for (const auto& [take_name, rig_name] : options.parsed_cameras) {
    if (!conversion.camera_names.emplace(take_name, rig_name).second)
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--camera {}={}: camera {} is named twice", take_name, rig_name, take_name));
  }
  for (const auto& [take_name, file] : options.parsed_darks) {
    if (!conversion.dark.emplace(take_name, file).second)
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--dark {}={}: camera {} is named twice", take_name, file, take_name));
  }
  for (const auto& [camera, file] : conversion.dark)
    check_image_kind(file, {"dark_model"}, "session from-take --dark " + camera);
  if (!options.lut.empty()) check_image_kind(options.lut, {"skin_table"}, "session from-take --lut");
  if (!options.calibration.empty())
    check_json_kind(options.calibration, {"camera_calibration"}, "session from-take --calibration");
  if (!options.frames.empty()) conversion.frames = parse_frame_ids(options.frames);
  if (!options.lut.empty()) conversion.lookup_table = fs::path(options.lut);
  if (!options.calibration.empty()) conversion.calibration = fs::path(options.calibration);
  if (!options.uv_size.empty())
    std::tie(conversion.uv_width, conversion.uv_height) = parse_size(options.uv_size, "--uv-size");
  conversion.overwrite = options.output.overwrite;
  conversion.frames_in_flight = options.frames_in_flight;
  conversion.step = options.chunk   ? TakeSessionStep::kChunk
                    : options.merge ? TakeSessionStep::kMerge
                                    : TakeSessionStep::kWhole;
  return conversion;
}

void print_take_json(const RecordedTake& take, const TakeSessionReport& report) {
  nlohmann::ordered_json doc;
  doc["session"] = report.session.manifest.string();
  doc["take"] = take.manifest.string();
  doc["cameras"] = report.camera_names;
  doc["frames"] = report.session.frames.size();
  doc["images_written"] = report.images_written;
  doc["contact_sheet"] = report.contact_sheet.string();
  if (!report.chunk_record.empty()) doc["chunk_record"] = report.chunk_record.string();
  if (!report.chunks_merged.empty()) {
    doc["chunks_merged"] = nlohmann::ordered_json::array();
    for (const fs::path& record : report.chunks_merged)
      doc["chunks_merged"].push_back(record.string());
  }
  doc["missing_views"] = nlohmann::ordered_json::array();
  doc["skipped_frames"] = nlohmann::ordered_json::array();
  doc["failed_views"] = nlohmann::ordered_json::array();
  for (const TakeFrameReport& frame : report.frames) {
    if (frame.skipped) {
      doc["skipped_frames"].push_back(frame.id);
    } else if (!frame.missing_cameras.empty()) {
      doc["missing_views"].push_back({{"frame", frame.id}, {"cameras", frame.missing_cameras}});
    }
    for (const auto& [camera, error] : frame.failed_cameras)
      doc["failed_views"].push_back({{"frame", frame.id}, {"camera", camera}, {"error", error}});
  }
  std::cout << doc.dump(2) << "\n";
}

void print_take_text(const TakeSessionReport& report) {
  std::string cameras;
  for (const auto& [take_name, rig_name] : report.camera_names)
    cameras += fmt::format("{}{} → {}", cameras.empty() ? "" : ", ", take_name, rig_name);
  std::cout << fmt::format("wrote {}: {} frames, {} images developed; cameras {}\n",
                           report.chunk_record.empty() ? report.session.manifest.string()
                                                       : "chunk record " + report.chunk_record.string(),
                           report.session.frames.size(), report.images_written, cameras);
  if (!report.chunks_merged.empty())
    std::cout << fmt::format("merged {} chunk records\n", report.chunks_merged.size());
  if (!report.contact_sheet.empty())
    std::cout << fmt::format("contact sheet (first frame of each camera, one exposure): {}\n",
                             report.contact_sheet.string());
  for (const TakeFrameReport& frame : report.frames) {
    if (frame.skipped || frame.missing_cameras.empty()) continue;
    std::string list;
    for (const std::string& name : frame.missing_cameras)
      list += (list.empty() ? "" : ", ") + name;
    std::cout << fmt::format("frame {}: lost by {}, left out (project with --allow-missing-views)\n",
                             frame.id, list);
  }
  for (const TakeFrameReport& frame : report.frames)
    for (const auto& [camera, error] : frame.failed_cameras)
      std::cout << fmt::format("frame {}: camera {} left out, its raw frame could not be developed: {}\n",
                               frame.id, camera, error);
  for (const TakeFrameReport& frame : report.frames)
    if (frame.skipped)
      std::cout << fmt::format("frame {}: skipped, no camera's frame was written or could be developed\n",
                               frame.id);
}

void run_from_take(const SessionOptions& options) {
  const TakeSessionOptions conversion = take_session_options(options);
  const RecordedTake take = read_recorded_take(options.session);
  const TakeSessionReport report = session_from_take(
      take, conversion, [](const TakeFrameReport& frame, std::size_t done, std::size_t total) {
        std::fprintf(stderr, "progress: %zu/%zu frame %d %s %.3f s\n", done, total, frame.id,
                     frame.skipped ? "skipped" : "written", frame.seconds);
        std::fflush(stderr);
      });
  options.json ? print_take_json(take, report) : print_take_text(report);
  throw_if_views_failed(report);
}

// session from-take's options (run_from_take).
CLI::App* add_from_take(CLI::App* session, const std::shared_ptr<SessionOptions>& take_options) {
  CLI::App* from_take = session->add_subcommand(
      "from-take", "Make a recorder take a session: develop its raw frames, copy in the rig and meshes");
  from_take
      ->add_option("TAKE", take_options->session, "Take folder (perfuse capture record) or its session.json")
      ->required();
  from_take
      ->add_option("--rig", take_options->rig_path,
                   "Camera rig: a COLMAP text folder or an OpenCV YAML/XML file (copied into rig/)")
      ->required();
  from_take
      ->add_option("--meshes", take_options->meshes,
                   "Mesh per frame: a pattern with #### (zero-padded frame id) or %04d (copied into meshes/)")
      ->required();
  from_take->add_option("--out-dir", take_options->out_dir, "Session folder (default: the take folder)");
  from_take->add_option("--camera", take_options->camera_names,
                        "REC=RIG: recorder camera REC is rig camera RIG (repeat; default: equal names, then "
                        "the rig camera whose name contains the serial)");
  from_take->add_option("--dark", take_options->darks,
                        "REC=DARK.exr: subtract this 'perfuse dark fit' model from camera REC's frames at "
                        "each frame's temperature (repeat)");
  from_take->add_option("--frames", take_options->frames,
                        "Frame groups (ids: the take's group indices): 0-99, 7, 0-9,20 (default all)");
  from_take->add_option("--lut", take_options->lut, "Skin LUT, copied in as the session's lookup_table");
  from_take->add_option("--calibration", take_options->calibration,
                        "camera.json of 'perfuse calibrate', copied in as the session's calibration");
  from_take->add_option("--uv-size", take_options->uv_size,
                        "The session's UV map size N or WxH (default 2048)");
  from_take->add_flag("--overwrite", take_options->output.overwrite,
                      "Replace an existing perfuse_session.json, developed images and copies");
  from_take->add_flag("--json", take_options->json, "Machine-readable summary on stdout");
  from_take
      ->add_option("--frames-in-flight", take_options->frames_in_flight,
                   "Raw frames developed at once, each on one thread (default: --threads; 1: one after "
                   "another)")
      ->check(CLI::NonNegativeNumber);
  CLI::Option* chunk_flag = from_take->add_flag(
      "--chunk", take_options->chunk,
      "A farm task: develop --frames and write chunks/from_take_FIRST-LAST.json, not the manifest");
  from_take
      ->add_flag("--merge", take_options->merge,
                 "After the chunks: read chunks/*.json, write the contact sheet and perfuse_session.json "
                 "(same options as the chunks)")
      ->excludes(chunk_flag);
  from_take->parse_complete_callback([take_options] {
    take_options->parsed_cameras =
        name_values(take_options->camera_names, "--camera", "REC=RIG (a recorder camera = a rig camera)");
    take_options->parsed_darks =
        name_values(take_options->darks, "--dark", "REC=DARK.exr (a recorder camera = its dark model)");
  });
  return from_take;
}

Run add_session(CLI::App& app) {
  auto validate_options = std::make_shared<SessionOptions>();
  auto project_options = std::make_shared<SessionOptions>();
  auto simulate_options = std::make_shared<SessionOptions>();
  auto align_options = std::make_shared<SessionOptions>();
  auto track_options = std::make_shared<SessionOptions>();
  auto refine_options = std::make_shared<SessionOptions>();
  auto multiplex_options = std::make_shared<SessionOptions>();
  auto take_options = std::make_shared<SessionOptions>();
  CLI::App* session =
      app.add_subcommand("session", "Capture sessions: multi-view frames and meshes to UV maps");
  session->require_subcommand(1);

  CLI::App* validate = session->add_subcommand("validate", "Check a session's manifest, rig and files");
  validate->add_option("SESSION", validate_options->session, "Session folder or its perfuse_session.json")
      ->required();
  validate->add_option("--frames", validate_options->frames,
                       "Frame ids to check: 1-150, 7, 1-10,20 (default all)");
  validate->add_flag("--allow-missing-views", validate_options->allow_missing_views,
                     "A camera without an image for a frame (a lost frame) is listed, not a problem");
  validate->add_flag("--json", validate_options->json, "Machine-readable output");

  CLI::App* project =
      session->add_subcommand("project", "Project every camera into UV space, one EXR per frame");
  project->add_option("SESSION", project_options->session, "Session folder or its perfuse_session.json")
      ->required();
  project->add_option("--frames", project_options->frames,
                      "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  project->add_option("--out-dir", project_options->out_dir, "Folder for frame_NNNN.exr")->required();
  add_output_flags(project, project_options->output, true);
  project->add_flag("--allow-missing-frames", project_options->allow_missing_frames,
                    "Skip frame ids the session lacks instead of failing");
  project->add_flag("--allow-missing-views", project_options->allow_missing_views,
                    "Project a frame from the cameras that have an image instead of failing");
  project->add_option("--views", project_options->views, "Views blended per texel (k)")
      ->check(CLI::Range(1, 64));
  project->add_option("--power", project_options->power, "p in the view weight (n.v)^p")
      ->check(CLI::Range(0.01, 1000.0));
  project->add_option("--uv-size", project_options->uv_size, "UV map size W or WxH (default: the session's)");
  project
      ->add_option("--uv", project_options->uv,
                   "mesh: the meshes' UVs; cylindrical: ICP to the first frame, axes, cylindrical map")
      ->check(CLI::IsMember({"mesh", "cylindrical"}));
  project->add_option("--facing-camera", project_options->facing_camera,
                      "With --uv cylindrical: the camera facing the face (default: the mean of all)");
  project->add_option("--lut", project_options->lut,
                      "Skin LUT for the per-texel inversion (default: the manifest's lookup_table)");
  project->add_flag("--no-fold-continuity", project_options->no_fold_continuity,
                    "At a fold, keep the dominant sheet's answer instead of choosing by continuity with "
                    "the texels around it");
  project->add_flag("--no-inversion", project_options->no_inversion,
                    "Project colour only, even when the session names a lookup table");
  project->add_flag("--json", project_options->json, "Machine-readable summary on stdout");

  CLI::App* align = session->add_subcommand("align", "Rigid ICP of each frame's mesh to the first frame's");
  align->add_option("SESSION", align_options->session, "Session folder or its perfuse_session.json")
      ->required();
  align->add_option("--frames", align_options->frames, "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  align->add_option("--out-dir", align_options->out_dir, "Folder for align_NNNN.json")->required();
  add_output_flags(align, align_options->output, true);
  align->add_flag("--json", align_options->json, "Machine-readable summary on stdout");

  CLI::App* track =
      session->add_subcommand("track", "Optical-flow tracking of projected frames to the first one");
  track->add_option("IN_DIR", track_options->session, "Folder of frame_NNNN.exr from 'session project'")
      ->required();
  track->add_option("--frames", track_options->frames, "Frame ids, in order (default: every frame_NNNN.exr)");
  track->add_option("--out-dir", track_options->out_dir, "Folder for tracked_NNNN.exr")->required();
  track->add_option("--channel", track_options->channel, "Channel to track (default: the mean of R, G, B)");
  add_output_flags(track, track_options->output, true);

  CLI::App* refine = session->add_subcommand("refine", "Photometric refinement of each frame's mesh");
  refine->add_option("SESSION", refine_options->session, "Session folder or its perfuse_session.json")
      ->required();
  refine->add_option("--frames", refine_options->frames,
                     "Frame ids: 1-150, 1-150x2, 7, 1-10,20 (default all)");
  refine->add_option("--out-dir", refine_options->out_dir, "Folder for refined_NNNN.obj")->required();
  add_output_flags(refine, refine_options->output, true);

  CLI::App* multiplex = session->add_subcommand(
      "multiplex", "Reorder time-multiplexed captures by their phase (docs/science.md §7)");
  multiplex->add_option("IN_DIR", multiplex_options->session, "Folder of frame_NNNN.exr, one per capture")
      ->required();
  multiplex->add_option("--capture-period", multiplex_options->capture_period, "Seconds between captures")
      ->required();
  multiplex
      ->add_option("--expression-period", multiplex_options->expression_period,
                   "Seconds between repeats of the expression")
      ->required();
  multiplex
      ->add_option("--out-dir", multiplex_options->out_dir, "Folder for phase_KKKK.exr and multiplex.json")
      ->required();
  add_output_flags(multiplex, multiplex_options->output);

  CLI::App* simulate =
      session->add_subcommand("simulate", "Write a synthetic session with known ground truth");
  simulate
      ->add_option("--out-dir", simulate_options->out_dir,
                   "Session folder: absent or empty, or replaced whole with --overwrite")
      ->required();
  add_output_flags(simulate, simulate_options->output);
  simulate->add_option("--frames", simulate_options->simulate_frames, "Frames")->check(CLI::Range(1, 100000));
  simulate->add_option("--cameras", simulate_options->cameras, "Cameras around the head")
      ->check(CLI::Range(1, 64));
  simulate->add_option("--image-size", simulate_options->image_size, "Camera image size WxH");
  simulate->add_option("--uv-size", simulate_options->simulate_uv, "Session UV resolution")
      ->check(CLI::Range(4, 65536));
  simulate->add_option("--k1", simulate_options->k1, "Radial distortion K1 of every camera");
  simulate->add_option("--k2", simulate_options->k2, "Radial distortion K2 of every camera");
  simulate->add_option("--rig", simulate_options->rig, "Calibration format written")
      ->check(CLI::IsMember({"colmap", "opencv"}));
  simulate->add_flag("--json", simulate_options->json, "Machine-readable output");

  CLI::App* from_take = add_from_take(session, take_options);

  return [=] {
    if (validate->parsed()) run_validate(*validate_options);
    if (from_take->parsed()) run_from_take(*take_options);
    if (project->parsed()) run_project(*project_options);
    if (simulate->parsed()) run_simulate(*simulate_options);
    if (align->parsed()) run_align(*align_options);
    if (track->parsed()) run_track(*track_options);
    if (refine->parsed()) run_refine(*refine_options);
    if (multiplex->parsed()) run_multiplex(*multiplex_options);
  };
}

const VerbRegistration registration("session", 65, add_session);

}  // namespace

}  // namespace perfuse::cli
