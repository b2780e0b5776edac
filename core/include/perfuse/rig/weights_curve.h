// perfuse/rig/weights_curve.h — per-frame blend-shape weights from a file, for sequences.
//
// CSV: a header "frame,<expression>,<expression>,…" then one row per keyed frame. JSON: an array of
// objects {"frame": N, "<expression>": w, …}. Frames must increase; frames between keys are linearly
// interpolated, frames outside the keyed range are an error.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace perfuse::rig {

struct WeightsCurve {
  std::vector<std::string> names;         // expression names (columns)
  std::vector<int> frames;                // keyed frames, increasing
  std::vector<std::vector<double>> rows;  // rows[k][j]: weight of names[j] at frames[k]

  // Blend-shape weights at `frame` (interpolated). Throws Error(kInvalidArgument) outside the keys.
  std::map<std::string, double> at(int frame) const;
};

// Throws Error(kFileNotFound) or Error(kFileRead) naming the file, the line (CSV) and what was expected.
WeightsCurve read_weights_curve(const std::filesystem::path& path);

}  // namespace perfuse::rig
