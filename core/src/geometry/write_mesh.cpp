#include "perfuse/geometry/write_mesh.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include <fmt/format.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse::geometry {

namespace {

void write_text(const fs::path& path, const std::string& text) {
  write_atomically(path, [&](const fs::path& temporary) {
    std::ofstream out(temporary, std::ios::binary);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) throw Error(ErrorCode::kFileWrite, fmt::format("cannot write {}: write failed", path.string()));
  });
}

// UVs can be stored per vertex in PLY when every corner of a vertex uses the same UV value.
bool uvs_are_per_vertex(const Mesh& mesh, std::vector<Vec2>& vertex_uvs) {
  if (!mesh.has_uvs()) return false;
  vertex_uvs.assign(mesh.positions.size(), Vec2{0, 0});
  std::vector<char> seen(mesh.positions.size(), 0);
  for (int c = 0; c < mesh.corner_count(); ++c) {
    const int t = mesh.face_uvs[c], v = mesh.face_vertices[c];
    if (t < 0) return false;
    if (seen[v] && vertex_uvs[v] != mesh.uvs[t]) return false;
    vertex_uvs[v] = mesh.uvs[t];
    seen[v] = 1;
  }
  return true;
}

template <class T>
void append_binary(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

}  // namespace

void write_obj(const Mesh& mesh, const fs::path& path) {
  check_mesh(mesh, path.string());
  std::string text = "# written by Perfuse\n";
  text.reserve(mesh.positions.size() * 60 + mesh.face_vertices.size() * 16);
  for (const Vec3& p : mesh.positions)
    fmt::format_to(std::back_inserter(text), "v {:.17g} {:.17g} {:.17g}\n", p[0], p[1], p[2]);
  for (const Vec2& t : mesh.uvs)
    fmt::format_to(std::back_inserter(text), "vt {:.17g} {:.17g}\n", t[0], t[1]);
  for (int f = 0; f < mesh.face_count(); ++f) {
    text += 'f';
    for (int c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
      const int t = mesh.has_uvs() ? mesh.face_uvs[c] : -1;
      if (t >= 0) {
        fmt::format_to(std::back_inserter(text), " {}/{}", mesh.face_vertices[c] + 1, t + 1);
      } else {
        fmt::format_to(std::back_inserter(text), " {}", mesh.face_vertices[c] + 1);
      }
    }
    text += '\n';
  }
  write_text(path, text);
}

namespace {

// How write_ply lays out one mesh: binary or ASCII, UVs per vertex (vertex_uvs, #V) or per corner.
struct PlyLayout {
  bool binary = false;
  bool per_vertex_uvs = false, corner_uvs = false;
  std::vector<Vec2> vertex_uvs;
};

// The header: the vertex element (x y z, u v when per vertex, the vertex fields) and the face element
// (vertex_indices, texcoord when per corner, the face fields).
void append_ply_header(std::string& text, const Mesh& mesh, const PlyLayout& layout) {
  text += layout.binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  text += "comment written by Perfuse\n";
  fmt::format_to(std::back_inserter(text), "element vertex {}\n", mesh.vertex_count());
  text += "property double x\nproperty double y\nproperty double z\n";
  if (layout.per_vertex_uvs) text += "property double u\nproperty double v\n";
  for (const auto& [name, values] : mesh.vertex_fields)
    fmt::format_to(std::back_inserter(text), "property double {}\n", name);
  fmt::format_to(std::back_inserter(text), "element face {}\n", mesh.face_count());
  text += "property list uchar int vertex_indices\n";
  if (layout.corner_uvs) text += "property list uchar double texcoord\n";
  for (const auto& [name, values] : mesh.face_fields)
    fmt::format_to(std::back_inserter(text), "property double {}\n", name);
  text += "end_header\n";
}

// Every vertex: position, UV when per vertex, fields (ASCII at 17 significant digits: exact).
void append_ply_vertices(std::string& text, const Mesh& mesh, const PlyLayout& layout) {
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const Vec3& p = mesh.positions[v];
    if (layout.binary) {
      for (double x : p)
        append_binary(text, x);
      if (layout.per_vertex_uvs) {
        append_binary(text, layout.vertex_uvs[v][0]);
        append_binary(text, layout.vertex_uvs[v][1]);
      }
      for (const auto& [name, values] : mesh.vertex_fields)
        append_binary(text, values[v]);
    } else {
      fmt::format_to(std::back_inserter(text), "{:.17g} {:.17g} {:.17g}", p[0], p[1], p[2]);
      if (layout.per_vertex_uvs)
        fmt::format_to(std::back_inserter(text), " {:.17g} {:.17g}", layout.vertex_uvs[v][0],
                       layout.vertex_uvs[v][1]);
      for (const auto& [name, values] : mesh.vertex_fields)
        fmt::format_to(std::back_inserter(text), " {:.17g}", values[v]);
      text += '\n';
    }
  }
}

