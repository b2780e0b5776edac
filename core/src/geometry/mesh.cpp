#include "perfuse/geometry/mesh.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::geometry {

bool Mesh::face_has_uvs(int face) const {
  if (face_uvs.empty()) return false;
  for (int c = face_offsets[face]; c < face_offsets[face + 1]; ++c)
    if (face_uvs[c] < 0) return false;
  return true;
}

void Mesh::add_face(const std::vector<int>& vertices, const std::vector<int>& uv_indices) {
  if (!uv_indices.empty() && uv_indices.size() != vertices.size()) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("add_face: {} UV indices for a face of {} corners",
                                                         uv_indices.size(), vertices.size()));
  }
  // The first face with UVs gives every earlier corner a "no UV" entry.
  const bool with_uvs = !face_uvs.empty() || !uv_indices.empty();
  if (!uv_indices.empty() && face_uvs.empty()) face_uvs.assign(face_vertices.size(), -1);
  face_vertices.insert(face_vertices.end(), vertices.begin(), vertices.end());
  if (with_uvs) {
    if (uv_indices.empty()) {
      face_uvs.insert(face_uvs.end(), vertices.size(), -1);
    } else {
      face_uvs.insert(face_uvs.end(), uv_indices.begin(), uv_indices.end());
    }
  }
  face_offsets.push_back(static_cast<int>(face_vertices.size()));
}

void check_mesh(const Mesh& mesh, const std::string& what) {
  auto fail = [&](const std::string& message) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {}", what, message));
  };
  if (mesh.face_offsets.empty() || mesh.face_offsets[0] != 0) fail("face_offsets must start with 0");
  if (mesh.face_offsets.back() != mesh.corner_count()) {
    fail(fmt::format("face_offsets ends at {}, expected the corner count {}", mesh.face_offsets.back(),
                     mesh.corner_count()));
  }
  for (int f = 0; f < mesh.face_count(); ++f) {
    if (mesh.face_size(f) < 3)
      fail(fmt::format("face {} has {} corners, expected at least 3", f, mesh.face_size(f)));
  }
  for (int c = 0; c < mesh.corner_count(); ++c) {
    const int v = mesh.face_vertices[c];
    if (v < 0 || v >= mesh.vertex_count()) {
      fail(fmt::format("corner {} names vertex {}, expected 0..{}", c, v, mesh.vertex_count() - 1));
    }
  }
  if (!mesh.face_uvs.empty()) {
    if (static_cast<int>(mesh.face_uvs.size()) != mesh.corner_count()) {
      fail(fmt::format("{} UV corners for {} corners", mesh.face_uvs.size(), mesh.corner_count()));
    }
    for (int c = 0; c < mesh.corner_count(); ++c) {
      const int t = mesh.face_uvs[c];
      if (t < -1 || t >= static_cast<int>(mesh.uvs.size())) {
        fail(fmt::format("corner {} names UV {}, expected 0..{}", c, t, int(mesh.uvs.size()) - 1));
      }
    }
  }
  for (const auto& [name, values] : mesh.vertex_fields) {
    if (static_cast<int>(values.size()) != mesh.vertex_count()) {
      fail(fmt::format("vertex field \"{}\" has {} values for {} vertices", name, values.size(),
                       mesh.vertex_count()));
    }
  }
  for (const auto& [name, values] : mesh.face_fields) {
    if (static_cast<int>(values.size()) != mesh.face_count()) {
      fail(fmt::format("face field \"{}\" has {} values for {} faces", name, values.size(),
                       mesh.face_count()));
    }
  }
}

void check_same_topology(const Mesh& rest, const Mesh& frame, const std::string& rest_name,
                         const std::string& frame_name) {
  const bool same = rest.vertex_count() == frame.vertex_count() && rest.face_offsets == frame.face_offsets &&
                    rest.face_vertices == frame.face_vertices;
  if (same) return;
  std::string detail;
  if (rest.vertex_count() == frame.vertex_count() && rest.face_count() == frame.face_count()) {
    int f = 0;
    while (f < rest.face_count() && rest.face_size(f) == frame.face_size(f)) {
      bool equal = true;
      for (int k = 0; k < rest.face_size(f); ++k)
        equal = equal && rest.vertex(f, k) == frame.vertex(f, k);
      if (!equal) break;
      ++f;
    }
    detail = fmt::format(" (face {} differs)", f);
  }
  throw Error(
      ErrorCode::kInvalidArgument,
      fmt::format("{} has {} vertices and {} faces but {} has {} vertices and {} faces{}: a frame must "
                  "have the rest mesh's topology",
                  frame_name, frame.vertex_count(), frame.face_count(), rest_name, rest.vertex_count(),
                  rest.face_count(), detail));
}

}  // namespace perfuse::geometry
