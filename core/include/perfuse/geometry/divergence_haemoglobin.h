// perfuse/geometry/divergence_haemoglobin.h — the geometric model at run time (docs/science.md §6):
// H = H_neutral + β · div(mesh relative to the neutral).
#pragma once

#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::geometry {

// Per texel. Inputs: neutral (W × H, one channel: H_neutral), beta (W × H, one channel), divergence
// (W × H, one channel, e.g. baked from the per-vertex divergence of the frame against the neutral mesh).
// Output: W × H channel "haemoglobin", the neutral's tags; where β or the divergence is not finite the
// neutral value is kept (no deformation information there). Throws Error(kInvalidArgument) for sizes
// that disagree, naming them.
image::Map divergence_haemoglobin(const image::Map& neutral, const image::Map& beta,
                                  const image::Map& divergence, int nthreads = 0);

// Per vertex (for host attributes). Inputs: neutral, beta, divergence  #V values each. Output: #V.
std::vector<double> divergence_haemoglobin(const std::vector<double>& neutral,
                                           const std::vector<double>& beta,
                                           const std::vector<double>& divergence);

}  // namespace perfuse::geometry
