// Recorder takes, session.json (perfuse::capture::read_recorded_take, session/recorded_take.cpp).
#include "fuzz_input.h"
#include "perfuse/capture/take_session.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "take/session.json");
  return perfuse::fuzz::expect_parse_or_error(
      [&] { perfuse::capture::read_recorded_take(path.parent_path()); });
}
