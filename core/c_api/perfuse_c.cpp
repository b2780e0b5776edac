// The C ABI over the core (core/c_api/perfuse.h). Every entry point catches everything: no exception
// crosses it. This file is in both libperfuse and the host runtime (libperfuse_runtime); the colour
// functions, which need OpenColorIO, are in perfuse_c_color.cpp, in libperfuse only.
#include "perfuse.h"

#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "c_api_internal.h"
#include "perfuse/base/threads.h"
#include "perfuse/base/version.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/divergence_haemoglobin.h"
#include "perfuse/geometry/texel_divergence.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/rig/wheel_weights.h"

namespace perfuse::c_api {

using perfuse::Error;
using perfuse::ErrorCode;

static_assert(int(ErrorCode::kInvalidArgument) == PERFUSE_ERROR_INVALID_ARGUMENT &&
                  int(ErrorCode::kFileNotFound) == PERFUSE_ERROR_FILE_NOT_FOUND &&
                  int(ErrorCode::kFileRead) == PERFUSE_ERROR_FILE_READ &&
                  int(ErrorCode::kFileWrite) == PERFUSE_ERROR_FILE_WRITE &&
                  int(ErrorCode::kChannelNotFound) == PERFUSE_ERROR_CHANNEL_NOT_FOUND &&
                  int(ErrorCode::kColorSpace) == PERFUSE_ERROR_COLOR_SPACE &&
                  int(ErrorCode::kOutOfMemory) == PERFUSE_ERROR_OUT_OF_MEMORY &&
                  int(ErrorCode::kInternal) == PERFUSE_ERROR_INTERNAL,
              "perfuse::ErrorCode and PerfuseError must agree");

namespace {

thread_local PerfuseError t_last_error = PERFUSE_OK;
thread_local std::string t_last_message;
thread_local std::string t_string_result;

std::mutex g_callback_mutex;
PerfuseErrorCallback g_callback = nullptr;
void* g_callback_user_data = nullptr;

}  // namespace

PerfuseError set_error(PerfuseError code, const std::string& message) {
  t_last_error = code;
  t_last_message = message;
  PerfuseErrorCallback callback;
  void* user_data;
  {
    std::lock_guard<std::mutex> lock(g_callback_mutex);
    callback = g_callback;
    user_data = g_callback_user_data;
  }
  if (callback) callback(user_data, code, t_last_message.c_str());
  return code;
}

void clear_error() {
  t_last_error = PERFUSE_OK;
  t_last_message.clear();
}

std::string& string_result() {
  return t_string_result;
}

}  // namespace perfuse::c_api

using namespace perfuse::c_api;
using perfuse::Error;
using perfuse::ErrorCode;

namespace {

std::vector<std::string> names_of(const char* const* names, int count, const char* parameter) {
  std::vector<std::string> result;
  for (int i = 0; i < count; ++i) {
    if (!names[i]) throw Error(ErrorCode::kInvalidArgument, std::string(parameter) + " holds a NULL name");
    result.emplace_back(names[i]);
  }
  return result;
}

std::vector<std::string> default_channel_names(int channels) {
  if (channels == 1) return {"Y"};
  if (channels >= 2 && channels <= 4) {
    std::vector<std::string> rgba = {"R", "G", "B", "A"};
    if (channels == 2) return {"R", "G"};
    rgba.resize(channels);
    return rgba;
  }
  std::vector<std::string> names;
  for (int c = 0; c < channels; ++c)
    names.push_back("C" + std::to_string(c));
  return names;
}

}  // namespace

