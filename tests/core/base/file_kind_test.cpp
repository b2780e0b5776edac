// File kinds: what a file says it is (its kind attribute, the prose of older files, a map's channel) and
// the check of an input against it, with the message naming both kinds.
#include "perfuse/base/file_kind.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "perfuse/base/error.h"

namespace perfuse {
namespace {

std::string refusal(const std::string& path, const std::string& found, const std::vector<std::string>& wanted,
                    const std::string& consumer) {
  try {
    check_file_kind(path, found, wanted, consumer);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    return e.what();
  }
  return "(accepted)";
}

TEST(FileKind, EveryKindHasANameAndANounOnce) {
  std::set<std::string_view> names;
  for (const FileKind& kind : file_kinds()) {
    EXPECT_TRUE(names.insert(kind.name).second) << kind.name << " twice";
    EXPECT_FALSE(kind.noun.empty()) << kind.name;
    EXPECT_EQ(find_file_kind(kind.name), &kind);
  }
  EXPECT_EQ(find_file_kind("no_such_kind"), nullptr);
  EXPECT_EQ(map_kind("Haemoglobin"), "haemoglobin_map");
  EXPECT_EQ(map_kind("melanin"), "melanin_map");
  EXPECT_EQ(map_kind("R"), "");
}

TEST(FileKind, WhatAFileSaysItIs) {
  EXPECT_EQ(file_kind_of("skin_table", {"R", "G", "B"}), "skin_table");
  EXPECT_EQ(file_kind_of("albedo_lut", {"R", "G", "B"}), "albedo_lut");
  // The prose an older Perfuse wrote is read as the kind it describes.
  EXPECT_EQ(file_kind_of("skin RGB lookup table (SPEC 3)", {"R", "G", "B"}), "skin_table");  // not a citation
  EXPECT_EQ(file_kind_of("albedo lookup table (x = melanin, y = haemoglobin)", {"R", "G", "B"}),
            "albedo_lut");
  EXPECT_EQ(file_kind_of("albedo from melanin and haemoglobin maps", {"R", "G", "B"}), "albedo");
  EXPECT_EQ(file_kind_of("chromophore inversion (SPEC 3)", {"melanin"}), "melanin_map");  // not a citation
  // A map by its one channel, in any case; several channels or an unnamed quantity say nothing.
  EXPECT_EQ(file_kind_of("", {"haemoglobin"}), "haemoglobin_map");
  EXPECT_EQ(file_kind_of("", {"MELANIN"}), "melanin_map");
  EXPECT_EQ(file_kind_of("", {"Y"}), "");
  EXPECT_EQ(file_kind_of("", {"R", "G", "B"}), "");
  EXPECT_EQ(file_kind_of("something else entirely", {"R", "G", "B"}), "");
}

TEST(FileKind, JsonDocumentsByTheirFormat) {
  EXPECT_EQ(kind_of_format("perfuse camera 1"), "camera_calibration");
  EXPECT_EQ(kind_of_format("perfuse chart samples 1"), "chart_samples");
  EXPECT_EQ(kind_of_format("perfuse skin parameters 1"), "skin_parameters");
  EXPECT_EQ(kind_of_format("perfuse.rig"), "rig");
  EXPECT_EQ(kind_of_format("perfuse.session"), "session");
  EXPECT_EQ(kind_of_format("perfuse.capture.session"), "take");
  EXPECT_EQ(kind_of_format("perfuse.sessions"), "");
  EXPECT_EQ(kind_of_format("perfuse camera"), "");
  EXPECT_EQ(kind_of_format(""), "");
}

TEST(FileKind, CsvFilesByTheirHeader) {
  EXPECT_EQ(csv_kind_of({"frame", "joy", "anger"}), "weights_curve");
  EXPECT_EQ(csv_kind_of({"camera", "image", "temperature_c", "exposure_us", "gain"}), "dark_series");
  EXPECT_EQ(csv_kind_of({"wavelength_nm", "R", "G", "B"}), "camera_curves");
  EXPECT_EQ(csv_kind_of({" Wavelength ", "b", "g", "r", "ir"}), "camera_curves");  // any order, any case
  EXPECT_EQ(csv_kind_of({"wavelength_nm", "R", "G"}), "spectra");
  EXPECT_EQ(csv_kind_of({"wavelength_nm", "subject_01"}), "spectra");
  EXPECT_EQ(csv_kind_of({"wavelength_nm"}), "");  // one column says nothing
  EXPECT_EQ(csv_kind_of({"time", "joy"}), "");
  EXPECT_EQ(csv_kind_of({}), "");
}

TEST(FileKind, TheRefusalNamesBothKinds) {
  EXPECT_EQ(refusal("albedo_lut.exr", "albedo_lut", {"skin_table"}, "invert --lut"),
            "albedo_lut.exr is an albedo table (lookdev); invert --lut needs a skin table from "
            "`lut build --camera`");
  EXPECT_EQ(refusal("lut.exr", "skin_table", {"albedo_lut"}, "rig build --albedo-lut"),
            "lut.exr is a skin table (camera RGB); rig build --albedo-lut needs an albedo table from "
            "`albedo --lut-out`");
  EXPECT_EQ(refusal("H.exr", "haemoglobin_map", {"melanin_map"}, "albedo --melanin"),
            "H.exr is a haemoglobin map; albedo --melanin needs a melanin map");
  EXPECT_EQ(
      refusal("x.exr", "beta_map", {"melanin_map", "haemoglobin_map"}, "v"),
      "x.exr is a beta map (haemoglobin per unit divergence); v needs a melanin map or a haemoglobin map");
  EXPECT_EQ(refusal("x.exr", "made_up", {"skin_table"}, "v"),
            "x.exr is a \"made_up\" file; v needs a skin table from `lut build --camera`");
}

TEST(FileKind, AcceptsTheRightKindAndFilesThatSayNothing) {
  EXPECT_EQ(refusal("lut.exr", "skin_table", {"skin_table"}, "invert --lut"), "(accepted)");
  EXPECT_EQ(refusal("old.exr", "", {"skin_table"}, "invert --lut"), "(accepted)");
  EXPECT_EQ(refusal("m.exr", "melanin_map", {"haemoglobin_map", "melanin_map"}, "v"), "(accepted)");
  EXPECT_THROW(check_file_kind("x", "skin_table", {"not_a_kind"}, "v"), Error);
}

}  // namespace
}  // namespace perfuse
