// perfuse/rig/build_rig.h — an appearance rig from captured maps (docs/science.md §4; the model is in rig.h).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "perfuse/image/map.h"
#include "perfuse/rig/rig.h"

namespace perfuse {
class Progress;
}

namespace perfuse::rig {

// One expression (or extra state) map: W × H × 1 haemoglobin aligned to the neutral's UV.
struct NamedMap {
  std::string name;
  image::Map map;
  std::string source;  // where it came from, for messages and provenance ("Ha.exr")
};

struct RigBuildOptions {
  int radius = 32;            // disc radius r (pixels)
  int downsample_factor = 4;  // f for the stored bias and scale (see docs/rig.md for the measured error)
  // Gains by expression name; names not given get the defaults (anger 1.27, fear 0.81, else 1).
  std::map<std::string, double> gains;
  // Wheel angles by expression name, degrees; the six Ekman expressions default to the wheel of
  // default_wheel() (perfuse/rig/wheel_weights.h); other names are extra states unless given here.
  std::map<std::string, double> angles;
  // σn guard: absolute when >= 0; when negative, sigma_floor_relative × the neutral's global stddev.
  double sigma_floor = -1;
  double sigma_floor_relative = 1e-3;
  std::string subject;
  Blending blending = Blending::kNormalised;  // how blend-shape weights combine (rig.h "Blending")
  int nthreads = 0;
  Progress* progress = nullptr;  // advanced by 1 + number of expressions
};

// What the build found in its inputs (non-finite values are counted, reported, then masked).
struct RigBuildReport {
  std::map<std::string, std::int64_t> non_finite;  // per input ("neutral", "melanin", expression names)
  std::int64_t guarded_pixels = 0;                 // pixels where σn <= sigma_floor
};

// neutral_haemoglobin, neutral_melanin: W × H × 1; expressions: at least one, each W × H × 1.
// Throws Error(kInvalidArgument) naming the input that differs in size, has more than one channel, is
// all non-finite, or has a bad, repeated or reserved name; or the option out of range.
Rig build_rig(const image::Map& neutral_haemoglobin, const image::Map& neutral_melanin,
              const std::vector<NamedMap>& expressions, const RigBuildOptions& options,
              RigBuildReport* report = nullptr);

// A state of `rig` (rig.h "States") from a full-resolution gain map `gain.map` (W × H × 1, the rig's
// size; 1 = no change): non-finite texels become 1 (their count in *non_finite), then the map is
// downsampled by the rig's factor (box filter) like bias and scale, its error measured. Throws
// Error(kInvalidArgument) naming the state for a bad or taken name, a wrong size, or a negative gain.
// The caller appends the result to rig.states.
RigState state_from_map(const Rig& rig, const NamedMap& gain, int nthreads = 0,
                        std::int64_t* non_finite = nullptr);

// The thesis' global gains (docs/science.md §4.1): anger 1.27, fear 0.81; 1 for any other name.
double default_gain(const std::string& name);

}  // namespace perfuse::rig
