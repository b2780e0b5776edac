// Compiled against the rig module's include path only: rig sits on blend, image and base, so these
// includes must compile (the control for layers_upward_include: the probe's set-up itself works).
#include "perfuse/base/error.h"
#include "perfuse/blend/gaussian_match.h"
#include "perfuse/image/map.h"
#include "perfuse/rig/rig.h"

int perfuse_layer_probe_downward() {
  return 0;
}
