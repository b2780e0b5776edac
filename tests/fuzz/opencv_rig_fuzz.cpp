// OpenCV YAML camera rigs (perfuse::capture::read_opencv_cameras, session/camera_rig.cpp; the YAML itself
// is cv::FileStorage's, which OpenCV fuzzes: this target is after what Perfuse does with the nodes).
#include "fuzz_input.h"
#include "perfuse/capture/camera_rig.h"

// cv::FileStorage itself asks for 80 GiB for some mangled matrices (a finding in OpenCV, not here:
// read_opencv_cameras turns the std::bad_alloc / std::length_error into an Error, camera_rig_test checks
// it). ASan returns null for such a request, as the C++ runtime does, instead of stopping the run;
// opencv_rig.options lifts libFuzzer's per-allocation limit for this target only.
extern "C" const char* __asan_default_options() {
  return "allocator_may_return_null=1";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "rig.yaml");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::capture::read_opencv_cameras(path); });
}
