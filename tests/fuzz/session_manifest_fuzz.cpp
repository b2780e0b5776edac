// Session manifests, perfuse_session.json (perfuse::capture::read_session, session/session_manifest.cpp).
// The folder holds what the seed names (a COLMAP rig in rig/, a mesh, a 2 x 2 16-bit TIFF image, a
// calibration and a LUT) so a mutated manifest reaches past the checks of its files.
#include "fuzz_input.h"
#include "perfuse/capture/session_manifest.h"

namespace {

// tests/fuzz/corpus/raw_tiff/mono_2x2.tif.
const unsigned char kImage[] = {
    73,  73,  42,  0,   8,   0,   0,   0,   13, 0,   0,   1, 4,   0,   1,   0,   0,   0,   2,   0,   0,   0,
    1,   1,   4,   0,   1,   0,   0,   0,   2,  0,   0,   0, 2,   1,   3,   0,   1,   0,   0,   0,   16,  0,
    0,   0,   3,   1,   3,   0,   1,   0,   0,  0,   1,   0, 0,   0,   6,   1,   3,   0,   1,   0,   0,   0,
    1,   0,   0,   0,   14,  1,   2,   0,   18, 0,   0,   0, 170, 0,   0,   0,   17,  1,   4,   0,   1,   0,
    0,   0,   206, 0,   0,   0,   21,  1,   3,  0,   1,   0, 0,   0,   1,   0,   0,   0,   22,  1,   4,   0,
    1,   0,   0,   0,   2,   0,   0,   0,   23, 1,   4,   0, 1,   0,   0,   0,   8,   0,   0,   0,   28,  1,
    3,   0,   1,   0,   0,   0,   1,   0,   0,  0,   49,  1, 2,   0,   18,  0,   0,   0,   188, 0,   0,   0,
    83,  1,   3,   0,   1,   0,   0,   0,   1,  0,   0,   0, 0,   0,   0,   0,   112, 101, 114, 102, 117, 115,
    101, 32,  114, 97,  119, 32,  102, 114, 97, 109, 101, 0, 112, 101, 114, 102, 117, 115, 101, 32,  102, 117,
    122, 122, 32,  115, 101, 101, 100, 0,   0,  0,   232, 3, 208, 7,   255, 255};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool files = [] {
    perfuse::fuzz::write_input("1 PINHOLE 64 48 50 50 32 24\n", "session/rig/cameras.txt");
    perfuse::fuzz::write_input("1 1 0 0 0 0 0 1 1 cam0.png\n\n", "session/rig/images.txt");
    perfuse::fuzz::write_input("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
                               "session/mesh.obj");
    const std::string image(reinterpret_cast<const char*>(kImage), sizeof kImage);
    perfuse::fuzz::write_input(image, "session/cam0.tif");
    perfuse::fuzz::write_input("{}", "session/camera.json");
    perfuse::fuzz::write_input(image, "session/lut.tif");
    return true;
  }();
  (void)files;
  const auto path =
      perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "session/perfuse_session.json");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::capture::read_session(path.parent_path()); });
}
