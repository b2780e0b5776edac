// The recorder's raw 16-bit TIFF frames as the take reader reads them: perfuse::image::read_map (through
// OpenImageIO and libtiff, core/src/image/io.cpp), then developed (raw_development.h) as a take's frame
// is. libtiff is not instrumented here (OSS-Fuzz fuzzes it); the target covers Perfuse's side: the
// declared-size check, the channel handling and the development of whatever the file decodes to.
#include "fuzz_input.h"
#include "perfuse/capture/raw_development.h"
#include "perfuse/image/io.h"

// A lower image limit than the other targets': a 2 x 2490370 frame (20 MB as float) from a 200-byte file
// took over libFuzzer's 10 s an input to demosaic under ASan on a loaded machine (slow, not a hang).
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ::setenv("PERFUSE_MAX_IMAGE_BYTES", "4M", 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = perfuse::fuzz::write_input(perfuse::fuzz::as_text(data, size), "frame.tif");
  return perfuse::fuzz::expect_parse_or_error([&] {
    const perfuse::image::Map raw = perfuse::image::read_map(path);
    if (raw.width() < 2 || raw.height() < 2 || raw.channels() != 1) return;
    // The first byte picks the pattern, so both mono and Bayer development run.
    perfuse::capture::RawDevelopment development;
    development.pixel_format = size > 0 && (data[0] & 1) ? "BayerRG16" : "Mono16";
    development.nthreads = 1;
    perfuse::capture::develop_raw_frame(raw, development, "fuzz frame");
  });
}
