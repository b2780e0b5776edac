// The session manifest, perfuse_session.json (schema perfuse.session v1): strict parsing, writing and
// the file check behind `perfuse session validate`.
#include "perfuse/capture/session_manifest.h"

#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "manifest_json.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

using detail::bad;
using detail::integer_value;
using detail::key_name;
using detail::required;
using detail::string_value;

// A relative path inside the session folder (detail::confined_path).
fs::path confined_path(const json& value, const std::string& key, const fs::path& folder,
                       const fs::path& manifest) {
  return detail::confined_path(value, key, folder, "session folder", manifest);
}

void only_keys(const json& object, const std::set<std::string>& allowed, const std::string& where,
               const fs::path& manifest) {
  for (const auto& item : object.items()) {
    if (!allowed.count(item.key())) {
      std::string list;
      for (const std::string& key : allowed)
        list += (list.empty() ? "" : ", ") + key;
      bad(manifest,
          fmt::format("unknown key {}{} (expected {})", where.empty() ? "" : where + ".", item.key(), list));
    }
  }
}

// The manifest is an object of the known keys, its schema perfuse.session at a version this Perfuse reads.
void check_session_schema(const json& doc, const fs::path& manifest) {
  if (!doc.is_object()) bad(manifest, "expected a JSON object");
  only_keys(doc,
            {"schema", "schema_version", "subject", "uv_resolution", "camera_rig", "calibration",
             "lookup_table", "frames"},
            "", manifest);
  detail::check_schema(doc, manifest, kSessionSchema, kSessionSchemaVersion, [](const std::string& found) {
    return found == "perfuse.capture.session"
               ? " (this is the recorder's raw capture manifest, not a session to process: make it one with "
                 "perfuse session from-take)"
               : "";
  });
}

// "camera_rig": {"format": colmap | opencv, "path"} into session.rig_format, rig_path and the cameras read
// from there.
void read_session_rig(Session& session, const json& doc, const fs::path& folder, const fs::path& manifest) {
  const json& rig = required(doc, "camera_rig", "", manifest);
  if (!rig.is_object()) bad(manifest, fmt::format("camera_rig must be an object, got {}", rig.type_name()));
  only_keys(rig, {"format", "path"}, "camera_rig", manifest);
  session.rig_format = detail::string_at(rig, "format", "camera_rig", manifest);
  session.rig_path =
      confined_path(required(rig, "path", "camera_rig", manifest), "camera_rig.path", folder, manifest);
  if (session.rig_format == "colmap") {
    session.cameras = read_colmap_cameras(session.rig_path / "cameras.txt", session.rig_path / "images.txt");
  } else if (session.rig_format == "opencv") {
    session.cameras = read_opencv_cameras(session.rig_path);
  } else {
    bad(manifest,
        fmt::format("camera_rig.format is \"{}\", expected \"colmap\" or \"opencv\"", session.rig_format));
  }
}

// frames[i]: {"id", "mesh", "images": {camera name: image path}}, the id above the previous frame's and
// every camera one of the rig's.
SessionFrame parse_session_frame(const json& entry, std::size_t i, const Session& session,
                                 const fs::path& folder, const fs::path& manifest) {
  const std::string where = fmt::format("frames[{}]", i);
  if (!entry.is_object())
    bad(manifest, fmt::format("{} must be an object, got {}", where, entry.type_name()));
  only_keys(entry, {"id", "mesh", "images"}, where, manifest);
  SessionFrame frame;
  frame.id = detail::integer_at(entry, "id", where, manifest, 0, 1 << 30);
  if (!session.frames.empty() && frame.id <= session.frames.back().id) {
    bad(manifest, fmt::format("{}.id is {}, expected ids strictly increasing (previous {})", where, frame.id,
                              session.frames.back().id));
  }
  frame.mesh =
      confined_path(required(entry, "mesh", where, manifest), key_name(where, "mesh"), folder, manifest);
  const json& images = required(entry, "images", where, manifest);
  if (!images.is_object() || images.empty())
    bad(manifest, fmt::format("{}.images must be an object camera name → image path", where));
  for (const auto& item : images.items()) {
    const std::string key = key_name(where, "images." + item.key());
    if (!session.find_camera(item.key())) {
      std::string names;
      for (const Camera& camera : session.cameras)
        names += (names.empty() ? "" : ", ") + camera.name;
      bad(manifest,
          fmt::format("{}: the camera rig has no camera \"{}\" (it has {})", key, item.key(), names));
    }
    frame.images[item.key()] = confined_path(item.value(), key, folder, manifest);
  }
  return frame;
}

