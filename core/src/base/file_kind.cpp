// file_kind.cpp — the kinds Perfuse writes and the check of an input's kind (perfuse/base/file_kind.h).
#include "perfuse/base/file_kind.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/text.h"

namespace perfuse {

const std::vector<FileKind>& file_kinds() {
  static const std::vector<FileKind> kinds = {
      {"skin_table", "a skin table", "(camera RGB)", "`lut build --camera`"},
      {"albedo_lut", "an albedo table", "(lookdev)", "`albedo --lut-out`"},
      {"albedo", "an albedo map", "(lookdev)", "`albedo --out`"},
      {"skin_photo", "a simulated skin photo", "", "`simulate skin`"},
      {"chart_photo", "a simulated chart photo", "", "`simulate chart`"},
      {"dark_model", "a dark-current model", "", "`dark fit`"},
      {"camera_calibration", "a camera calibration", "(camera x light curves)", "`calibrate`"},
      {"chart_samples", "chart samples", "(patch colours of a chart photo)", "`chart sample`"},
      {"skin_parameters", "skin parameters", "(a skin model fit)", "`skin fit`"},
      {"melanin_map", "a melanin map", "", ""},
      {"haemoglobin_map", "a haemoglobin map", "", ""},
      {"shading_map", "a shading map", "", ""},
      {"confidence_map", "a confidence map", "", "`invert`"},
      {"beta_map", "a beta map", "(haemoglobin per unit divergence)", "`geo fit`"},
      {"divergence_map", "a divergence map", "", "`geo divergence`"},
      {"gain_map", "a gain map", "(a rig state's factor on the haemoglobin)", ""},
      {"rig", "an appearance rig", "", "`rig build`"},
      {"session", "a capture session", "(perfuse_session.json)", "`session from-take` or `session simulate`"},
      {"take", "a recorder take", "(session.json)", "`capture record`"},
      {"weights_curve", "a weights curve", "(CSV frame,<expression>,...)", ""},
      {"camera_curves", "a camera sensitivity table", "(CSV wavelength_nm,R,G,B)", ""},
      {"spectra", "a spectral table", "(CSV wavelength_nm,<name>,...)", ""},
      {"dark_series", "a dark-frame series", "(CSV camera,image,temperature_c,...)", "`capture dark`"},
  };
  return kinds;
}

const FileKind* find_file_kind(std::string_view name) {
  for (const FileKind& kind : file_kinds())
    if (kind.name == name) return &kind;
  return nullptr;
}

std::string map_kind(std::string_view quantity) {
  const std::string name = lowercase(std::string(quantity)) + "_map";
  return find_file_kind(name) ? name : std::string();
}

std::string file_kind_of(std::string_view kind_attribute, const std::vector<std::string>& channel_names) {
  if (!kind_attribute.empty()) {
    if (find_file_kind(kind_attribute)) return std::string(kind_attribute);
    // The prose of Perfuse before kinds were names.
    static const std::pair<std::string_view, std::string_view> legacy[] = {
        {"skin RGB lookup table (SPEC 3)", "skin_table"},  // old prose: not a citation
        {"albedo lookup table (x = melanin, y = haemoglobin)", "albedo_lut"},
        {"albedo from melanin and haemoglobin maps", "albedo"},
        {"simulated cross-polarised skin photo (Kubelka-Munk, SPEC 3)", "skin_photo"},  // not a citation
    };
    for (const auto& [prose, name] : legacy)
      if (kind_attribute == prose) return std::string(name);
    // "chromophore inversion (SPEC 3)" (old prose, not a citation) and unknown prose: the channel says
    // which map it is.
  }
  if (channel_names.size() == 1) return map_kind(channel_names.front());
  return {};
}

std::string csv_kind_of(const std::vector<std::string>& header) {
  if (header.size() < 2) return {};
  std::vector<std::string> names;
  for (const std::string& cell : header)
    names.push_back(lowercase(trim(cell)));
  if (names[0] == "frame") return "weights_curve";
  if (names[0] == "camera" && names[1] == "image") return "dark_series";
  if (names[0].rfind("wavelength", 0) == 0) {
    bool r = false, g = false, b = false;
    for (std::size_t i = 1; i < names.size(); ++i) {
      r |= names[i] == "r";
      g |= names[i] == "g";
      b |= names[i] == "b";
    }
    return r && g && b ? "camera_curves" : "spectra";
  }
  return {};
}

std::string kind_of_format(std::string_view format) {
  static const std::pair<std::string_view, std::string_view> formats[] = {
      {"perfuse camera ", "camera_calibration"},
      {"perfuse chart samples ", "chart_samples"},
      {"perfuse skin parameters ", "skin_parameters"},
      {"perfuse.rig", "rig"},
      {"perfuse.session", "session"},
      {"perfuse.capture.session", "take"},
  };
  for (const auto& [prefix, name] : formats)
    if (format.substr(0, prefix.size()) == prefix && (prefix.back() == ' ' || format.size() == prefix.size()))
      return std::string(name);
  return {};
}

void check_file_kind(std::string_view path, std::string_view found, const std::vector<std::string>& wanted,
                     std::string_view consumer) {
  if (found.empty()) return;
  for (const std::string& name : wanted)
    if (name == found) return;
  const FileKind* is = find_file_kind(found);
  std::string needs;
  for (std::size_t i = 0; i < wanted.size(); ++i) {
    const FileKind* kind = find_file_kind(wanted[i]);
    if (!kind) throw Error(ErrorCode::kInternal, fmt::format("check_file_kind: no kind \"{}\"", wanted[i]));
    needs += fmt::format("{}{}{}",
                         i == 0                   ? ""
                         : i + 1 == wanted.size() ? " or "
                                                  : ", ",
                         kind->noun, kind->made_by.empty() ? "" : fmt::format(" from {}", kind->made_by));
  }
  const std::string what =
      is ? fmt::format("{}{}{}", is->noun, is->qualifier.empty() ? "" : " ", is->qualifier)
         : fmt::format("a \"{}\" file", found);
  throw Error(ErrorCode::kInvalidArgument, fmt::format("{} is {}; {} needs {}", path, what, consumer, needs));
}

}  // namespace perfuse
