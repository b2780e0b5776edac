// perfuse/geometry/mesh.h — the indexed polygon mesh every geometry function takes.
//
// Polygons of any size (triangles, quads, n-gons) are stored as one flat corner list: the corners of
// face f are [face_offsets[f], face_offsets[f + 1]) in `face_vertices` (and in `face_uvs`). UVs have
// their own index buffer, as in OBJ, so a seam is two UV indices on one vertex. A corner without a UV
// holds -1 in `face_uvs`; a mesh without any UV has an empty `face_uvs`. Per-vertex and per-face scalar
// fields travel with the mesh (PLY stores them as properties; OBJ has no place for them).
//
// Units are whatever the file had (the ICT face: centimetres). Layer: geometry uses base and image only.
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace perfuse::geometry {

using Vec3 = std::array<double, 3>;
using Vec2 = std::array<double, 2>;

struct Mesh {
  std::vector<Vec3> positions;       // #V vertex positions
  std::vector<int> face_offsets{0};  // #F + 1 offsets into the corner arrays; face_offsets[0] = 0
  std::vector<int> face_vertices;    // #corners vertex index per corner
  std::vector<Vec2> uvs;             // #UV texture coordinates (u right, v up, as OBJ has them)
  std::vector<int> face_uvs;         // #corners UV index per corner (-1: none), or empty: no UVs at all
  std::map<std::string, std::vector<double>> vertex_fields;  // name → #V values
  std::map<std::string, std::vector<double>> face_fields;    // name → #F values

  int vertex_count() const { return static_cast<int>(positions.size()); }
  int face_count() const { return static_cast<int>(face_offsets.size()) - 1; }
  int corner_count() const { return static_cast<int>(face_vertices.size()); }
  int face_size(int face) const { return face_offsets[face + 1] - face_offsets[face]; }
  int corner(int face, int k) const { return face_offsets[face] + k; }
  int vertex(int face, int k) const { return face_vertices[face_offsets[face] + k]; }
  // Whether every corner of the face has a UV.
  bool face_has_uvs(int face) const;
  bool has_uvs() const { return !face_uvs.empty(); }

  // Appends a face of vertex indices and, optionally, one UV index per corner (empty: none).
  void add_face(const std::vector<int>& vertices, const std::vector<int>& uv_indices = {});
};

// Checks the mesh's own consistency (offsets increasing, indices in range, field sizes) and throws
// Error(kInvalidArgument) naming `what` (a file name or "mesh") and the first bad index otherwise.
void check_mesh(const Mesh& mesh, const std::string& what);

// Throws Error(kInvalidArgument) naming both meshes' vertex and face counts unless `frame` has the
// topology of `rest` (same vertex count, same faces with the same vertices).
void check_same_topology(const Mesh& rest, const Mesh& frame, const std::string& rest_name,
                         const std::string& frame_name);

}  // namespace perfuse::geometry
