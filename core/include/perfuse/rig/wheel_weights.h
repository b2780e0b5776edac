// perfuse/rig/wheel_weights.h — a position on the expression wheel → barycentric rig weights (docs/science.md
// §4).
#pragma once

#include <string>
#include <vector>

#include "perfuse/rig/blend_weights.h"

namespace perfuse::rig {

// An expression on the wheel: its name and angle (degrees, counter-clockwise from +x), at radius 1.
struct WheelSpoke {
  std::string name;
  double angle_degrees = 0;
};

// The six Ekman expressions in Plutchik's order, 60° apart (Choice; trust and anticipation, which have
// no facial analogue, left out): joy 0°, fear 60°, surprise 120°, sadness 180°, disgust 240°, anger 300°.
std::vector<WheelSpoke> default_wheel();

// (x, y) in the unit disc (x² + y² <= 1 + 1e-9) → weights, Σ = 1. The neutral is at the centre; the two
// spokes a, b adjacent in angle around (x, y) and the centre form a triangle, and the weights are the
// barycentric coordinates of (x, y) in it: (x, y) = α·a + β·b, neutral 1 − α − β. Between the chord ab
// and the rim α + β > 1: α and β are divided by α + β (neutral 0), so the rim between two spokes blends
// those two alone. Throws Error(kInvalidArgument) for fewer than two spokes, repeated names or angles,
// two adjacent spokes 180° or more apart, or (x, y) non-finite or outside the disc.
Weights wheel_weights(const std::vector<WheelSpoke>& wheel, double x, double y);

}  // namespace perfuse::rig
