// perfuse/geometry/vertex_normals.h — area-weighted vertex normals of a polygon mesh.
#pragma once

#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Inputs:
//   mesh       #V vertices, #F polygons (counter-clockwise seen from outside gives outward normals)
//   positions  #V by 3 positions to use instead of mesh.positions (empty: mesh.positions)
// Output: #V by 3 unit normals, the normalised sum of the Newell normals of the faces around each
// vertex (so each face weighs by its area); (0, 0, 0) for a vertex no face with an area uses.
std::vector<Vec3> vertex_normals(const Mesh& mesh, const std::vector<Vec3>& positions = {});

}  // namespace perfuse::geometry
