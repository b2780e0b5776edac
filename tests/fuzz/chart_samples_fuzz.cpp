// Chart samples JSON, the calibration's input (perfuse::capture::parse_samples_json, chart_sampling.cpp).
#include "fuzz_input.h"
#include "perfuse/capture/chart_sampling.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return perfuse::fuzz::expect_parse_or_error([&] {
    perfuse::capture::parse_samples_json(std::string(perfuse::fuzz::as_text(data, size)), "fuzz.json");
  });
}
