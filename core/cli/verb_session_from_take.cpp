// perfuse session from-take TAKE --rig RIG --meshes PATTERN …: a recorder take made a session
// (take_session.h).
// The verb family's overview: verb_session.cpp.
#include <cstdio>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "name_values.h"
#include "perfuse/capture/take_session.h"
#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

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

}  // namespace

Run add_session_from_take(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* from_take = session->add_subcommand(
      "from-take", "Make a recorder take a session: develop its raw frames, copy in the rig and meshes");
  from_take->add_option("TAKE", options->session, "Take folder (perfuse capture record) or its session.json")
      ->required();
  from_take
      ->add_option("--rig", options->rig_path,
                   "Camera rig: a COLMAP text folder or an OpenCV calibration YAML file (copied into rig/)")
      ->required();
  from_take
      ->add_option("--meshes", options->meshes,
                   "Mesh per frame: a pattern with #### (zero-padded frame id) or %04d (copied into meshes/)")
      ->required();
  from_take->add_option("--out-dir", options->out_dir, "Session folder (default: the take folder)");
  from_take->add_option("--camera", options->camera_names,
                        "REC=RIG: recorder camera REC is rig camera RIG (repeat; default: equal names, then "
                        "the rig camera whose name contains the serial)");
  from_take->add_option("--dark", options->darks,
                        "REC=DARK.exr: subtract this 'perfuse dark fit' model from camera REC's frames at "
                        "each frame's temperature (repeat)");
  from_take->add_option("--frames", options->frames,
                        "Frame groups (ids: the take's group indices): 0-99, 7, 0-9,20 (default all)");
  from_take->add_option("--lut", options->lut, "Skin LUT, copied in as the session's lookup_table");
  from_take->add_option("--calibration", options->calibration,
                        "camera.json of 'perfuse calibrate', copied in as the session's calibration");
  from_take->add_option("--uv-size", options->uv_size, "The session's UV map size N or WxH (default 2048)");
  from_take->add_flag("--overwrite", options->output.overwrite,
                      "Replace an existing perfuse_session.json, developed images and copies");
  from_take->add_flag("--json", options->json, "Machine-readable summary on stdout");
  from_take
      ->add_option("--frames-in-flight", options->frames_in_flight,
                   "Raw frames developed at once, each on one thread (default: --threads; 1: one after "
                   "another)")
      ->check(CLI::NonNegativeNumber);
  CLI::Option* chunk_flag = from_take->add_flag(
      "--chunk", options->chunk,
      "A farm task: develop --frames and write chunks/from_take_FIRST-LAST.json, not the manifest");
  from_take
      ->add_flag("--merge", options->merge,
                 "After the chunks: read chunks/*.json, write the contact sheet and perfuse_session.json "
                 "(same options as the chunks)")
      ->excludes(chunk_flag);
  from_take->parse_complete_callback([options] {
    options->parsed_cameras =
        name_values(options->camera_names, "--camera", "REC=RIG (a recorder camera = a rig camera)");
    options->parsed_darks =
        name_values(options->darks, "--dark", "REC=DARK.exr (a recorder camera = its dark model)");
  });
  return [from_take, options] {
    if (from_take->parsed()) run_from_take(*options);
  };
}

}  // namespace perfuse::cli
