// perfuse/geometry/read_mesh.h — reading meshes from OBJ and PLY files.
//
// OBJ: `v` (extra colour values ignored), `vt`, `f` with v, v/vt, v//vn and v/vt/vn corners, negative
// (relative) indices; normals, groups, materials, lines and points are ignored. PLY: ascii and
// binary_little_endian; vertex x, y, z; per-vertex UVs as u/v, s/t or texture_u/texture_v; per-face
// UVs as a `texcoord` list; faces as a `vertex_indices` (or `vertex_index`) list; every other scalar
// vertex or face property becomes a field. Errors throw perfuse::Error naming the file and, for
// malformed content, the line (OBJ, ASCII PLY) or element (binary PLY) and what was expected.
#pragma once

#include <filesystem>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

// Reads `path` by its extension (.obj or .ply, case-insensitive).
Mesh read_mesh(const std::filesystem::path& path);
Mesh read_obj(const std::filesystem::path& path);
Mesh read_ply(const std::filesystem::path& path);

}  // namespace perfuse::geometry
