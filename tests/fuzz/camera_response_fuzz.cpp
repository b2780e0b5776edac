// Camera sensitivity curves as CSV (perfuse::spectral::read_camera_response, spectral/camera_response.cpp).
#include "fuzz_input.h"
#include "perfuse/spectral/camera_response.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const perfuse::spectral::WavelengthGrid grid;
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "camera.csv");
  return perfuse::fuzz::expect_parse_or_error([&] { perfuse::spectral::read_camera_response(path, grid); });
}
