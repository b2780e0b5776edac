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

// The `count` numbers of a "v x y z" or "vt u v" line (tokens[1 .. count]); fails naming the line when
// one is missing or not a number (`what`: "vertex coordinate" or "texture coordinate").
template <class Vec, int count>
Vec parse_coordinates(const std::vector<std::string_view>& tokens, std::size_t line_number,
                      const LineError& error, const char* missing, const char* what) {
  if (tokens.size() < count + 1) error.fail(line_number, missing);
  Vec p;
  for (int k = 0; k < count; ++k) {
    if (!parse_double(tokens[k + 1], p[k])) {
      error.fail(line_number, fmt::format("{} \"{}\" is not a number", what, tokens[k + 1]));
    }
  }
  return p;
}

// One face corner, v, v/vt, v//vn or v/vt/vn, as 0-based (vertex, UV) indices (UV -1 when absent), against
// what is defined so far; fails naming the line.
std::array<int, 2> parse_face_corner(std::string_view corner, const Mesh& mesh, std::size_t line_number,
                                     const LineError& error) {
  const std::size_t slash = corner.find('/');
  long long index = 0;
  if (!parse_int(corner.substr(0, slash), index)) {
    error.fail(line_number, fmt::format("face corner \"{}\" is not v, v/vt, v//vn or v/vt/vn", corner));
  }
  const int v = resolve_obj_index(index, mesh.vertex_count());
  if (v < 0) {
    error.fail(line_number, fmt::format("face corner names vertex {}, but {} vertices are defined so far",
                                        index, mesh.vertex_count()));
  }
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
        error.fail(line_number, fmt::format("face corner names UV {}, but {} UVs are defined so far", index,
                                            mesh.uvs.size()));
      }
    }
  }
  return {v, t};
}

// Appends an "f" line's face to the mesh. The mesh gets face_uvs (-1 for the corners before) from the
// first corner with a UV on; face and face_uv are buffers reused from line to line.
void add_face(Mesh& mesh, const std::vector<std::string_view>& tokens, std::size_t line_number,
              const LineError& error, std::vector<int>& face, std::vector<int>& face_uv) {
  if (tokens.size() < 4) {
    error.fail(line_number, fmt::format("a face needs at least 3 corners, got {}", tokens.size() - 1));
  }
  face.clear();
  face_uv.clear();
  bool face_any_uv = false;
  for (std::size_t k = 1; k < tokens.size(); ++k) {
    const auto [v, t] = parse_face_corner(tokens[k], mesh, line_number, error);
    face.push_back(v);
    face_uv.push_back(t);
    face_any_uv |= t >= 0;
  }
  const bool any_uv_corner = !mesh.face_uvs.empty() || face_any_uv;
  if (face_any_uv && mesh.face_uvs.empty()) mesh.face_uvs.assign(mesh.face_vertices.size(), -1);
  mesh.face_vertices.insert(mesh.face_vertices.end(), face.begin(), face.end());
  if (any_uv_corner) mesh.face_uvs.insert(mesh.face_uvs.end(), face_uv.begin(), face_uv.end());
  mesh.face_offsets.push_back(static_cast<int>(mesh.face_vertices.size()));
}

}  // namespace

// Line by line: v, vt and f; vn, g, o, s, usemtl, mtllib, l, p are not needed by Perfuse.
Mesh read_obj(const fs::path& path) {
  const std::string text = read_whole_file(path);
  const LineError error(path);
  Mesh mesh;
  std::vector<std::string_view> tokens;
  std::vector<int> face, face_uv;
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
      mesh.positions.push_back(parse_coordinates<Vec3, 3>(
          tokens, line_number, error, "a vertex needs three coordinates (v x y z)", "vertex coordinate"));
    } else if (key == "vt") {
      mesh.uvs.push_back(parse_coordinates<Vec2, 2>(
          tokens, line_number, error, "a texture coordinate needs u and v (vt u v)", "texture coordinate"));
    } else if (key == "f") {
      add_face(mesh, tokens, line_number, error, face, face_uv);
    }
  }
  check_mesh(mesh, path.string());
  return mesh;
}

}  // namespace perfuse::geometry
