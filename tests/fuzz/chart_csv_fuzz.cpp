// Chart reflectances as CSV (perfuse::capture::parse_chart_csv, core/capture/src/calibration/chart.cpp).
#include "fuzz_input.h"
#include "perfuse/capture/chart.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const perfuse::spectral::WavelengthGrid grid;  // 400:700:10
  return perfuse::fuzz::expect_parse_or_error(
      [&] { perfuse::capture::parse_chart_csv(perfuse::fuzz::as_text(data, size), "fuzz.csv", grid); });
}
