// perfuse/capture/mesh_icp.h — rigid alignment of a frame's mesh to the neutral frame (docs/science.md §5,
// thesis §8.2.1).
//
// Point-to-plane ICP (Chen & Medioni): each source point is paired with its closest point on the target
// mesh (an Embree point query over the target's triangles) and that triangle's normal; pairs farther
// than `reject_factor` × the median distance are dropped; the linearised least-squares step for a small
// rotation ω and a translation t, Σ ((p × n) · ω + n · t − (q − p) · n)², is solved with Eigen (6 × 6
// LDLT) and applied as an exact rotation (Rodrigues). Stops when the step is below `tolerance` (radians
// and mesh units) or after `max_iterations`. The meshes need not share topology (any multi-view
// stereo output), only overlap.
#pragma once

#include <vector>

#include "perfuse/capture/session_simulation.h"
#include "perfuse/geometry/mesh.h"

namespace perfuse::capture {

struct IcpOptions {
  int max_iterations = 60;
  double tolerance = 1e-8;
  double reject_factor = 3.0;
  RigidTransform initial;  // source → target guess
};

struct IcpResult {
  RigidTransform transform;  // maps source points onto the target: q ≈ R p + t
  double rms_distance = 0;   // of the kept pairs after the last step (mesh units)
  int iterations = 0;
  int pairs = 0;
  bool converged = false;
};

// Inputs: source points (#P by 3, for example a frame mesh's vertices), the target mesh (frame 0).
// Throws Error(kInvalidArgument) for fewer than 6 points or a target without triangles.
IcpResult rigid_icp(const std::vector<geometry::Vec3>& source, const geometry::Mesh& target,
                    const IcpOptions& options = {});

// The inverse transform: p = Rᵀ (q − t).
RigidTransform inverse(const RigidTransform& transform);

}  // namespace perfuse::capture
