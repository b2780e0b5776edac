// skin_presets.cpp — named parameter presets and parameter files; the contract is in
// perfuse/spectral/skin_presets.h.
#include "perfuse/spectral/skin_presets.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>
#include <system_error>

#include "perfuse/base/error.h"
#include "perfuse/base/input_limits.h"

namespace perfuse::spectral {

namespace {

// The "default" preset: fitted with the Kubelka–Munk model to the 50 NIST skin spectra of
// ../shared/data/skin (Cooksey, Tsai & Allen, J. Res. NIST 122:26, 2017; odd-numbered subjects),
// 450–680 nm at 5 nm, gain removed, surface reflection at n = 1.4 added, by
//   perfuse skin fit ../shared/data/skin/real_skin_reflectance_nist_odd_subjects_380-800nm.csv --model km
//     --params thesis --free epidermis_thickness,oxygen_saturation --out fit.json
// which gave epidermis_thickness_mm = 0.053987, oxygen_saturation = 0.47825 (the other parameters stay
// the thesis'; fitting more of them lowers the residual little and drives melanin or haemoglobin out of
// physiological ranges, docs/skin_fit.md). Values rounded to three significant figures.
constexpr double kDefaultEpidermisThickness_mm = 0.0540;
constexpr double kDefaultKmScatteringFactor = 0.375;
constexpr double kDefaultDermisScatteringScale = 0.5;
constexpr double kDefaultEumelaninShare = 0.7;
constexpr double kDefaultOxygenSaturation = 0.478;

constexpr const char* kDefaultProvenance =
    "fitted (Kubelka-Munk, 450-680 nm, gain removed, surface reflection at n = 1.4) to the 50 NIST skin "
    "spectra of Cooksey, Tsai & Allen, J. Res. NIST 122:26 (2017); docs/skin_fit.md";

struct Key {
  const char* name;
  double SkinParameters::*member;
};
const Key kKeys[] = {{"melanin_fraction", &SkinParameters::melanin_fraction},
                     {"eumelanin_share", &SkinParameters::eumelanin_share},
                     {"blood_fraction", &SkinParameters::blood_fraction},
                     {"oxygen_saturation", &SkinParameters::oxygen_saturation},
                     {"epidermis_thickness_mm", &SkinParameters::epidermis_thickness_mm},
                     {"refractive_index", &SkinParameters::refractive_index},
                     {"anisotropy", &SkinParameters::anisotropy},
                     {"dermis_scattering_scale", &SkinParameters::dermis_scattering_scale},
                     {"km_scattering_factor", &SkinParameters::km_scattering_factor}};

}  // namespace

SkinParameters skin_preset(std::string_view name) {
  if (name == "thesis") return SkinParameters::thesis();
  if (name == "default") {
    SkinParameters skin;
    skin.epidermis_thickness_mm = kDefaultEpidermisThickness_mm;
    skin.km_scattering_factor = kDefaultKmScatteringFactor;
    skin.dermis_scattering_scale = kDefaultDermisScatteringScale;
    skin.eumelanin_share = kDefaultEumelaninShare;
    skin.oxygen_saturation = kDefaultOxygenSaturation;
    return skin;
  }
  throw Error(ErrorCode::kInvalidArgument,
              fmt::format("unknown skin parameter preset \"{}\" (expected thesis or default)", name));
}

std::string skin_preset_provenance(std::string_view name) {
  if (name == "thesis") return "the thesis' values as docs/science.md §1 states them";
  if (name == "default") return kDefaultProvenance;
  return skin_preset(name).to_string();  // throws for unknown names
}

SkinParameters read_skin_parameters(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw Error(
        ErrorCode::kFileNotFound,
        fmt::format("{}: no such parameter file (expected thesis, default or a JSON file)", path.string()));
  }
  check_json_file_size(path);
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  if (!file) throw Error(ErrorCode::kFileRead, fmt::format("{}: cannot be read", path.string()));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& error) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: not JSON: {}", path.string(), error.what()));
  }
  if (json.is_object() && json.contains("parameters")) json = json["parameters"];
  if (!json.is_object()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: expected a JSON object of skin parameters", path.string()));
  }
  SkinParameters skin = SkinParameters::thesis();
  for (const auto& [name, value] : json.items()) {
    if (name == "source" || name == "format") continue;
    const Key* key = nullptr;
    for (const Key& k : kKeys)
      if (name == k.name) key = &k;
    if (!key) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: unknown skin parameter \"{}\" (expected {})", path.string(), name,
                              "eumelanin_share, oxygen_saturation, epidermis_thickness_mm, refractive_index, "
                              "anisotropy, dermis_scattering_scale, km_scattering_factor, melanin_fraction, "
                              "blood_fraction"));
    }
    if (!value.is_number()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: \"{}\" must be a number, got {}", path.string(), name, value.dump()));
    }
    skin.*(key->member) = value.get<double>();
  }
  try {
    skin.validate();
  } catch (const Error& error) {
    throw Error(ErrorCode::kInvalidArgument, fmt::format("{}: {}", path.string(), error.what()));
  }
  return skin;
}

SkinParameters skin_parameters_from(std::string_view params, std::string_view parameter) {
  if (params.empty()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("{}: expected thesis, default or a parameter file, got nothing", parameter));
  }
  if (params == "thesis" || params == "default") return skin_preset(params);
  return read_skin_parameters(std::filesystem::path(std::string(params)));
}

std::string skin_parameters_json(const SkinParameters& skin, const std::string& source) {
  nlohmann::ordered_json json;
  json["format"] = "perfuse skin parameters 1";
  if (!source.empty()) json["source"] = source;
  for (const Key& key : kKeys) {
    if (key.member == &SkinParameters::melanin_fraction || key.member == &SkinParameters::blood_fraction)
      continue;
    json[key.name] = skin.*(key.member);
  }
  return json.dump(2) + "\n";
}

}  // namespace perfuse::spectral
