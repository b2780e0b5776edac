#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/geometry/mesh_report.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/write_mesh.h"
#include "scratch_folder.h"
#include "test_meshes.h"

using perfuse::Error;
using perfuse::ErrorCode;
using perfuse::geometry::Mesh;
using perfuse::geometry::PlyFormat;
using perfuse::testing::ScratchFolder;

namespace {

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// The message of the Error that `body` throws, with its code checked.
template <class Body>
std::string error_message(Body body, ErrorCode code) {
  try {
    body();
  } catch (const Error& error) {
    EXPECT_EQ(error.code(), code) << error.what();
    return error.what();
  }
  ADD_FAILURE() << "no perfuse::Error thrown";
  return "";
}

// A mixed mesh: a triangle, a quad and a pentagon, UVs with a seam (vertex 1 has two UVs), fields.
Mesh mixed_mesh() {
  Mesh mesh;
  mesh.positions = {{0, 0, 0},   {1, 0, 0},      {1, 1, 0},        {0, 1, 0},
                    {2, 0.5, 0}, {1.5, 2, 0.25}, {0.5, 2.5, 0.125}};
  mesh.uvs = {{0, 0}, {0.5, 0}, {0.5, 0.5}, {0, 0.5}, {0.9, 0.25}, {0.6, 0.1}, {0.75, 0.9}, {0.25, 0.95}};
  mesh.add_face({0, 1, 2, 3}, {0, 1, 2, 3});
  mesh.add_face({1, 4, 2}, {5, 4, 2});
  mesh.add_face({3, 2, 5, 6, 0}, {3, 2, 6, 7, 0});
  mesh.vertex_fields["weight"] = {0.5, 1, 1.5, 2, 2.5, 3, 3.5};
  mesh.face_fields["region"] = {1, 2, 3};
  return mesh;
}

void expect_same_geometry(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.vertex_count(), b.vertex_count());
  ASSERT_EQ(a.face_offsets, b.face_offsets);
  ASSERT_EQ(a.face_vertices, b.face_vertices);
  for (int v = 0; v < a.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(a.positions[v][k], b.positions[v][k]);
  ASSERT_EQ(a.has_uvs(), b.has_uvs());
  for (int c = 0; c < a.corner_count() && a.has_uvs(); ++c) {
    EXPECT_EQ(a.uvs[a.face_uvs[c]], b.uvs[b.face_uvs[c]]) << "corner " << c;
  }
}

TEST(MeshIo, ObjRoundTripKeepsPolygonsUvsAndExactPositions) {
  ScratchFolder folder;
  Mesh mesh = mixed_mesh();
  mesh.positions[6] = {0.1, 1.0 / 3.0, -2e-7};
  perfuse::geometry::write_obj(mesh, folder / "mixed.obj");
  const Mesh read = perfuse::geometry::read_obj(folder / "mixed.obj");
  expect_same_geometry(mesh, read);
  EXPECT_EQ(read.uvs.size(), mesh.uvs.size());
  EXPECT_EQ(folder.entries(), 1);  // nothing left beside the target
}

TEST(MeshIo, PlyRoundTripAsciiAndBinaryKeepFields) {
  ScratchFolder folder;
  const Mesh mesh = mixed_mesh();
  for (PlyFormat format : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    const auto path = folder / (format == PlyFormat::kAscii ? "ascii.ply" : "binary.ply");
    perfuse::geometry::write_ply(mesh, path, format);
    const Mesh read = perfuse::geometry::read_mesh(path);
    expect_same_geometry(mesh, read);
    EXPECT_EQ(read.vertex_fields.at("weight"), mesh.vertex_fields.at("weight"));
    EXPECT_EQ(read.face_fields.at("region"), mesh.face_fields.at("region"));
  }
}

TEST(MeshIo, ReadsObjVariantsBlenderWrites) {
  ScratchFolder folder;
  // Normals, groups, materials, smoothing, v//vn corners, negative indices, comments, CRLF endings.
  write_file(folder / "blender.obj",
             "# Blender 3.4\r\nmtllib x.mtl\r\no Plane\r\nv -1 0 1\r\nv 1 0 1\r\nv -1 0 -1\r\nv 1 0 -1\r\n"
             "vn 0 1 0\r\nvt 0 0\r\nvt 1 0\r\nvt 0 1\r\nvt 1 1\r\ns 0\r\nusemtl None\r\n"
             "f 1/1/1 2/2/1 4/4/1 3/3/1\r\nf -4//1 -3//1 -1//1\r\n");
  const Mesh mesh = perfuse::geometry::read_obj(folder / "blender.obj");
  EXPECT_EQ(mesh.vertex_count(), 4);
  ASSERT_EQ(mesh.face_count(), 2);
  EXPECT_EQ(mesh.face_size(0), 4);
  EXPECT_EQ(mesh.vertex(1, 2), 3);
  EXPECT_TRUE(mesh.face_has_uvs(0));
  EXPECT_FALSE(mesh.face_has_uvs(1));
  EXPECT_EQ(mesh.uvs[mesh.face_uvs[2]], (perfuse::geometry::Vec2{1, 1}));
}

TEST(MeshIo, ErrorsNameTheFileAndLine) {
  ScratchFolder folder;
  write_file(folder / "bad_number.obj", "v 0 0 0\nv 1 x 0\n");
  std::string message =
      error_message([&] { perfuse::geometry::read_obj(folder / "bad_number.obj"); }, ErrorCode::kFileRead);
  EXPECT_NE(message.find("bad_number.obj:2:"), std::string::npos) << message;
  EXPECT_NE(message.find("\"x\""), std::string::npos) << message;

  write_file(folder / "bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n");
  message =
      error_message([&] { perfuse::geometry::read_obj(folder / "bad_index.obj"); }, ErrorCode::kFileRead);
  EXPECT_NE(message.find("bad_index.obj:5:"), std::string::npos) << message;
  EXPECT_NE(message.find("vertex 7"), std::string::npos) << message;

  write_file(folder / "short.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n");
  message = error_message([&] { perfuse::geometry::read_ply(folder / "short.ply"); }, ErrorCode::kFileRead);
  EXPECT_NE(message.find("short.ply:12:"), std::string::npos) << message;

  write_file(folder / "big_endian.ply", "ply\nformat binary_big_endian 1.0\nend_header\n");
  message =
      error_message([&] { perfuse::geometry::read_ply(folder / "big_endian.ply"); }, ErrorCode::kFileRead);
  EXPECT_NE(message.find("big_endian.ply:2:"), std::string::npos) << message;

  message =
      error_message([&] { perfuse::geometry::read_mesh(folder / "missing.obj"); }, ErrorCode::kFileNotFound);
  EXPECT_NE(message.find("missing.obj"), std::string::npos) << message;
  message =
      error_message([&] { perfuse::geometry::read_mesh(folder / "mesh.stl"); }, ErrorCode::kInvalidArgument);
  EXPECT_NE(message.find(".stl"), std::string::npos) << message;
}

TEST(MeshIo, FailedWriteLeavesTheTargetAlone) {
  ScratchFolder folder;
  const Mesh mesh = mixed_mesh();
  const std::string message =
      error_message([&] { perfuse::geometry::write_obj(mesh, folder / "no_such_folder" / "out.obj"); },
                    ErrorCode::kFileWrite);
  EXPECT_NE(message.find("no_such_folder"), std::string::npos) << message;
  // A mesh PLY cannot hold (a face of 300 corners) fails before anything is written.
  Mesh big;
  std::vector<int> corners;
  for (int k = 0; k < 300; ++k) {
    const double a = 2 * perfuse::testing::kPi * k / 300;
    big.positions.push_back({std::cos(a), std::sin(a), 0});
    corners.push_back(k);
  }
  big.add_face(corners);
  write_file(folder / "keep.ply", "old");
  error_message([&] { perfuse::geometry::write_ply(big, folder / "keep.ply"); }, ErrorCode::kInvalidArgument);
  std::ifstream in(folder / "keep.ply");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "old");
  EXPECT_EQ(folder.entries(), 1);
}

