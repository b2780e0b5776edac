// perfuse/rig/rig_folder.h — the appearance rig on disk: NAME.perfuse/ with rig.json and EXR maps
// (DESIGN "The appearance rig on disk"; the schema is in docs/rig.md).
//
// Writing is atomic: the whole folder is written beside the target under a temporary name and renamed
// into place, so a crash never leaves a half rig; an existing rig is replaced only when asked. Reading
// validates everything and throws perfuse::Error naming the first problem (and the file).
#pragma once

#include <filesystem>
#include <string>

#include "perfuse/rig/rig.h"

namespace perfuse::rig {

// Writes `rig` as the folder `folder` (conventionally NAME.perfuse). Throws Error(kFileWrite) when the
// folder exists and `overwrite` is false, or when its parent folder is missing or unwritable.
void write_rig(const Rig& rig, const std::filesystem::path& folder, bool overwrite = false);

// Reads and validates a rig folder, maps included. Errors: kFileNotFound (no folder, no rig.json, a
// missing map), kFileRead (corrupt or truncated rig.json, a wrong schema or version, a bad field, a
// file name that escapes the folder, a map of the wrong size), kChannelNotFound (a map without its
// channel).
Rig read_rig(const std::filesystem::path& folder);

// Parses and validates rig.json text alone (no maps are read: the Maps of the result are empty, their
// file names set). `origin` names the text in messages. What the fuzz target drives.
Rig parse_rig_json(const std::string& text, const std::string& origin);

// rig.json text for `rig` (schema kRigSchemaVersion, with the host graph of rig_graph.h).
std::string rig_json(const Rig& rig);

// Whether a file name from rig.json stays inside the rig folder: relative, no "..", no root, not empty.
bool confined_file_name(const std::string& name);

}  // namespace perfuse::rig
