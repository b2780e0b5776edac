#include "perfuse/geometry/vertex_normals.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

using namespace detail;

std::vector<Vec3> vertex_normals(const Mesh& mesh, const std::vector<Vec3>& positions) {
  const std::vector<Vec3>& p = positions.empty() ? mesh.positions : positions;
  if (static_cast<int>(p.size()) != mesh.vertex_count()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("vertex_normals: {} positions for a mesh of {} vertices", p.size(), mesh.vertex_count()));
  }
  std::vector<Vec3> normals(p.size(), Vec3{0, 0, 0});
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int n = mesh.face_size(f);
    Vec3 newell{0, 0, 0};
    for (int k = 0; k < n; ++k)
      newell = newell + cross(p[mesh.vertex(f, k)], p[mesh.vertex(f, (k + 1) % n)]);
    if (!finite(newell)) continue;
    for (int k = 0; k < n; ++k) {
      Vec3& sum = normals[mesh.vertex(f, k)];
      sum = sum + newell;
    }
  }
  for (Vec3& normal : normals)
    normal = normalized(normal);
  return normals;
}

}  // namespace perfuse::geometry