extern "C" {

const char* perfuse_version_string(void) {
  return perfuse::version_string();
}

void perfuse_version(int* major, int* minor, int* patch) {
  if (major) *major = perfuse::version_major();
  if (minor) *minor = perfuse::version_minor();
  if (patch) *patch = perfuse::version_patch();
}

PerfuseError perfuse_last_error(void) {
  return t_last_error;
}
const char* perfuse_last_error_message(void) {
  return t_last_message.c_str();
}

const char* perfuse_error_name(PerfuseError code) {
  if (code == PERFUSE_OK) return "ok";
  return perfuse::error_code_name(static_cast<ErrorCode>(code));
}

void perfuse_set_error_callback(PerfuseErrorCallback callback, void* user_data) {
  std::lock_guard<std::mutex> lock(g_callback_mutex);
  g_callback = callback;
  g_callback_user_data = user_data;
}

PerfuseError perfuse_set_threads(int nthreads) {
  return guarded([&] { perfuse::set_default_threads(nthreads); });
}

PerfuseError perfuse_map_create(int width, int height, int channels, const char* const* channel_names,
                                PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(channels > 0, "channels must be positive");
    std::vector<std::string> names =
        channel_names ? names_of(channel_names, channels, "channel_names") : default_channel_names(channels);
    *out_map = new_handle(perfuse::image::Map(width, height, std::move(names)));
  });
}

void perfuse_map_retain(PerfuseMap map) {
  if (map) map->references.fetch_add(1);
}

void perfuse_map_release(PerfuseMap map) {
  if (map && map->references.fetch_sub(1) == 1) delete map;
}

int perfuse_map_width(PerfuseMap map) {
  return map ? map->map.width() : 0;
}
int perfuse_map_height(PerfuseMap map) {
  return map ? map->map.height() : 0;
}
int perfuse_map_channels(PerfuseMap map) {
  return map ? map->map.channels() : 0;
}

const char* perfuse_map_channel_name(PerfuseMap map, int channel) {
  if (!map || channel < 0 || channel >= map->map.channels()) return nullptr;
  return map->map.channel_names()[channel].c_str();
}

PerfuseError perfuse_map_set_channel_name(PerfuseMap map, int channel, const char* name) {
  return guarded([&] {
    require(map != nullptr && name != nullptr, "map and name must not be NULL");
    map->map.set_channel_name(channel, name);
  });
}

const char* perfuse_map_color_space(PerfuseMap map) {
  return map ? map->map.color_space().c_str() : nullptr;
}

PerfuseError perfuse_map_set_color_space(PerfuseMap map, const char* color_space) {
  return guarded([&] {
    require(map != nullptr && color_space != nullptr, "map and color_space must not be NULL");
    map->map.set_color_space(color_space);
  });
}

const char* perfuse_map_unit(PerfuseMap map) {
  return map ? map->map.unit().c_str() : nullptr;
}

PerfuseError perfuse_map_set_unit(PerfuseMap map, const char* unit) {
  return guarded([&] {
    require(map != nullptr && unit != nullptr, "map and unit must not be NULL");
    map->map.set_unit(unit);
  });
}

float* perfuse_map_data(PerfuseMap map) {
  return map ? map->map.data() : nullptr;
}

PerfuseError perfuse_map_load(const char* path, const char* const* channels, int channel_count,
                              PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(path != nullptr, "path is NULL");
    perfuse::image::ReadOptions options;
    if (channels) {
      require(channel_count >= 1, "channel_count must be at least 1 when channels is not NULL");
      options.channels = names_of(channels, channel_count, "channels");
    }
    *out_map = new_handle(perfuse::image::read_map(path, options));
  });
}

PerfuseError perfuse_map_load_quantity(const char* path, const char* quantity, PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(path != nullptr && quantity != nullptr, "path and quantity must not be NULL");
    *out_map = new_handle(perfuse::image::read_quantity(path, quantity));
  });
}

PerfuseError perfuse_map_save(PerfuseMap map, const char* path, PerfusePixelType pixel_type) {
  return guarded([&] {
    require(path != nullptr, "path is NULL");
    perfuse::image::WriteOptions options;
    switch (pixel_type) {
      case PERFUSE_PIXEL_DEFAULT:
        break;
      case PERFUSE_PIXEL_FLOAT:
        options.pixel_type = perfuse::image::PixelType::kFloat;
        break;
      case PERFUSE_PIXEL_HALF:
        options.pixel_type = perfuse::image::PixelType::kHalf;
        break;
      case PERFUSE_PIXEL_UINT16:
        options.pixel_type = perfuse::image::PixelType::kUInt16;
        break;
      case PERFUSE_PIXEL_UINT8:
        options.pixel_type = perfuse::image::PixelType::kUInt8;
        break;
      default:
        throw Error(ErrorCode::kInvalidArgument, "pixel_type is not a PerfusePixelType");
    }
    perfuse::image::write_map(map_of(map), path, options);
  });
}

