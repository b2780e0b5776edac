// perfuse/geometry/mesh_report.h — what is wrong with a mesh, counted rather than thrown.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

struct MeshReport {
  int vertex_count = 0, face_count = 0;
  int triangle_count = 0, quad_count = 0, polygon_count = 0;  // faces of 3, 4 and more corners
  std::vector<int> degenerate_faces;                   // face indices: a repeated vertex or (near-)zero area
  std::vector<std::array<int, 2>> non_manifold_edges;  // vertex pairs (low, high) shared by 3+ faces
  std::vector<int> faces_without_uvs;                  // face indices with at least one corner without a UV
  std::vector<int> non_finite_vertices;                // vertex indices with a NaN or infinite coordinate
  int boundary_edge_count = 0;                         // edges used by one face (open surfaces have them)
  int unreferenced_vertex_count = 0;                   // vertices no face uses
  // No degenerate face, no non-manifold edge, no non-finite vertex.
  bool valid() const {
    return degenerate_faces.empty() && non_manifold_edges.empty() && non_finite_vertices.empty();
  }
  // One line per finding, with the first few indices ("3 degenerate faces: 7, 12, 40"); faces without
  // UVs only when some faces have UVs.
  std::vector<std::string> warnings() const;
};

// The report of `mesh`. A face is degenerate when two of its corners share a vertex or its area
// (Newell) is below `relative_area_tolerance` times the squared diagonal of the mesh's bounding box.
// Non-finite vertices make their faces neither degenerate nor valid: they are listed on their own.
MeshReport mesh_report(const Mesh& mesh, double relative_area_tolerance = 1e-14);

}  // namespace perfuse::geometry
