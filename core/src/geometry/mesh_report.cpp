#include "perfuse/geometry/mesh_report.h"

#include <algorithm>

#include <fmt/format.h>

#include "triangles.h"

namespace perfuse::geometry {

using namespace detail;

namespace {

template <class T>
std::string first_few(const std::vector<T>& items, const char* singular, const char* plural) {
  std::string text = fmt::format("{} {}: ", items.size(), items.size() == 1 ? singular : plural);
  for (std::size_t i = 0; i < items.size() && i < 8; ++i) {
    if (i) text += ", ";
    if constexpr (std::is_same_v<T, std::array<int, 2>>) {
      text += fmt::format("{}-{}", items[i][0], items[i][1]);
    } else {
      text += fmt::format("{}", items[i]);
    }
  }
  if (items.size() > 8) text += ", ...";
  return text;
}

}  // namespace

std::vector<std::string> MeshReport::warnings() const {
  std::vector<std::string> lines;
  if (!non_finite_vertices.empty()) {
    lines.push_back(first_few(non_finite_vertices, "vertex with a NaN or infinite position",
                              "vertices with NaN or infinite positions"));
  }
  if (!degenerate_faces.empty())
    lines.push_back(first_few(degenerate_faces, "degenerate face", "degenerate faces"));
  if (!non_manifold_edges.empty()) {
    lines.push_back(
        first_few(non_manifold_edges, "non-manifold edge (3+ faces)", "non-manifold edges (3+ faces)"));
  }
  // A mesh with no UVs at all is not a problem until a texel output asks for them (an error there).
  if (!faces_without_uvs.empty() && static_cast<int>(faces_without_uvs.size()) < face_count) {
    lines.push_back(first_few(faces_without_uvs, "face without UVs", "faces without UVs"));
  }
  if (unreferenced_vertex_count > 0)
    lines.push_back(fmt::format("{} unreferenced vertices", unreferenced_vertex_count));
  return lines;
}

MeshReport mesh_report(const Mesh& mesh, double relative_area_tolerance) {
  check_mesh(mesh, "mesh");
  MeshReport report;
  report.vertex_count = mesh.vertex_count();
  report.face_count = mesh.face_count();
  for (int v = 0; v < mesh.vertex_count(); ++v)
    if (!finite(mesh.positions[v])) report.non_finite_vertices.push_back(v);
  const double min_area = relative_area_tolerance * squared_extent(mesh.positions);

  std::vector<std::array<int, 2>> edges;
  edges.reserve(mesh.corner_count());
  std::vector<char> used(mesh.vertex_count(), 0);
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int n = mesh.face_size(f);
    if (n == 3) {
      ++report.triangle_count;
    } else if (n == 4) {
      ++report.quad_count;
    } else {
      ++report.polygon_count;
    }
    bool repeated = false, has_non_finite = false;
    Vec3 newell{0, 0, 0};
    for (int k = 0; k < n; ++k) {
      const int a = mesh.vertex(f, k), b = mesh.vertex(f, (k + 1) % n);
      used[a] = 1;
      for (int j = k + 1; j < n; ++j)
        repeated = repeated || mesh.vertex(f, j) == a;
      has_non_finite = has_non_finite || !finite(mesh.positions[a]);
      newell = newell + cross(mesh.positions[a], mesh.positions[b]);
      edges.push_back({std::min(a, b), std::max(a, b)});
    }
    if (repeated || (!has_non_finite && 0.5 * norm(newell) <= min_area)) report.degenerate_faces.push_back(f);
    if (!mesh.face_has_uvs(f)) report.faces_without_uvs.push_back(f);
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i])
      ++j;
    if (j - i == 1) ++report.boundary_edge_count;
    if (j - i > 2) report.non_manifold_edges.push_back(edges[i]);
    i = j;
  }
  report.unreferenced_vertex_count = static_cast<int>(std::count(used.begin(), used.end(), 0));
  return report;
}

}  // namespace perfuse::geometry
