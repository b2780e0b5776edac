// perfuse/rig/evaluate_sequence.h — a rig evaluated into files, one frame or a weights curve's frames:
// what `perfuse rig eval` runs, and what a host or the farm calls to do the same without the CLI.
//
// The weights come from one of: a weights curve (weights_curve.h; every frame of `frames`, or every frame
// from the first key to the last), a position on the wheel (wheel_weights.h, the rig's spokes), or named
// blend-shape weights (blend_weights.h with the rig's blending; none: the neutral face). The states'
// intensities are the same in every frame. Each frame writes one map (haemoglobin.h, or the rig's graph
// for albedo and melanin: rig_graph.h), atomically, to `out` (a frame pattern for a curve:
// perfuse/base/sequence.h), under the output policy (refused, overwritten, or kept frame by frame).
//
// Errors, before anything is written: a curve that cannot be read or has no key at a wanted frame (named
// with the frame), an expression or state the rig does not have, an unknown output, albedo from a rig
// without an albedo LUT, an output that exists (kRefuse) or cannot be written: perfuse::Error naming the
// file or option. A frame that fails to write is that frame's failure: the others are still written and
// the result's report lists it (SequenceReport::throw_if_failed).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/rig/rig.h"

namespace perfuse::rig {

struct WheelPosition {
  double x = 0, y = 0;  // in the unit wheel
};

struct EvalSequenceOptions {
  std::string rig_name;  // the rig as the caller names it (its folder), in errors and the progress label
  // Where the weights come from: a curve file, else a wheel position, else `weights`.
  std::string curve;        // weights curve (CSV or JSON); empty: one frame
  std::vector<int> frames;  // the curve's frames to write; empty: every frame from the first key to the last
  std::optional<WheelPosition> wheel;
  std::map<std::string, double> weights;  // blend-shape weights by expression
  bool clamp_negative = false;            // count negative weights as 0 instead of failing
  std::map<std::string, double> states;   // state intensities 0 … 1 by name, in every frame
  std::string output = "haemoglobin";     // haemoglobin, albedo (needs the rig's LUT) or melanin
  FramePattern out;                       // with a frame token for a curve; one path otherwise
  OutputPolicy policy;
  // A progress bar over the frames to write, made by the caller (label, total); empty: none.
  std::function<std::unique_ptr<Progress>(const std::string& label, std::int64_t total)> progress;
};

struct EvalSequenceResult {
  std::vector<FrameOutputs> frames;  // every frame and its output, in order (one map: frame 0)
  SequenceReport report;             // written, skipped or failed, frame by frame
};

// Evaluates `rig` as `options` say (see the top of this file); on_frame is called after each frame.
EvalSequenceResult evaluate_sequence(const Rig& rig, const EvalSequenceOptions& options,
                                     const FrameCallback& on_frame = {});

}  // namespace perfuse::rig
