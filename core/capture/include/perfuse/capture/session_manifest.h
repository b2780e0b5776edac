// perfuse/capture/session_manifest.h — a capture session to process: cameras, frames, meshes (docs/science.md
// §5).
//
// A session is a folder holding `perfuse_session.json` (schema "perfuse.session", schema_version 1) and
// the files it names, every path relative to the folder and inside it:
//
//   {
//     "schema": "perfuse.session", "schema_version": 1,
//     "subject": "synthetic",                        (optional string)
//     "uv_resolution": [2048, 2048],                 ([width, height] of the per-frame UV maps)
//     "camera_rig": {"format": "colmap", "path": "rig"},   (folder with cameras.txt, images.txt)
//                or {"format": "opencv", "path": "rig.yml"}
//     "calibration": "camera.json",                  (optional: `perfuse calibrate`'s camera × light)
//     "lookup_table": "skin_lut.exr",                (optional: the RGB skin LUT of docs/science.md §3)
//     "frames": [ {"id": 1, "mesh": "meshes/0001.obj",
//                  "images": {"cam0": "images/cam0/0001.exr", ...}}, ... ]
//   }
//
// The recorder's own session.json (schema "perfuse.capture.session") describes raw frames, not this.
// Parsing is strict: an unknown key, a wrong type, a repeated frame id, a camera an image names that the
// rig lacks, or a path that is absolute or leaves the folder (.., symlinks are resolved) is an error
// naming the key (for example `frames[3].images.cam2`). Files that are absent are not parse errors: a
// session may be validated before every frame is there (see missing_files).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/capture/camera_rig.h"

namespace perfuse::capture {

inline constexpr const char* kSessionManifestName = "perfuse_session.json";
inline constexpr const char* kSessionSchema = "perfuse.session";
inline constexpr int kSessionSchemaVersion = 1;

struct SessionFrame {
  int id = 0;
  std::filesystem::path mesh;                           // absolute (folder / relative path)
  std::map<std::string, std::filesystem::path> images;  // camera name → absolute image path
};

struct Session {
  std::filesystem::path folder;    // absolute
  std::filesystem::path manifest;  // absolute path of perfuse_session.json
  std::string subject;
  int uv_width = 0, uv_height = 0;
  std::string rig_format;  // "colmap" or "opencv"
  std::filesystem::path rig_path;
  std::vector<Camera> cameras;  // in rig order
  std::optional<std::filesystem::path> calibration, lookup_table;
  std::vector<SessionFrame> frames;  // in manifest order (ids strictly increasing)

  const SessionFrame* find_frame(int id) const;
  const Camera* find_camera(const std::string& name) const;
};

// Reads `path` (the session folder or its perfuse_session.json) and the camera rig it names. Throws
// perfuse::Error naming the file and key for anything malformed (see above).
Session read_session(const std::filesystem::path& path);

// Writes a manifest for `session` (paths made relative to session.folder) atomically.
void write_session(const Session& session);

// One problem found by check_session_files.
struct SessionProblem {
  int frame = -1;      // frame id, or -1 for the session as a whole
  std::string camera;  // camera name, or empty
  std::string message;
};

// The message of the problem check_session_files reports for a camera the manifest gives no image for
// in a frame (a frame the recorder lost: `session project --allow-missing-views` blends the others).
inline constexpr const char* kNoImageInManifest = "no image for this camera in the manifest";

// Checks that every file the session names exists and, for images, that its size agrees with its
// camera's calibration (read from the file header only). Frames outside [first, last] are not checked.
std::vector<SessionProblem> check_session_files(const Session& session, int first_frame, int last_frame);

}  // namespace perfuse::capture
