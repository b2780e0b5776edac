// perfuse/rig/build_rig_folder.h — a rig folder from map files, end to end: what `perfuse rig build`
// runs, and what a host or the farm calls to do the same without the CLI. Reads the neutral haemoglobin,
// neutral melanin and expression maps (each checked to be that quantity's map: perfuse/base/file_kind.h),
// builds the rig (build_rig.h), adds the albedo LUT, the fitted β and the states' gain maps, records
// where each came from, and writes the folder (write_rig, atomically). Errors: perfuse::Error naming the
// file (and the option it came from) and what was expected.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "perfuse/base/progress.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/rig.h"

namespace perfuse::rig {

struct RigFolderOptions {
  std::string neutral;                                           // neutral haemoglobin map (W × H × 1)
  std::string melanin;                                           // neutral melanin map, the neutral's size
  std::vector<std::pair<std::string, std::string>> expressions;  // name, haemoglobin map
  RigBuildOptions build;                                         // build.progress: set from `progress`
  // An albedo LUT, read by the caller (the rig knows no spectral axes), and the file it came from.
  std::optional<RigAlbedoLut> albedo_lut;
  std::string albedo_lut_path;
  std::string beta;  // fitted β map (`geo fit`), the neutral's size; empty: none
  std::vector<std::pair<std::string, std::string>> states;  // name, gain map (1 = no change)
  std::string out;                                          // the rig folder (NAME.perfuse)
  bool overwrite = false;                                   // replace an existing folder
  // Advanced by 2 + 2 × expressions + 1 + (albedo LUT) + (β) + states; may be null.
  Progress* progress = nullptr;
  // Notes on inputs repaired on the way (unfitted β texels stored as 0, NaN gains as 1), one line each.
  std::function<void(const std::string& note)> note;
};

struct RigFolder {
  Rig rig;  // as written
  RigBuildReport report;
};

// Builds and writes the rig folder (see the top of this file).
RigFolder build_rig_folder(const RigFolderOptions& options);

}  // namespace perfuse::rig
