// perfuse/geometry/write_mesh.h — writing meshes to OBJ and PLY files, atomically.
//
// Every write goes through perfuse::write_atomically: a failed write leaves the target as it was.
// OBJ keeps positions, UVs (with their own indices) and polygons; fields are not stored. PLY keeps
// positions, polygons, UVs (per vertex when every vertex has one UV, else a per-face `texcoord`
// list) and every vertex and face field as a double property. Positions are written with 17
// significant digits (ASCII) or as doubles (binary), so a round trip is exact.
#pragma once

#include <filesystem>

#include "perfuse/geometry/mesh.h"

namespace perfuse::geometry {

enum class PlyFormat { kAscii, kBinaryLittleEndian };

// Writes `mesh` to `path` by its extension (.obj or .ply); `ply_format` applies to PLY only.
void write_mesh(const Mesh& mesh, const std::filesystem::path& path,
                PlyFormat ply_format = PlyFormat::kAscii);
void write_obj(const Mesh& mesh, const std::filesystem::path& path);
void write_ply(const Mesh& mesh, const std::filesystem::path& path, PlyFormat format = PlyFormat::kAscii);

}  // namespace perfuse::geometry
