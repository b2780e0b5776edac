#include "perfuse/geometry/read_mesh.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "mesh_text.h"
#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse::geometry {

using namespace detail;

namespace {

// Resolves an OBJ index (1-based, or negative: relative to the end) into 0-based, or -1 when invalid.
int resolve_obj_index(long long index, int count) {
  if (index > 0 && index <= count) return static_cast<int>(index - 1);
  if (index < 0 && -index <= count) return static_cast<int>(count + index);
  return -1;
}

}  // namespace

Mesh read_obj(const fs::path& path) {
  const std::string text = read_whole_file(path);
  const LineError error(path);
  Mesh mesh;
  std::vector<std::string_view> tokens;
  std::vector<int> face, face_uv;
  bool any_uv_corner = false;
  std::vector<bool> face_uv_present;  // filled only until the first UV corner is seen
  std::size_t line_number = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_number;
    // Line continuation ("\" at the end) is rare in exported files and not supported.
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    split(line, tokens);
    if (tokens.empty()) continue;
    const std::string_view key = tokens[0];
    if (key == "v") {
      if (tokens.size() < 4) error.fail(line_number, "a vertex needs three coordinates (v x y z)");
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        if (!parse_double(tokens[k + 1], p[k])) {
          error.fail(line_number, fmt::format("vertex coordinate \"{}\" is not a number", tokens[k + 1]));
        }
      }
      mesh.positions.push_back(p);
    } else if (key == "vt") {
      if (tokens.size() < 3) error.fail(line_number, "a texture coordinate needs u and v (vt u v)");
      Vec2 t;
      for (int k = 0; k < 2; ++k) {
        if (!parse_double(tokens[k + 1], t[k])) {
          error.fail(line_number, fmt::format("texture coordinate \"{}\" is not a number", tokens[k + 1]));
        }
      }
      mesh.uvs.push_back(t);
    } else if (key == "f") {
      if (tokens.size() < 4) {
        error.fail(line_number, fmt::format("a face needs at least 3 corners, got {}", tokens.size() - 1));
      }
      face.clear();
      face_uv.clear();
      bool face_any_uv = false;
      for (std::size_t k = 1; k < tokens.size(); ++k) {
        const std::string_view corner = tokens[k];
        const std::size_t slash = corner.find('/');
        long long index = 0;
        if (!parse_int(corner.substr(0, slash), index)) {
          error.fail(line_number, fmt::format("face corner \"{}\" is not v, v/vt, v//vn or v/vt/vn", corner));
        }
        const int v = resolve_obj_index(index, mesh.vertex_count());
        if (v < 0) {
          error.fail(line_number,
                     fmt::format("face corner names vertex {}, but {} vertices are defined so far", index,
                                 mesh.vertex_count()));
        }
        face.push_back(v);
        int t = -1;
        if (slash != std::string_view::npos) {
          const std::string_view rest = corner.substr(slash + 1);
          const std::string_view uv_token = rest.substr(0, rest.find('/'));
          if (!uv_token.empty()) {
            if (!parse_int(uv_token, index)) {
              error.fail(line_number, fmt::format("face corner \"{}\": UV index is not a number", corner));
            }
            t = resolve_obj_index(index, static_cast<int>(mesh.uvs.size()));
            if (t < 0) {
              error.fail(line_number, fmt::format("face corner names UV {}, but {} UVs are defined so far",
                                                  index, mesh.uvs.size()));
            }
            face_any_uv = true;
          }
        }
        face_uv.push_back(t);
      }
      if (face_any_uv && !any_uv_corner) {
        any_uv_corner = true;
        mesh.face_uvs.assign(mesh.face_vertices.size(), -1);
      }
      mesh.face_vertices.insert(mesh.face_vertices.end(), face.begin(), face.end());
      if (any_uv_corner) mesh.face_uvs.insert(mesh.face_uvs.end(), face_uv.begin(), face_uv.end());
      mesh.face_offsets.push_back(static_cast<int>(mesh.face_vertices.size()));
    }
    // vn, g, o, s, usemtl, mtllib, l, p: not needed by Perfuse.
  }
  check_mesh(mesh, path.string());
  return mesh;
}

}  // namespace perfuse::geometry
