// COLMAP text camera rigs (perfuse::capture::read_colmap_cameras, session/camera_rig.cpp). The input is
// cameras.txt, a line "%%images.txt", then images.txt (a missing line: images.txt is empty).
#include "fuzz_input.h"
#include "perfuse/capture/camera_rig.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = perfuse::fuzz::as_text(data, size);
  const std::size_t split = text.find("%%images.txt\n");
  const std::string_view cameras = text.substr(0, split);
  const std::string_view images = split == text.npos ? std::string_view() : text.substr(split + 13);
  const auto cameras_txt = perfuse::fuzz::write_input(cameras, "colmap/cameras.txt");
  const auto images_txt = perfuse::fuzz::write_input(images, "colmap/images.txt");
  return perfuse::fuzz::expect_parse_or_error(
      [&] { perfuse::capture::read_colmap_cameras(cameras_txt, images_txt); });
}