TEST(MeshReport, CountsDegenerateNonManifoldAndUvLessFaces) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, -1, 0}, {2, 0, 0}};
  mesh.uvs = {{0, 0}, {1, 0}, {0, 1}};
  mesh.add_face({0, 1, 2}, {0, 1, 2});
  mesh.add_face({1, 0, 3}, {1, 0, 2});
  mesh.add_face({0, 1, 4});             // the third face on edge 0-1: non-manifold; no UVs
  mesh.add_face({0, 1, 5}, {0, 1, 2});  // collinear: zero area, and a fourth face on 0-1
  mesh.add_face({2, 2, 3}, {0, 1, 2});  // repeated vertex
  const auto report = perfuse::geometry::mesh_report(mesh);
  EXPECT_EQ(report.triangle_count, 5);
  EXPECT_EQ(report.degenerate_faces, (std::vector<int>{3, 4}));
  ASSERT_EQ(report.non_manifold_edges.size(), 1u);
  EXPECT_EQ(report.non_manifold_edges[0], (std::array<int, 2>{0, 1}));
  EXPECT_EQ(report.faces_without_uvs, (std::vector<int>{2}));
  EXPECT_FALSE(report.valid());
  EXPECT_EQ(report.warnings().size(), 3u);

  // A closed sphere is valid and has no boundary.
  const auto sphere = perfuse::geometry::mesh_report(perfuse::testing::icosphere(1, 2));
  EXPECT_TRUE(sphere.valid());
  EXPECT_EQ(sphere.boundary_edge_count, 0);
  EXPECT_EQ(sphere.vertex_count, 162);  // 10 · 4² + 2
}

