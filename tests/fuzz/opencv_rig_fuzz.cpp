// OpenCV calibration YAML camera rigs (perfuse::capture::read_opencv_cameras, session/camera_rig.cpp, on
// the parser of session/opencv_yaml.cpp): the YAML and what Perfuse does with its nodes. Until issue 26
// the YAML was cv::FileStorage's, which hung and allocated gigabytes on mangled inputs (the
// corpus/opencv_rig/regression-* files); with our own parser an allocation over libFuzzer's limits is a
// finding like any other, so this target has no options of its own.
#include "fuzz_input.h"
#include "perfuse/capture/camera_rig.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "rig.yaml");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::capture::read_opencv_cameras(path); });
}
