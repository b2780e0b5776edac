// perfuse session validate SESSION [--frames 1-150] [--allow-missing-views] [--json]: a session's manifest,
// rig and files checked.
// The verb family's overview: verb_session.cpp.
#include <algorithm>
#include <iostream>
#include <iterator>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "session_verbs.h"

namespace perfuse::cli {

namespace {

namespace fs = std::filesystem;
using namespace perfuse::capture;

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

}  // namespace

Run add_session_validate(CLI::App* session) {
  auto options = std::make_shared<SessionOptions>();
  CLI::App* validate = session->add_subcommand("validate", "Check a session's manifest, rig and files");
  validate->add_option("SESSION", options->session, "Session folder or its perfuse_session.json")->required();
  validate->add_option("--frames", options->frames, "Frame ids to check: 1-150, 7, 1-10,20 (default all)");
  validate->add_flag("--allow-missing-views", options->allow_missing_views,
                     "A camera without an image for a frame (a lost frame) is listed, not a problem");
  validate->add_flag("--json", options->json, "Machine-readable output");
  return [validate, options] {
    if (validate->parsed()) run_validate(*options);
  };
}

}  // namespace perfuse::cli