TEST(MeshReport, ListsNonFiniteVertices) {
  Mesh mesh = perfuse::testing::grid_mesh(3, 3, [](double u, double v) {
    return perfuse::geometry::Vec3{u, v, 0};
  });
  mesh.positions[5][1] = std::nan("");
  const auto report = perfuse::geometry::mesh_report(mesh);
  EXPECT_EQ(report.non_finite_vertices, (std::vector<int>{5}));
  EXPECT_FALSE(report.valid());
  EXPECT_EQ(report.boundary_edge_count, 12);
}

// Regression from tests/fuzz/ply_fuzz (issue 26): a list count stored as a float NaN reached a cast to int
// (undefined; UBSan), and 2.5 was read as 2. Both are refused, naming the face and the list.
TEST(ReadPly, FloatListCountsMustBeWholeNumbers) {
  ScratchFolder scratch;
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list float int vertex_indices\nend_header\n";
  auto body = [](float count) {
    std::string bytes;
    const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const std::int32_t corners[3] = {0, 1, 2};
    bytes.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    bytes.append(reinterpret_cast<const char*>(&count), sizeof count);
    bytes.append(reinterpret_cast<const char*>(corners), sizeof corners);
    return bytes;
  };
  write_file(scratch / "three.ply", header + body(3.0f));
  EXPECT_EQ(perfuse::geometry::read_ply(scratch / "three.ply").face_size(0), 3);
  for (const float count : {std::nanf(""), 2.5f}) {
    write_file(scratch / "bad.ply", header + body(count));
    const std::string message =
        error_message([&] { perfuse::geometry::read_ply(scratch / "bad.ply"); }, ErrorCode::kFileRead);
    EXPECT_NE(message.find("face 0: list vertex_indices has"), std::string::npos) << message;
    EXPECT_NE(message.find("expected a whole number 0 … 1e6"), std::string::npos) << message;
  }
}

}  // namespace
