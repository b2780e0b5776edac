// Spectra as CSV (perfuse::spectral::parse_spectral_table, core/src/spectral/spectral_table.cpp), and
// each column resampled onto the default grid, as every user of a table does.
#include "fuzz_input.h"
#include "perfuse/spectral/spectral_table.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const perfuse::spectral::WavelengthGrid grid;
  return perfuse::fuzz::expect_parse_or_error([&] {
    const perfuse::spectral::SpectralTable table =
        perfuse::spectral::parse_spectral_table(perfuse::fuzz::as_text(data, size), "fuzz.csv");
    for (const std::string& name : table.column_names)
      table.resampled(name, grid);
  });
}