// ---- the appearance rig ----

PerfuseError perfuse_rig_load(const char* folder, PerfuseRig* out_rig) {
  return guarded([&] {
    require(out_rig != nullptr, "out_rig is NULL");
    *out_rig = nullptr;
    require(folder != nullptr, "folder is NULL");
    auto handle = std::make_unique<PerfuseRigHandle>();
    handle->rig = perfuse::rig::read_rig(folder);
    handle->graph = perfuse::rig::rig_graph(handle->rig);
    handle->json = perfuse::rig::rig_json(handle->rig);
    *out_rig = handle.release();
  });
}

void perfuse_rig_retain(PerfuseRig rig) {
  if (rig) rig->references.fetch_add(1);
}

void perfuse_rig_release(PerfuseRig rig) {
  if (rig && rig->references.fetch_sub(1) == 1) delete rig;
}

int perfuse_rig_width(PerfuseRig rig) {
  return rig ? rig->rig.width : 0;
}
int perfuse_rig_height(PerfuseRig rig) {
  return rig ? rig->rig.height : 0;
}
int perfuse_rig_expression_count(PerfuseRig rig) {
  return rig ? static_cast<int>(rig->rig.expressions.size()) : 0;
}

const char* perfuse_rig_expression_name(PerfuseRig rig, int index) {
  if (!rig || index < 0 || index >= perfuse_rig_expression_count(rig)) return nullptr;
  return rig->rig.expressions[index].name.c_str();
}

int perfuse_rig_state_count(PerfuseRig rig) {
  return rig ? static_cast<int>(rig->rig.states.size()) : 0;
}

const char* perfuse_rig_state_name(PerfuseRig rig, int index) {
  if (!rig || index < 0 || index >= perfuse_rig_state_count(rig)) return nullptr;
  return rig->rig.states[index].name.c_str();
}

const char* perfuse_rig_json(PerfuseRig rig) {
  return rig ? rig->json.c_str() : nullptr;
}

PerfuseError perfuse_rig_evaluate_states(PerfuseRig rig, const char* const* names, const double* weights,
                                         int count, const char* const* state_names,
                                         const double* state_intensities, int state_count, int clamp_negative,
                                         PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(rig != nullptr, "rig handle is NULL");
    require(count >= 0, "count must not be negative");
    require(count == 0 || (names != nullptr && weights != nullptr), "names and weights must not be NULL");
    require(state_count >= 0, "state_count must not be negative");
    require(state_count == 0 || (state_names != nullptr && state_intensities != nullptr),
            "state_names and state_intensities must not be NULL");
    std::map<std::string, double> blend_shape_weights;
    const std::vector<std::string> expression_names = names_of(names, count, "names");
    for (int i = 0; i < count; ++i)
      blend_shape_weights[expression_names[i]] = weights[i];
    perfuse::rig::Weights normalised =
        perfuse::rig::blend_weights(blend_shape_weights, clamp_negative != 0, rig->rig.blending);
    const std::vector<std::string> states = names_of(state_names, state_count, "state_names");
    for (int i = 0; i < state_count; ++i)
      normalised.states[states[i]] = state_intensities[i];
    *out_map = new_handle(perfuse::rig::haemoglobin(rig->rig, normalised));
  });
}

PerfuseError perfuse_rig_evaluate(PerfuseRig rig, const char* const* names, const double* weights, int count,
                                  int clamp_negative, PerfuseMap* out_map) {
  return perfuse_rig_evaluate_states(rig, names, weights, count, nullptr, nullptr, 0, clamp_negative,
                                     out_map);
}

