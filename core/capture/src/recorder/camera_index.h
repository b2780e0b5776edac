// The per-camera index, <out_dir>/<camera>/index.csv (docs/capture_recorder.md), written atomically.
#pragma once

#include <filesystem>

#include "perfuse/capture/recorder.h"

namespace perfuse::capture {

void write_camera_index(const CameraReport& camera, const std::filesystem::path& out_dir);

}  // namespace perfuse::capture
