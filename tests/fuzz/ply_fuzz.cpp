// PLY meshes, ASCII and binary (perfuse::geometry::read_ply, core/src/geometry/read_ply.cpp).
#include "fuzz_input.h"
#include "perfuse/geometry/read_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "input.ply");
  return perfuse::fuzz::expect_parse_or_error([&] {
    const perfuse::geometry::Mesh mesh = perfuse::geometry::read_ply(path);
    for (int v : mesh.face_vertices)
      if (v < 0 || v >= mesh.vertex_count()) __builtin_trap();
  });
}
