// Compiled against the image module's include path only (tests/architecture/CMakeLists.txt): image sits
// below rig, so this include must fail. The test layers_upward_include passes when the compiler says so.
#include "perfuse/rig/rig.h"

int perfuse_layer_probe_upward() {
  return 0;
}
