// Charts: the built-in ColorChecker 24, CSV and CGATS / IT8 files, other grids, missing patches.
#include "perfuse/capture/chart.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

using spectral::WavelengthGrid;

TEST(Chart, BuiltInColorChecker24) {
  const Chart chart = read_chart("colorchecker24", WavelengthGrid());
  EXPECT_EQ(chart.rows, 4);
  EXPECT_EQ(chart.columns, 6);
  ASSERT_EQ(chart.patch_count(), 24);
  EXPECT_EQ(chart.patch_names[0], "dark skin");
  EXPECT_EQ(chart.patch_names[23], "black 2 (1.5 D)");
  EXPECT_EQ(chart.neutral_patches, (std::vector<int>{18, 19, 20, 21, 22, 23}));
  EXPECT_NE(chart.source.find("Ohta"), std::string::npos);
  // Published values (Ohta 1997): dark skin at 400 nm 0.065, white at 700 nm.
  EXPECT_DOUBLE_EQ(chart.reflectances[0][0], 0.065);
  // The published table, read from ../shared/data when present, agrees at every grid wavelength.
  const std::filesystem::path shared = std::filesystem::path(PERFUSE_SHARED_DATA_DIR) /
                                       "charts/colorchecker24_reflectance_ohta1997_380-780nm_5nm.csv";
  if (!std::filesystem::exists(shared))
    GTEST_SKIP() << "skipped the comparison with " << shared << ": absent";
  const Chart published = read_chart(shared.string(), WavelengthGrid());
  for (int p = 0; p < 24; ++p)
    for (int k = 0; k < chart.grid().size(); ++k)
      EXPECT_EQ(chart.reflectances[p][k], published.reflectances[p][k]);
}

TEST(Chart, CsvOnAnotherGridIsResampledAndSaysSo) {
  // 20 nm table: 410 nm must be the mean of 400 and 420.
  std::string text = "# rows: 1\n# columns: 2\nwavelength_nm,a,b\n";
  for (int nm = 400; nm <= 700; nm += 20)
    text += std::to_string(nm) + "," + std::to_string(nm / 1000.0) + ",0.5\n";
  const Chart chart = parse_chart_csv(text, "test.csv", WavelengthGrid());
  EXPECT_FALSE(chart.resampling_note.empty());
  EXPECT_NEAR(chart.reflectances[0][1], 0.5 * (0.4 + 0.42), 1e-12);
  EXPECT_EQ(chart.neutral_patches, std::vector<int>{1});  // b is flat
}

TEST(Chart, MissingPatchIsAnError) {
  const std::string three_of_four =
      "# rows: 2\n# columns: 2\nwavelength_nm,a,b,c\n400,0.1,0.2,0.3\n700,0.1,0.2,0.3\n";
  try {
    parse_chart_csv(three_of_four, "short.csv", WavelengthGrid());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("short.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  const std::string empty_cell = "wavelength_nm,a,b\n400,0.1,\n700,0.1,0.2\n";
  EXPECT_THROW(parse_chart_csv(empty_cell, "cell.csv", WavelengthGrid()), Error);
  EXPECT_THROW(parse_chart_csv("wavelength_nm,a\n450,0.1\n650,0.1\n", "narrow.csv", WavelengthGrid()), Error);
}

TEST(Chart, CgatsSpectralFile) {
  const std::string text =
      "CGATS.17\nORIGINATOR \"test\"\nNUMBER_OF_FIELDS 5\nBEGIN_DATA_FORMAT\nSAMPLE_ID SAMPLE_NAME "
      "SPECTRAL_NM400 "
      "SPECTRAL_NM550 SPECTRAL_NM700\nEND_DATA_FORMAT\nNUMBER_OF_SETS 2\nBEGIN_DATA\n1 A1 10.0 20.0 30.0\n2 "
      "A2 50.0 "
      "50.0 50.0\nEND_DATA\n";
  const Chart chart = parse_chart_cgats(text, "chart.txt", WavelengthGrid(400, 700, 50));
  ASSERT_EQ(chart.patch_count(), 2);
  EXPECT_EQ(chart.patch_names[1], "A2");
  EXPECT_NEAR(chart.reflectances[0][0], 0.10, 1e-12);                             // percent → fraction
  EXPECT_NEAR(chart.reflectances[0][1], 0.10 + (0.20 - 0.10) * 50 / 150, 1e-12);  // 450 nm, interpolated
  EXPECT_EQ(chart.neutral_patches, std::vector<int>{1});
  std::string missing = text;
  missing.replace(missing.find("NUMBER_OF_SETS 2"), 16, "NUMBER_OF_SETS 3");
  EXPECT_THROW(parse_chart_cgats(missing, "chart.txt", WavelengthGrid()), Error);
  std::string short_row = text;
  short_row.replace(short_row.find("2 A2 50.0"), 9, "2 A2");
  EXPECT_THROW(parse_chart_cgats(short_row, "chart.txt", WavelengthGrid()), Error);
  // Regression from the 10-minute chart_cgats_fuzz run (issue 26): a second format block after the data
  // widened the fields past the rows already read (a heap overflow). Refused, naming the line.
  const std::string second_format =
      text +
      "BEGIN_DATA_FORMAT\nSAMPLE_ID SAMPLE_NAME SPECTRAL_NM400 SPECTRAL_NM550 SPECTRAL_NM700 "
      "SPECTRAL_NM715\nEND_DATA_FORMAT\n";
  try {
    parse_chart_cgats(second_format, "chart.txt", WavelengthGrid(400, 700, 50));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "chart.txt: line 12: a second BEGIN_DATA_FORMAT (expected one, before BEGIN_DATA)");
  }
}

TEST(Chart, MissingFileAndDefaultLayout) {
  EXPECT_THROW(read_chart("/nonexistent/chart.csv", WavelengthGrid()), Error);
  int rows = 0, columns = 0;
  chart_layout(140, &rows, &columns);
  EXPECT_EQ(rows * columns, 140);
  EXPECT_EQ(rows, 10);
  chart_layout(190, &rows, &columns);
  EXPECT_EQ(rows, 10);
  EXPECT_EQ(columns, 19);
}

// Regressions from tests/fuzz/chart_csv_fuzz (issue 26): 65536 x 65536 overflowed int (UBSan) and
// 4294967297 rows wrapped to 1, so that a 2-patch file passed as a 1 x 2 chart.
TEST(Chart, HugeDeclaredLayoutIsRefused) {
  const std::string table = "wavelength_nm,a,b\n400,0.1,0.2\n700,0.1,0.2\n";
  try {
    parse_chart_csv("# rows: 65536\n# columns: 65536\n" + table, "big.csv", WavelengthGrid());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("65536 rows x 65536 columns = 4294967296 patches, but the file has 2"),
        std::string::npos)
        << e.what();
  }
  try {
    parse_chart_csv("# rows: 4294967297\n# columns: 2\n" + table, "wrap.csv", WavelengthGrid());
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'rows' must be a positive whole number, got '4294967297'"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(parse_chart_csv("# rows: 1\n# columns: 2\n" + table, "ok.csv", WavelengthGrid()).columns, 2);
}

}  // namespace
}  // namespace perfuse::capture
