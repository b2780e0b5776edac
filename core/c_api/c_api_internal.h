// Internal to core/c_api: the handles and the error plumbing that the C ABI's translation units share
// (perfuse_c.cpp and perfuse_c_sequence.cpp, in libperfuse and the host runtime; perfuse_c_color.cpp, in
// libperfuse only).
#pragma once

#include <atomic>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "perfuse.h"
#include "perfuse/base/error.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/surface_divergence.h"
#include "perfuse/image/map.h"
#include "perfuse/rig/rig.h"
#include "perfuse/rig/rig_graph.h"

struct PerfuseMapHandle {
  perfuse::image::Map map;
  std::atomic<int> references{1};
};

struct PerfuseRigHandle {
  perfuse::rig::Rig rig;
  perfuse::rig::RigGraph graph;  // derived once at load, for perfuse_rig_evaluate_output
  std::string json;
  std::atomic<int> references{1};
};

struct PerfuseDivergenceHandle {
  perfuse::geometry::Mesh rest;  // with its UVs once perfuse_divergence_set_uv_layout gave them
  perfuse::geometry::DivergenceOperator divergence;
  perfuse::geometry::DivergenceFrame frame;           // reused from call to call
  std::optional<perfuse::geometry::UvRaster> raster;  // the UV layout, for per-texel bakes
};

namespace perfuse::c_api {

// Records a failure as this thread's last error, calls the error callback, returns `code`.
PerfuseError set_error(PerfuseError code, const std::string& message);
// Clears this thread's last error (a call that succeeded).
void clear_error();
// A per-thread buffer for returned strings that no handle owns (valid until the next call).
std::string& string_result();

// Runs `body`, turning every exception into an error code and a last-error message.
template <class Body>
PerfuseError guarded(const Body& body) noexcept {
  try {
    body();
    clear_error();
    return PERFUSE_OK;
  } catch (const Error& error) {
    return set_error(static_cast<PerfuseError>(error.code()), error.what());
  } catch (const std::bad_alloc&) {
    return set_error(PERFUSE_ERROR_OUT_OF_MEMORY, "out of memory");
  } catch (const std::exception& error) {
    return set_error(PERFUSE_ERROR_INTERNAL, std::string("internal error: ") + error.what());
  } catch (...) {
    return set_error(PERFUSE_ERROR_INTERNAL, "internal error: unknown exception");
  }
}

inline void require(bool condition, const char* message) {
  if (!condition) throw Error(ErrorCode::kInvalidArgument, message);
}

inline const perfuse::image::Map& map_of(PerfuseMap map) {
  require(map != nullptr, "map handle is NULL");
  return map->map;
}

inline PerfuseMap new_handle(perfuse::image::Map&& map) {
  auto* handle = new PerfuseMapHandle;
  handle->map = std::move(map);
  return handle;
}

}  // namespace perfuse::c_api
