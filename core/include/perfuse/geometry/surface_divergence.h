// perfuse/geometry/surface_divergence.h — surface divergence of a mesh deformation relative to a rest
// (neutral) mesh, per triangle, per face and per vertex (docs/science.md §5.9, §6; Eq 8.16–8.24).
//
// Per triangle, from the deformation gradient F (3 × 2, rest tangent plane → deformed edges): the
// tangential strain is the stretch U = sqrt(FᵀF), and the divergence is its trace minus the identity's,
// tr(U) − 2. That is rotation-invariant (rigid motion gives exactly 0), gives 2(s − 1) for a uniform
// scale s and ε for a stretch by ε along one axis, and equals the linearised divergence of the
// displacement (∂ΔT/∂t + ∂ΔB/∂b of the geometry-image method) to first order. Computed from the two
// triangles' metric tensors (edge Gram matrices G0, G1): tr(U) = sqrt(tr(G0⁻¹G1) + 2 sqrt(det G1/det G0)).
//
// Polygons are fans of triangles; a face's value is the rest-area-weighted mean of its triangles', a
// vertex's the rest-area-weighted mean of the triangles around it. Everything that depends only on the
// rest mesh (G0⁻¹, areas, the vertex → triangle table) is built once by DivergenceOperator; applying it
// to a frame costs a pass over the triangles and one over the vertices, threaded with oneTBB.
// Degenerate rest triangles (area below 1e-14 of the bounding box diagonal squared, or non-finite) are
// skipped and counted; a face or vertex with no usable triangle gets 0.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Divergence of one frame at every level the operator computes.
struct DivergenceFrame {
  std::vector<double> triangle;  // #T, fan triangles in face order
  std::vector<double> face;      // #F
  std::vector<double> vertex;    // #V
};

class DivergenceOperator {
 public:
  // Precomputes from the rest mesh. Throws Error(kInvalidArgument) for an inconsistent mesh or a
  // non-finite rest position (naming the vertex).
  explicit DivergenceOperator(const Mesh& rest);

  int vertex_count() const { return vertex_count_; }
  int face_count() const { return face_count_; }
  int triangle_count() const { return static_cast<int>(triangle_vertices_.size()); }
  // Rest triangles skipped as degenerate, and the faces all of whose triangles were.
  int degenerate_triangle_count() const { return degenerate_triangles_; }
  int degenerate_face_count() const { return degenerate_faces_; }
  // #T by 3 vertex indices and #T polygon index of the fan triangles.
  const std::vector<std::array<int, 3>>& triangle_vertices() const { return triangle_vertices_; }
  const std::vector<int>& triangle_faces() const { return triangle_face_; }

  // Inputs: positions  #V by 3 deformed positions (double, or float xyz triples as hosts hand them).
  // Output: `out` (resized as needed, so buffers are reused from frame to frame). `per_vertex` false
  // skips the vertex pass. Throws Error(kInvalidArgument) for a wrong vertex count or a non-finite
  // position (naming the vertex). nthreads: 0 the process default, 1 the calling thread.
  void apply(const std::vector<Vec3>& positions, DivergenceFrame& out, bool per_vertex = true,
             int nthreads = 0) const;
  void apply(const float* xyz, int vertex_count, DivergenceFrame& out, bool per_vertex = true,
             int nthreads = 0) const;

 private:
  template <class Position>
  void apply_impl(const Position& position, int vertex_count, DivergenceFrame& out, bool per_vertex,
                  int nthreads) const;

  int vertex_count_ = 0, face_count_ = 0;
  int degenerate_triangles_ = 0, degenerate_faces_ = 0;
  std::vector<std::array<int, 3>> triangle_vertices_;
  std::vector<int> triangle_face_;
  // Per triangle: G0⁻¹ entries (c, −2b, a) / det G0 and 1 / det G0, with the rest Gram [[a, b], [b, c]].
  std::vector<std::array<double, 4>> inverse_metric_;
  // Face → its triangles [face_triangle_offsets[f], face_triangle_offsets[f + 1]) with rest areas, and
  // 1 / Σ area per face (0 for a face without area).
  std::vector<int> face_triangle_offsets_;
  std::vector<float> triangle_areas_;
  std::vector<double> face_inverse_area_;
  // Vertex → triangles around it (CSR) with their rest areas, and 1 / Σ area per vertex. Areas are
  // floats (memory traffic is the cost per frame); the weighted mean divides by the sum of the same
  // floats, so a constant field stays exactly constant.
  std::vector<int> vertex_offsets_, vertex_triangles_;
  std::vector<float> vertex_areas_;
  std::vector<double> vertex_inverse_area_;
};

enum class MeshElement { kVertex, kFace };

// Convenience: the divergence of `frame` relative to `rest` (same topology, checked: the error names
// both meshes' vertex and face counts), per vertex (#V) or per face (#F).
std::vector<double> surface_divergence(const Mesh& rest, const Mesh& frame,
                                       MeshElement element = MeshElement::kVertex, int nthreads = 0);

}  // namespace perfuse::geometry
