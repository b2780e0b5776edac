// perfuse/geometry/limit_surface.h — the Catmull–Clark limit surface of a subdivision cage, through
// OpenSubdiv (Far): limit positions and first derivatives at (face, u, v), for rigs whose faces are
// subdivision surfaces. OpenSubdiv stays behind this header (no OpenSubdiv type appears here).
#pragma once

#include <memory>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

struct LimitPoint {
  Vec3 position;  // S(u, v)
  Vec3 du, dv;    // ∂S/∂u, ∂S/∂v (per unit of the face's parameter)
};

struct LimitSurfaceOptions {
  int isolation_level = 4;  // adaptive isolation of extraordinary vertices (1..10)
  // Boundaries: true interpolates boundary vertices and edges (OpenSubdiv's EDGE_ONLY), false leaves
  // boundary faces without a limit surface (NONE, the default of RenderMan).
  bool interpolate_boundary = true;
};

class LimitSurface {
 public:
  // Builds the topology and patch table from the cage (polygons of any size) with its positions.
  // Throws Error(kInvalidArgument) naming the face or vertex that OpenSubdiv cannot take.
  explicit LimitSurface(const Mesh& cage, const LimitSurfaceOptions& options = {});
  ~LimitSurface();
  LimitSurface(LimitSurface&&) noexcept;
  LimitSurface& operator=(LimitSurface&&) noexcept;

  // Re-poses the cage (same vertex count): the topology and patches are kept, only points recomputed.
  void set_positions(const std::vector<Vec3>& positions);

  // The limit point on quad `face` at (u, v) in [0, 1]²: u runs from corner 0 to corner 1, v from corner
  // 0 to corner 3 (OpenSubdiv's ptex parameterisation of a quad). A face of n ≠ 4 corners has n sub-faces:
  // pass its sub-face (0..n−1, the quad at that corner) as `sub_face`. Throws Error(kInvalidArgument) for
  // a face or sub-face out of range, (u, v) outside [0, 1]², or a face with no limit patch (a boundary
  // face when interpolate_boundary is false).
  LimitPoint evaluate(int face, double u, double v, int sub_face = 0) const;

  int face_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace perfuse::geometry
