// OBJ meshes (perfuse::geometry::read_obj, core/src/geometry/read_obj.cpp): parse, or perfuse::Error.
#include "fuzz_input.h"
#include "perfuse/geometry/read_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "input.obj");
  return perfuse::fuzz::expect_parse_or_error([&] {
    const perfuse::geometry::Mesh mesh = perfuse::geometry::read_obj(path);
    // What read_obj promises: every corner names a vertex (check_mesh).
    for (int v : mesh.face_vertices)
      if (v < 0 || v >= mesh.vertex_count()) __builtin_trap();
  });
}
