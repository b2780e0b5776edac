// perfuse/capture/cylindrical_uv.h — the axis-aligned head and its cylindrical UV map (docs/science.md §5,
// thesis §8.2.1).
//
// The neutral frame is put on the axes with the head's long axis as +y and its face towards +z: the
// centroid goes to the origin, +y is the principal axis of largest variance (signed to agree with the
// cameras' mean up direction), +z the mean direction from the centroid to the given cameras' centres
// with its +y part removed (the cameras that look at the face: for a rig all around the head, name the
// frontal one). The cylindrical map of the axis-aligned head is
// u = (y − y_min) / (y_max − y_min), v = atan2(x, z) / 2π + 1/2 (Eq 8.2–8.3: u = y, v = atan2(x, z) / 2π,
// shifted into [0, 1]; the seam v = 0 | 1 is at the back of the head, −z). A face crossing the seam is
// written twice, once on each side, so both borders of the map are filled.
#pragma once

#include <vector>

#include "perfuse/capture/camera_rig.h"
#include "perfuse/capture/session_simulation.h"
#include "perfuse/geometry/mesh.h"

namespace perfuse::capture {

// The rigid transform taking the neutral mesh onto the axes, facing `facing_cameras`. Throws
// Error(kInvalidArgument) for a mesh with fewer than 4 vertices, no cameras, or cameras whose mean
// direction is along the head's axis or cancels out (a ring all around the head).
RigidTransform head_axes(const geometry::Mesh& neutral, const std::vector<Camera>& facing_cameras);

struct CylindricalRange {
  double y_min = 0, y_max = 1;  // of the axis-aligned neutral, with a margin
};

// The y range of `positions` mapped by `to_axes`, widened by `margin` of its length on each side.
CylindricalRange cylindrical_range(const std::vector<geometry::Vec3>& positions,
                                   const RigidTransform& to_axes, double margin = 0.02);

// `mesh` with its UVs replaced by the cylindrical map of its positions mapped by `to_axes` (positions
// themselves unchanged); seam-crossing faces duplicated as above.
geometry::Mesh cylindrical_uv_mesh(const geometry::Mesh& mesh, const RigidTransform& to_axes,
                                   const CylindricalRange& range);

}  // namespace perfuse::capture
