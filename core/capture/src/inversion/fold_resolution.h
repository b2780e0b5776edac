// fold_resolution.h — choosing each fold pixel's solution after invert_photo's per-pixel pass (internal
// to the inversion component; the contract is InversionOptions::resolve_folds and ::shading in
// perfuse/capture/skin_inversion.h, the method docs/inversion.md "Folds").
#pragma once

#include <array>

#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

// Rewrites the fold pixels of `out` (flag kFlagFold) in place: melanin, haemoglobin, shading, confidence
// and flags (kFlagFoldByShading / kFlagFoldByContinuity), and the fold counts. `channel`: the photo's R, G,
// B planes.
void resolve_folds(InversionMaps& out, const image::Map& photo, const std::array<int, 3>& channel,
                   const SkinInverse& inverse, const InversionOptions& options);

}  // namespace perfuse::capture
