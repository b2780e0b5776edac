// libFuzzer target for the rig.json loader (perfuse::rig::parse_rig_json): any bytes must either parse
// into a rig or throw perfuse::Error — never crash, hang or throw anything else. Built with clang
// (-fsanitize=fuzzer,address) when clang++ is found; the test run is brief (see CMakeLists.txt).
#include <cstddef>
#include <cstdint>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/rig/rig_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const perfuse::rig::Rig rig =
        perfuse::rig::parse_rig_json(std::string(reinterpret_cast<const char*>(data), size), "fuzz input");
    // Whatever parsed must honour the loader's promises.
    if (rig.width < 1 || rig.height < 1 || rig.downsample_factor < 1 || rig.expressions.empty())
      __builtin_trap();
    for (const auto& e : rig.expressions) {
      if (!perfuse::rig::valid_expression_name(e.name) || !(e.gain > 0)) __builtin_trap();
      if (!perfuse::rig::confined_file_name(e.bias_file.file) ||
          !perfuse::rig::confined_file_name(e.scale_file.file))
        __builtin_trap();
    }
    if (!perfuse::rig::confined_file_name(rig.h0_file.file)) __builtin_trap();
  } catch (const perfuse::Error&) {
    // The expected outcome for bad input.
  }
  return 0;
}
