// perfuse/capture/mesh_refinement.h — photometric refinement of a frame's mesh (docs/science.md §5, thesis
// §7.3.1).
//
// Per vertex X with unit normal n, the most face-on camera that sees it (Embree visibility, n · v >
// min_cosine) is the primary. A square patch of patch_size × patch_size pixels around X's projection in
// the primary is laid on the tangent plane through X + d n (each pixel's ray intersected with that plane)
// and projected into every other camera that sees X; NCC (Eq 7.2, red and green channels only: blue is
// noise under halogen) against the primary's patch gives ε(d) = 0.5 (1 − |NCC|), averaged over those
// cameras, at d = −δ, 0, +δ. Eq 7.3: when ε(0) is the lowest, δp is the parabola's minimum, else ±δ
// towards the lower side; Xp = X + δp n. Xs is one mean-curvature-flow step, X + λ ((L X) · n) n with L
// the umbrella Laplacian. Eq 7.4–7.5: X' = (wp Xp + ws Xs) / (wp + ws), wp the error curvature
// ε(−δ) − 2 ε(0) + ε(+δ) (≥ 0: how sharply the photometric error locates the surface), ws = smoothing.
// Vertices no two cameras see stay where they are (smoothing alone would shrink the surface). Iterates until
// the mean movement (over the vertices with photometric evidence) falls below stop_movement (0.1 mm for
// meshes in centimetres) or after max_iterations.
#pragma once

#include <vector>

#include "perfuse/capture/camera_rig.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

struct RefinementOptions {
  int patch_size = 15;       // n, pixels (odd)
  double step = 0.05;        // δ, mesh units (0.5 mm for centimetres)
  double smoothing = 0.001;  // ws, against wp = the error curvature
  double flow_lambda = 0.5;  // λ of the mean-curvature-flow step
  double min_cosine = 0.3;
  double stop_movement = 0.01;  // mesh units (0.1 mm for centimetres)
  int max_iterations = 30;
  std::string red = "R", green = "G";  // channels used
  int nthreads = 0;
};

struct RefinementResult {
  std::vector<geometry::Vec3> positions;  // #V refined positions
  std::vector<double> mean_movement;      // per iteration, over the vertices with photometric evidence
  int iterations = 0;
  int photometric_vertices = 0;  // vertices seen by two or more cameras in the last iteration
  std::vector<int> photometric;  // #V 1 for those vertices, else 0
};

// Inputs: the mesh (its positions are the start), the cameras and one image per camera (same order;
// each with the `red` and `green` channels). Throws Error naming the camera or channel otherwise.
RefinementResult refine_mesh(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
                             const std::vector<const image::Map*>& images,
                             const RefinementOptions& options = {});

}  // namespace perfuse::capture
