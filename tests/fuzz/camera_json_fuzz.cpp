// camera.json written by `perfuse calibrate` (perfuse::capture::read_camera, spectral_calibration.cpp).
#include "fuzz_input.h"
#include "perfuse/capture/spectral_calibration.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const perfuse::spectral::WavelengthGrid grid;
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "camera.json");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::capture::read_camera(path.string(), grid); });
}
