// OpenCV YAML camera rigs (perfuse::capture::read_opencv_cameras, session/camera_rig.cpp; the YAML itself
// is cv::FileStorage's, which OpenCV fuzzes: this target is after what Perfuse does with the nodes).
#include "fuzz_input.h"
#include "perfuse/capture/camera_rig.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "rig.yaml");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::capture::read_opencv_cameras(path); });
}
