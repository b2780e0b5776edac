// perfuse/geometry/boundary_vertices.h — which vertices lie on an open boundary.
#pragma once

#include <vector>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Output: #V flags, 1 for a vertex on an edge that only one face uses.
std::vector<char> boundary_vertices(const Mesh& mesh);

}  // namespace perfuse::geometry