PerfuseError perfuse_rig_evaluate_output(PerfuseRig rig, const char* output, const char* const* names,
                                         const double* weights, int count, PerfuseMap divergence,
                                         PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(rig != nullptr, "rig handle is NULL");
    require(output != nullptr, "output is NULL");
    require(count >= 0, "count must not be negative");
    require(count == 0 || (names != nullptr && weights != nullptr), "names and weights must not be NULL");
    const std::vector<std::string> expression_names = names_of(names, count, "names");
    std::map<std::string, double> raw;
    for (int i = 0; i < count; ++i) {
      if (rig->rig.find_expression(expression_names[i]) < 0 && rig->rig.find_state(expression_names[i]) < 0) {
        throw Error(ErrorCode::kInvalidArgument,
                    "the rig has no expression or state \"" + expression_names[i] + "\"");
      }
      raw[expression_names[i]] = weights[i];
    }
    std::map<std::string, perfuse::image::Map> attributes;
    if (divergence != nullptr) attributes[perfuse::rig::kDivergenceAttribute] = divergence->map;
    *out_map = new_handle(perfuse::rig::interpret_graph(rig->graph, rig->rig, raw, output, attributes));
  });
}

PerfuseError perfuse_rig_map(PerfuseRig rig, const char* name, PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(rig != nullptr && name != nullptr, "rig and name must not be NULL");
    const perfuse::rig::Rig& r = rig->rig;
    const std::string which = name;
    const perfuse::image::Map* map = which == "neutral_haemoglobin" ? &r.neutral_haemoglobin
                                     : which == "neutral_melanin"   ? &r.neutral_melanin
                                     : which == "h0"                ? &r.h0
                                     : which == "beta"              ? (r.beta ? &*r.beta : nullptr)
                                     : which == "albedo_lut" ? (r.albedo_lut ? &r.albedo_lut->lut : nullptr)
                                                             : nullptr;
    if (map == nullptr) {
      const bool known = which == "beta" || which == "albedo_lut";
      throw Error(ErrorCode::kInvalidArgument,
                  known ? "the rig has no " + which + " map (rig build --" +
                              (which == "beta" ? std::string("beta") : std::string("albedo-lut")) + ")"
                        : "no rig map \"" + which +
                              "\" (expected neutral_haemoglobin, neutral_melanin, h0, beta or albedo_lut)");
    }
    *out_map = new_handle(perfuse::image::Map(*map));
  });
}

PerfuseError perfuse_rig_wheel_weights(PerfuseRig rig, double x, double y, double* out_neutral,
                                       double* out_weights) {
  return guarded([&] {
    require(rig != nullptr && out_neutral != nullptr, "rig and out_neutral must not be NULL");
    const auto& expressions = rig->rig.expressions;
    require(expressions.empty() || out_weights != nullptr, "out_weights must not be NULL");
    std::vector<perfuse::rig::WheelSpoke> wheel;
    for (const auto& expression : expressions) {
      if (expression.wheel_angle_degrees) wheel.push_back({expression.name, *expression.wheel_angle_degrees});
    }
    const perfuse::rig::Weights weights = perfuse::rig::wheel_weights(wheel, x, y);
    *out_neutral = weights.neutral;
    for (std::size_t i = 0; i < expressions.size(); ++i) {
      const auto it = weights.expressions.find(expressions[i].name);
      out_weights[i] = it == weights.expressions.end() ? 0.0 : it->second;
    }
  });
}

// ---- surface divergence ----

