// Weights curves, CSV or JSON (perfuse::rig::read_weights_curve, core/src/rig/weights_curve.cpp), and the
// curve evaluated at its first and last keys and between them.
#include "fuzz_input.h"
#include "perfuse/rig/weights_curve.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "weights.csv");
  return perfuse::fuzz::expect_parse_or_error([&] {
    const perfuse::rig::WeightsCurve curve = perfuse::rig::read_weights_curve(path);
    if (curve.frames.empty()) return;
    curve.at(curve.frames.front());
    curve.at(curve.frames.back());
    curve.at(curve.frames.front() + (curve.frames.back() - curve.frames.front()) / 2);
  });
}