Session parse_session(const json& doc, const fs::path& folder, const fs::path& manifest) {
  check_session_schema(doc, manifest);
  Session session;
  session.folder = folder;
  session.manifest = manifest;
  if (doc.contains("subject")) session.subject = string_value(doc["subject"], "subject", manifest);
  const json& resolution = required(doc, "uv_resolution", "", manifest);
  if (!resolution.is_array() || resolution.size() != 2)
    bad(manifest, "uv_resolution must be [width, height]");
  session.uv_width = integer_value(resolution[0], "uv_resolution[0]", 1, 65536, manifest);
  session.uv_height = integer_value(resolution[1], "uv_resolution[1]", 1, 65536, manifest);
  read_session_rig(session, doc, folder, manifest);
  for (const char* key : {"calibration", "lookup_table"}) {
    if (!doc.contains(key) || doc[key].is_null()) continue;
    (std::string(key) == "calibration" ? session.calibration : session.lookup_table) =
        confined_path(doc[key], key, folder, manifest);
  }
  const json& frames = required(doc, "frames", "", manifest);
  if (!frames.is_array() || frames.empty()) bad(manifest, "frames must be a non-empty array");
  for (std::size_t i = 0; i < frames.size(); ++i)
    session.frames.push_back(parse_session_frame(frames[i], i, session, folder, manifest));
  return session;
}

std::string relative_text(const fs::path& path, const fs::path& folder) {
  return path.lexically_relative(folder).generic_string();
}

}  // namespace

const SessionFrame* Session::find_frame(int id) const {
  for (const SessionFrame& frame : frames) {
    if (frame.id == id) return &frame;
  }
  return nullptr;
}

const Camera* Session::find_camera(const std::string& name) const {
  for (const Camera& camera : cameras) {
    if (camera.name == name) return &camera;
  }
  return nullptr;
}

Session read_session(const fs::path& path) {
  const fs::path manifest = detail::find_manifest(path, kSessionManifestName, [] {
    return fmt::format("(a session is a folder with {})", kSessionManifestName);
  });
  return detail::parse_manifest(manifest, parse_session);
}

void write_session(const Session& session) {
  nlohmann::ordered_json doc;
  doc["schema"] = kSessionSchema;
  doc["schema_version"] = kSessionSchemaVersion;
  if (!session.subject.empty()) doc["subject"] = session.subject;
  doc["uv_resolution"] = {session.uv_width, session.uv_height};
  doc["camera_rig"] = {{"format", session.rig_format},
                       {"path", relative_text(session.rig_path, session.folder)}};
  if (session.calibration) doc["calibration"] = relative_text(*session.calibration, session.folder);
  if (session.lookup_table) doc["lookup_table"] = relative_text(*session.lookup_table, session.folder);
  doc["frames"] = nlohmann::ordered_json::array();
  for (const SessionFrame& frame : session.frames) {
    nlohmann::ordered_json images = nlohmann::ordered_json::object();
    for (const auto& [camera, image] : frame.images)
      images[camera] = relative_text(image, session.folder);
    doc["frames"].push_back(
        {{"id", frame.id}, {"mesh", relative_text(frame.mesh, session.folder)}, {"images", images}});
  }
  const std::string text = doc.dump(2) + "\n";
  write_text_atomically(session.folder / kSessionManifestName, text);
}

std::vector<SessionProblem> check_session_files(const Session& session, int first_frame, int last_frame) {
  std::vector<SessionProblem> problems;
  for (const auto& [path, what] :
       {std::pair{session.calibration, "calibration"}, std::pair{session.lookup_table, "lookup_table"}}) {
    if (path && !fs::is_regular_file(*path))
      problems.push_back({-1, "", fmt::format("{} {}: no such file", what, path->string())});
  }
  for (const SessionFrame& frame : session.frames) {
    if (frame.id < first_frame || frame.id > last_frame) continue;
    if (!fs::is_regular_file(frame.mesh))
      problems.push_back({frame.id, "", fmt::format("mesh {}: no such file", frame.mesh.string())});
    for (const Camera& camera : session.cameras) {
      const auto image = frame.images.find(camera.name);
      if (image == frame.images.end()) {
        problems.push_back({frame.id, camera.name, kNoImageInManifest});
        continue;
      }
      if (!fs::is_regular_file(image->second)) {
        problems.push_back(
            {frame.id, camera.name, fmt::format("image {}: no such file", image->second.string())});
        continue;
      }
      try {
        const image::FileInfo info = image::read_file_info(image->second);
        if (info.width != camera.width || info.height != camera.height) {
          problems.push_back(
              {frame.id, camera.name,
               fmt::format("image {} is {} × {}, the calibration says {} × {}", image->second.string(),
                           info.width, info.height, camera.width, camera.height)});
        }
      } catch (const Error& e) {
        problems.push_back({frame.id, camera.name, e.what()});
      }
    }
  }
  return problems;
}

}  // namespace perfuse::capture