// Face f's corner UVs when per corner: a list of 2n values, empty where a corner lacks a UV.
void append_ply_corner_uvs(std::string& text, const Mesh& mesh, int f, bool binary) {
  const int n = mesh.face_size(f);
  const bool has = mesh.face_has_uvs(f);
  if (binary) {
    append_binary(text, static_cast<std::uint8_t>(has ? 2 * n : 0));
  } else {
    fmt::format_to(std::back_inserter(text), " {}", has ? 2 * n : 0);
  }
  for (int k = 0; has && k < n; ++k) {
    const Vec2& t = mesh.uvs[mesh.face_uvs[mesh.corner(f, k)]];
    if (binary) {
      append_binary(text, t[0]);
      append_binary(text, t[1]);
    } else {
      fmt::format_to(std::back_inserter(text), " {:.17g} {:.17g}", t[0], t[1]);
    }
  }
}

// Every face: its vertex list, its corner UVs when per corner, its fields.
void append_ply_faces(std::string& text, const Mesh& mesh, const PlyLayout& layout) {
  const bool binary = layout.binary;
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int n = mesh.face_size(f);
    if (binary) {
      append_binary(text, static_cast<std::uint8_t>(n));
      for (int k = 0; k < n; ++k)
        append_binary(text, static_cast<std::int32_t>(mesh.vertex(f, k)));
    } else {
      fmt::format_to(std::back_inserter(text), "{}", n);
      for (int k = 0; k < n; ++k)
        fmt::format_to(std::back_inserter(text), " {}", mesh.vertex(f, k));
    }
    if (layout.corner_uvs) append_ply_corner_uvs(text, mesh, f, binary);
    for (const auto& [name, values] : mesh.face_fields) {
      if (binary) {
        append_binary(text, values[f]);
      } else {
        fmt::format_to(std::back_inserter(text), " {:.17g}", values[f]);
      }
    }
    if (!binary) text += '\n';
  }
}

}  // namespace

void write_ply(const Mesh& mesh, const fs::path& path, PlyFormat format) {
  check_mesh(mesh, path.string());
  PlyLayout layout;
  layout.binary = format == PlyFormat::kBinaryLittleEndian;
  layout.per_vertex_uvs = uvs_are_per_vertex(mesh, layout.vertex_uvs);
  layout.corner_uvs = mesh.has_uvs() && !layout.per_vertex_uvs;
  for (int f = 0; f < mesh.face_count(); ++f) {
    if (mesh.face_size(f) > 255) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("cannot write {}: face {} has {} corners, PLY lists here hold at most 255",
                              path.string(), f, mesh.face_size(f)));
    }
  }
  std::string text = "ply\n";
  append_ply_header(text, mesh, layout);
  append_ply_vertices(text, mesh, layout);
  append_ply_faces(text, mesh, layout);
  write_text(path, text);
}

void write_mesh(const Mesh& mesh, const fs::path& path, PlyFormat ply_format) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".obj") return write_obj(mesh, path);
  if (extension == ".ply") return write_ply(mesh, path, ply_format);
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("cannot write {}: unknown mesh format \"{}\", expected .obj or .ply", path.string(),
                          extension));
}

}  // namespace perfuse::geometry
