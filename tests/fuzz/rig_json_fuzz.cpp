// rig.json (perfuse::rig::parse_rig_json, core/src/rig/rig_folder.cpp): the same checks as
// tests/core/rig/rig_json_fuzz.cpp, the normal build's copy of this target.
#include "../core/rig/rig_json_fuzz.cpp"
