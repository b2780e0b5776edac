// The colour functions of the C ABI (core/c_api/perfuse.h), through OpenColorIO: in libperfuse only.
// The host runtime leaves them out; a host converts colour with its own OpenColorIO.
#include <string>

#include "c_api_internal.h"
#include "perfuse/color/color_config.h"

using namespace perfuse::c_api;

namespace {

perfuse::color::Config config_of(const char* path) {
  return perfuse::color::Config::load(path ? path : "");
}

}  // namespace

extern "C" {

PerfuseError perfuse_color_transform(PerfuseMap map, const char* from_space, const char* to_space,
                                     const char* config_path) {
  return guarded([&] {
    require(map != nullptr && to_space != nullptr, "map and to_space must not be NULL");
    perfuse::color::transform(map->map, from_space ? from_space : "", to_space, config_of(config_path));
  });
}

const char* perfuse_color_space_names(const char* config_path) {
  const PerfuseError status = guarded([&] {
    std::string joined;
    for (const auto& name : config_of(config_path).color_space_names())
      joined += name + "\n";
    string_result() = std::move(joined);
  });
  return status == PERFUSE_OK ? string_result().c_str() : nullptr;
}

}  // extern "C"
