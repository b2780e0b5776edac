// Inputs checked by what they say they are (perfuse/base/file_kind.h) before a verb reads them: a skin
// table where a skin table is wanted, a melanin map where melanin is wanted. Files that say nothing are
// accepted (other tools' files, Perfuse's own from before kinds were written).
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/base/file_kind.h"
#include "perfuse/base/input_limits.h"
#include "perfuse/image/image_kind.h"
#include "perfuse/image/io.h"

namespace perfuse::cli {

// image_kind, check_image_kind: perfuse/image/image_kind.h.
using image::check_image_kind;
using image::image_kind;

// One quantity of a map (image::read_quantity), after checking that the file is not another quantity's
// map or another kind of file altogether.
inline image::Map read_checked_quantity(const std::string& path, const std::string& quantity,
                                        const std::string& consumer) {
  const std::string wanted = map_kind(quantity);
  if (!wanted.empty()) check_image_kind(path, {wanted}, consumer);
  return image::read_quantity(path, quantity);
}

// Melanin and haemoglobin maps given the wrong way round: one message naming both files and both kinds.
inline void check_not_swapped(const std::string& melanin, const std::string& haemoglobin,
                              const std::string& verb) {
  if (image_kind(melanin) == "haemoglobin_map" && image_kind(haemoglobin) == "melanin_map") {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("{} --melanin {} is a haemoglobin map and --haemoglobin {} a melanin map: the two "
                    "are swapped",
                    verb, melanin, haemoglobin));
  }
}

// A JSON input (by extension) must be one of `wanted` kinds by its "format" or "schema"; other files
// and JSON that says nothing pass (the reader that follows checks the contents).
inline void check_json_kind(const std::string& path, const std::vector<std::string>& wanted,
                            const std::string& consumer) {
  std::filesystem::path p(path);
  std::string extension = p.extension().string();
  for (char& c : extension)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension != ".json") return;
  check_json_file_size(p);
  std::ifstream in(p);
  if (!in) return;
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json doc = nlohmann::json::parse(text.str(), nullptr, false);
  if (!doc.is_object()) return;
  for (const char* key : {"format", "schema"}) {
    const auto field = doc.find(key);
    if (field != doc.end() && field->is_string()) {
      check_file_kind(path, kind_of_format(field->get<std::string>()), wanted, consumer);
      return;
    }
  }
}

}  // namespace perfuse::cli
