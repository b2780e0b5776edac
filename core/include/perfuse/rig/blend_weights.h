// perfuse/rig/blend_weights.h — normalised rig weights from blend-shape weights (docs/science.md §4, Eq 5.1).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "perfuse/rig/rig.h"

namespace perfuse::rig {

// Weights of the neutral and of named expressions, Σ = 1 (normalised). Expressions not listed weigh 0.
struct Weights {
  double neutral = 1.0;
  std::map<std::string, double> expressions;
  // Intensities ws in [0, 1] of the rig's states by name (rig.h "States"): not part of the
  // normalisation; states not listed are at 0. blend_weights and wheel_weights leave it empty.
  std::map<std::string, double> states;
};

// Blend-shape weights wi per expression → the neutral takes w0 = max(0, 1 − Σ wi), then every weight is
// divided by w0 + Σ wi (so joy=0.6, anger=0.4 leaves the neutral at 0; joy=1, anger=1 gives ½ each).
// The documented rule for the degenerate cases:
// - a weight in [−1e-6, 0) (round-off of a blend-shape curve) counts as 0; a weight below −1e-6 is an
//   error, unless clamp_negative is set, which counts it as 0 (a negative amount of an expression has
//   no physical meaning);
// - the total is then w0 + Σ wi = max(1, Σ wi) >= 1, so a zero sum cannot occur (all zero: the neutral);
// - NaN or Inf is an error naming the expression.
// Throws Error(kInvalidArgument).
//
// Blending::kAdditive (rig.h "Blending"): the weights are kept as given and the neutral takes
// w0 = 1 − Σ wi, negative past Σ wi = 1 (the evaluation then clamps H at 0); the same rules for negative,
// NaN and Inf weights. For Σ wi ≤ 1 the two modes give the same weights.
Weights blend_weights(const std::map<std::string, double>& blend_shape_weights, bool clamp_negative = false,
                      Blending blending = Blending::kNormalised);

}  // namespace perfuse::rig
