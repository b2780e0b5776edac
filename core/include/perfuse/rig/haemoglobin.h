// perfuse/rig/haemoglobin.h — the rig's haemoglobin for given weights (Eq 4.15 = Eq 5.2; rig.h).
//
// The weighted bias and scale are combined at the stored low resolution first (the blend is linear), then
// upsampled bilinearly (perfuse::image::resample_bilinear's pixel-centre rule, bit for bit) and applied
// to H0, one output row at a time, threaded over rows (oneTBB). Follows perfuse/image/map_algo.h.
#pragma once

#include "perfuse/image/map.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/rig.h"

namespace perfuse::rig {

// dst: W × H × 1 ("haemoglobin"), allocated when empty. weights: normalised (blend_weights,
// wheel_weights), and weights.states the states' intensities (0 … 1): the result is then multiplied by
// max(0, up(1 + Σ w_s (G_s − 1))) (rig.h "States"; F combined at the stored resolution, upsampled by the
// same rule). Throws Error(kInvalidArgument) naming an expression or state the rig does not have (and
// listing those it has; "did you mean" for a slip), weights that are not finite, or an intensity
// outside 0 … 1. A negative neutral weight (additive blending past Σ wi = 1, rig.h "Blending") clamps
// the result at 0 before the states' factor.
void haemoglobin(image::Map& dst, const Rig& rig, const Weights& weights, image::Roi roi = {},
                 int nthreads = 0);
image::Map haemoglobin(const Rig& rig, const Weights& weights, int nthreads = 0);

// Transfers the rig to another neutral (another subject's, or a painted map), W × H × 1: H0 and bias0
// come from the new neutral, each expression's bias keeps its change relative to the old neutral
// (biasi += bias0_new − bias0_old), scales are kept. Throws Error(kInvalidArgument) for a size mismatch.
Rig transferred_rig(const Rig& rig, const image::Map& new_neutral_haemoglobin, int nthreads = 0);

}  // namespace perfuse::rig
