// perfuse/spectral/albedo.h — forward albedo for lookdev: melanin and haemoglobin → diffuse albedo in a
// render working space (docs/science.md §3 run forwards; DESIGN "(M, H) → albedo via LUT").
//
// Each cell's reflectance × D65 → CIE XYZ through the 2° observer (tristimulus.h), scaled per X, Y, Z so
// that a perfect white reflector lands exactly on the D65 white of "CIE XYZ D65" (the grid's truncation
// to 400–700 nm otherwise tints white slightly), then OpenColorIO to the working space: a white
// reflector gives (1, 1, 1) in any D65-white space (and ACES-white-adapted in ACES spaces).
#pragma once

#include <string_view>

#include "perfuse/color/color_config.h"
#include "perfuse/image/map.h"
#include "perfuse/spectral/skin_lut.h"

namespace perfuse::spectral {

// The albedo LUT texture: melanin-count × haemoglobin-count, channels R, G, B in `working_space`, metadata
// as skin_lut() plus the axes, so hosts sample it with (melanin, haemoglobin) as coordinates.
image::Map albedo_lut(const SkinReflectanceTable& table, std::string_view working_space,
                      const color::Config& config);

// Per texel: bilinear lookup of the albedo LUT at (melanin, haemoglobin) (positions along the table's
// axes, clamped to their ranges). `melanin` and `haemoglobin` are one-channel maps of one size; NaN or
// values outside [0, 1] throw Error(kInvalidArgument) naming the map and the texel.
image::Map albedo(const image::Map& melanin, const image::Map& haemoglobin, const image::Map& lut,
                  const LutAxis& melanin_axis, const LutAxis& haemoglobin_axis, int nthreads = 0);

}  // namespace perfuse::spectral