PerfuseError perfuse_divergence_create(const float* rest_xyz, int vertex_count, const int* face_sizes,
                                       int face_count, const int* face_vertices,
                                       PerfuseDivergence* out_divergence) {
  return guarded([&] {
    require(out_divergence != nullptr, "out_divergence is NULL");
    *out_divergence = nullptr;
    require(vertex_count > 0 && face_count > 0, "vertex_count and face_count must be positive");
    require(rest_xyz != nullptr && face_sizes != nullptr && face_vertices != nullptr,
            "rest_xyz, face_sizes and face_vertices must not be NULL");
    perfuse::geometry::Mesh rest;
    rest.positions.resize(vertex_count);
    for (int v = 0; v < vertex_count; ++v) {
      rest.positions[v] = {rest_xyz[3 * v], rest_xyz[3 * v + 1], rest_xyz[3 * v + 2]};
    }
    for (int f = 0; f < face_count; ++f) {
      require(face_sizes[f] >= 3, "every face needs at least 3 corners");
      rest.face_offsets.push_back(rest.face_offsets.back() + face_sizes[f]);
    }
    rest.face_vertices.assign(face_vertices, face_vertices + rest.face_offsets.back());
    perfuse::geometry::check_mesh(rest, "rest mesh");
    perfuse::geometry::DivergenceOperator divergence(rest);
    *out_divergence = new PerfuseDivergenceHandle{std::move(rest), std::move(divergence), {}, {}};
  });
}

void perfuse_divergence_release(PerfuseDivergence divergence) {
  delete divergence;
}

PerfuseError perfuse_divergence_per_vertex(PerfuseDivergence divergence, const float* xyz, int vertex_count,
                                           float* out_per_vertex) {
  return guarded([&] {
    require(divergence != nullptr && xyz != nullptr && out_per_vertex != nullptr,
            "divergence, xyz and out_per_vertex must not be NULL");
    divergence->divergence.apply(xyz, vertex_count, divergence->frame, true);
    const auto& values = divergence->frame.vertex;
    for (std::size_t v = 0; v < values.size(); ++v)
      out_per_vertex[v] = static_cast<float>(values[v]);
  });
}

PerfuseError perfuse_divergence_set_uv_layout(PerfuseDivergence divergence, const float* uvs, int uv_count,
                                              const int* corner_uvs, int corner_count, int width, int height,
                                              int padding) {
  return guarded([&] {
    require(divergence != nullptr && uvs != nullptr && corner_uvs != nullptr,
            "divergence, uvs and corner_uvs must not be NULL");
    require(uv_count > 0, "uv_count must be positive");
    require(width > 0 && height > 0 && width <= 16384 && height <= 16384,
            "width and height must be in 1..16384 texels");
    require(padding >= 0, "padding must be >= 0 texels");
    perfuse::geometry::Mesh& rest = divergence->rest;
    if (corner_count != rest.corner_count()) {
      throw Error(ErrorCode::kInvalidArgument,
                  "corner_uvs holds " + std::to_string(corner_count) + " UV indices, the rest mesh has " +
                      std::to_string(rest.corner_count()) + " face corners (one index per corner, -1: none)");
    }
    rest.uvs.resize(uv_count);
    for (int i = 0; i < uv_count; ++i)
      rest.uvs[i] = {uvs[2 * i], uvs[2 * i + 1]};
    rest.face_uvs.assign(corner_uvs, corner_uvs + corner_count);
    perfuse::geometry::check_mesh(rest, "rest mesh");
    divergence->raster = perfuse::geometry::rasterize_uv(rest, width, height, {padding});
  });
}

PerfuseError perfuse_divergence_per_texel(PerfuseDivergence divergence, const float* xyz, int vertex_count,
                                          PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    require(divergence != nullptr && xyz != nullptr, "divergence and xyz must not be NULL");
    if (!divergence->raster) {
      throw Error(ErrorCode::kInvalidArgument,
                  "the divergence has no UV layout: call perfuse_divergence_set_uv_layout first");
    }
    divergence->divergence.apply(xyz, vertex_count, divergence->frame, true);
    *out_map = new_handle(perfuse::geometry::texel_divergence(*divergence->raster, divergence->frame.vertex));
  });
}

PerfuseError perfuse_geometric_haemoglobin(PerfuseMap neutral, PerfuseMap beta, PerfuseMap divergence,
                                           PerfuseMap* out_map) {
  return guarded([&] {
    require(out_map != nullptr, "out_map is NULL");
    *out_map = nullptr;
    *out_map = new_handle(
        perfuse::geometry::divergence_haemoglobin(map_of(neutral), map_of(beta), map_of(divergence)));
  });
}

}  // extern "C"
