// perfuse/base/file_kind.h — what a file says it is, checked against what an input wants.
//
// Tables, models and calibrations carry their kind by name: the EXR attribute "perfuse:Kind"
// ("skin_table", "albedo_lut", …) or a JSON document's "format" / "schema" ("perfuse camera 1", …). Maps say
// what they hold by their channel name ("melanin", "haemoglobin", …) and unit. Every verb checks what it is
// given, so an albedo table handed to `invert` fails at once, naming both kinds, instead of giving wrong
// maps.
//
// Files that say nothing (no kind attribute, a map whose one channel is "Y" or "R") are accepted
// everywhere: that is every file from other tools and from Perfuse before kinds were recorded. The
// descriptive kinds Perfuse wrote before they were names (prose such as "skin RGB lookup table (…)") are
// read as the kinds they describe.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace perfuse {

inline constexpr const char* kKindAttribute = "perfuse:Kind";

struct FileKind {
  std::string_view name;       // "skin_table"
  std::string_view noun;       // "a skin table"
  std::string_view qualifier;  // "(camera RGB)": what tells it from its neighbours; may be empty
  std::string_view made_by;    // "`lut build --camera`" (empty: many tools make it, e.g. maps)
};

// Every kind Perfuse writes. The maps' kinds are named after their channel: "melanin_map" is a map
// whose one channel is "melanin".
const std::vector<FileKind>& file_kinds();
// The kind called `name`, or nullptr.
const FileKind* find_file_kind(std::string_view name);
// The kind of a map holding `quantity` ("haemoglobin" → "haemoglobin_map"), or "" when the quantity is
// not one Perfuse names.
std::string map_kind(std::string_view quantity);

// What a file says it is: its kind attribute (a kind's name, or the prose an older Perfuse wrote) or,
// without one, a one-channel map's channel name (case-insensitive). "" when it says nothing.
std::string file_kind_of(std::string_view kind_attribute, const std::vector<std::string>& channel_names);

// What a CSV says it is by its header row (the cells, unquoted): "weights_curve" (frame,<expression>,…),
// "dark_series" (camera,image,…), "camera_curves" (wavelength…,R,G,B in any order, case-insensitive),
// "spectra" (wavelength… and other columns); "" for anything else.
std::string csv_kind_of(const std::vector<std::string>& header);

// The kind a JSON document says it is by its "format" ("perfuse camera 1", "perfuse chart samples 1",
// "perfuse skin parameters 1") or "schema" ("perfuse.rig", "perfuse.session", "perfuse.capture.session");
// "" for anything else.
std::string kind_of_format(std::string_view format);

// Checks that `found` (from file_kind_of) is one of `wanted`; "" is accepted. Otherwise throws
// Error(kInvalidArgument) naming both, for example
//   "albedo_lut.exr is an albedo table (lookdev); invert --lut needs a skin table from `lut build --camera`"
// `consumer` is the verb and option that reads the file ("invert --lut").
void check_file_kind(std::string_view path, std::string_view found, const std::vector<std::string>& wanted,
                     std::string_view consumer);

}  // namespace perfuse
