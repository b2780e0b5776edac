// perfuse/geometry/tangent_frame.h — the local frame M = [t, b, n] of docs/science.md §5 (Eq 2.54–2.57).
#pragma once

#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

struct TangentFrame {
  Vec3 t, b, n;  // unit tangent, unit bitangent, unit normal (orthonormal; t × b = −n, as Eq 2.54–2.57 give)
};

// The frame of one normal n (normalised here): t = normalise(n × (1, 0, 0)), b = t × n (Eq 2.54–2.57).
// Where n is (nearly) parallel to x, |n̂ × x| < 1e-6, t comes from n × (0, 1, 0) instead, so the frame
// stays orthonormal (the fallback is a choice; the thesis has none). Divergence and curvature do not
// depend on the choice of t in the tangent plane. A zero or non-finite normal gives a frame of NaNs.
TangentFrame tangent_frame(const Vec3& normal);

// Inputs:  normals  #N by 3 unit normals. Output: #N frames.
std::vector<TangentFrame> tangent_frames(const std::vector<Vec3>& normals);

}  // namespace perfuse::geometry
