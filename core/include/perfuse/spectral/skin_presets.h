// perfuse/spectral/skin_presets.h — named sets of the skin model's structural parameters (docs/science.md
// §1.3) and the parameter file a studio writes for its own fit.
//
// Presets: "thesis" (the thesis' values as docs/science.md §1 states them: SkinParameters::thesis()) and
// "default" (the values fitted to the 50 measured NIST skin spectra of ../shared/data/skin with the
// Kubelka–Munk model, docs/skin_fit.md; compiled in, with that provenance).
//
// Parameter file: a JSON object whose keys are SkinParameters' names (SkinParameters::to_string()):
//   {"epidermis_thickness_mm": 0.1, "km_scattering_factor": 0.375, ...}
// or an object with such a "parameters" member (the output of `perfuse skin fit` is one). Keys left out
// keep the thesis' value; unknown keys and values out of range throw Error(kInvalidArgument) naming the
// file and the key. The chromophore fractions (melanin_fraction, blood_fraction) are accepted and kept.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "perfuse/spectral/skin_parameters.h"

namespace perfuse::spectral {

// The --params of the verbs that use the skin model (skin spectrum, skin fit, lut build, albedo) when it
// is not given: the fitted preset, since it meets issue 12's targets on real skin (docs/skin_fit.md).
inline constexpr const char* kVerbDefaultSkinParameters = "default";

// "thesis" or "default"; throws Error(kInvalidArgument) listing the names otherwise.
SkinParameters skin_preset(std::string_view name);
// Where a preset's values come from, one line.
std::string skin_preset_provenance(std::string_view name);

// `params` is "thesis", "default" or the path of a parameter file (`parameter` names the option in
// errors, e.g. "--params"). Validates the result.
SkinParameters skin_parameters_from(std::string_view params, std::string_view parameter = "--params");
// Reads a parameter file (see above). Throws Error(kFileNotFound / kFileRead / kInvalidArgument).
SkinParameters read_skin_parameters(const std::filesystem::path& path);
// The JSON text of a parameter file holding every structural parameter of `skin` (chromophore
// fractions left out) and, when not empty, a "source" line saying where the values came from.
std::string skin_parameters_json(const SkinParameters& skin, const std::string& source = "");

}  // namespace perfuse::spectral
