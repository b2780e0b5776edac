// Internal to core/src/blend and core/src/rig: the thread contract of perfuse/image/map_algo.h.
#pragma once

#include "perfuse/base/parallel.h"

namespace perfuse::blend::detail {

// The core's thread contract (perfuse/base/parallel.h), under the name this module's code uses.
using perfuse::parallel_chunks;

}  // namespace perfuse::blend::detail
