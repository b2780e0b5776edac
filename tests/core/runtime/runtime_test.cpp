// The host runtime (libperfuse_runtime.so) against the core it is built from: the same sources compiled
// with other threads (std::thread) and another OpenEXR reader and writer (tinyexr), so every answer must
// equal the core's bit for bit, and its files must read the same through OpenImageIO, both ways. The
// runtime is opened with dlopen, the way a host's Python opens it (ctypes), beside perfuse_core's own
// OpenImageIO and oneTBB in this process: the symbol-clash case in small.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "../scratch_folder.h"
#include "perfuse.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/sequence.h"
#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/divergence_haemoglobin.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/surface_divergence.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/rig/rig_graph.h"
#include "perfuse/rig/wheel_weights.h"

namespace fs = std::filesystem;
using perfuse::image::Map;
using perfuse::image::PixelType;

namespace {

// The runtime's entry points, resolved by name from the dlopen'ed library.
class Runtime {
 public:
  Runtime() {
    handle_ = dlopen(PERFUSE_RUNTIME_LIBRARY, RTLD_NOW | RTLD_LOCAL);
    if (!handle_) ADD_FAILURE() << "dlopen " << PERFUSE_RUNTIME_LIBRARY << ": " << dlerror();
  }
  ~Runtime() {
    if (handle_) dlclose(handle_);
  }
  bool loaded() const { return handle_ != nullptr; }
  void* symbol(const char* name) const { return handle_ ? dlsym(handle_, name) : nullptr; }
  template <class F>
  F* get(const char* name) const {
    void* address = symbol(name);
    if (!address) ADD_FAILURE() << "the runtime does not export " << name;
    return reinterpret_cast<F*>(address);
  }
  std::string last_error() const {
    return get<decltype(perfuse_last_error_message)>("perfuse_last_error_message")();
  }

 private:
  void* handle_ = nullptr;
};

#define RT(runtime, name) (runtime).get<decltype(name)>(#name)

Map noise(int width, int height, float mean, float spread, unsigned seed, const std::string& channel) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Map map(width, height, {channel});
  for (std::size_t i = 0; i < map.pixel_count(); ++i)
    map.data()[i] = mean + spread * normal(rng);
  return map;
}

fs::path small_rig(const fs::path& folder, bool with_states = false) {
  perfuse::rig::RigBuildOptions options;
  options.radius = 4;
  options.downsample_factor = 3;
  options.angles = {{"joy", 0.0}, {"fear", 120.0}, {"anger", 240.0}};
  const Map neutral = noise(41, 29, 0.05f, 0.005f, 1, "haemoglobin");
  perfuse::rig::Rig rig =
      perfuse::rig::build_rig(neutral, noise(41, 29, 0.12f, 0.01f, 2, "melanin"),
                              {{"joy", noise(41, 29, 0.07f, 0.008f, 3, "haemoglobin"), "j"},
                               {"anger", noise(41, 29, 0.08f, 0.01f, 4, "haemoglobin"), "a"},
                               {"fear", noise(41, 29, 0.04f, 0.004f, 5, "haemoglobin"), "f"}},
                              options);
  if (with_states) {  // two gain maps varying over the texture (rig.h "States")
    rig.states.push_back(
        perfuse::rig::state_from_map(rig, {"exercise", noise(41, 29, 1.5f, 0.1f, 6, "gain"), "e"}));
    rig.states.push_back(
        perfuse::rig::state_from_map(rig, {"alcohol", noise(41, 29, 1.2f, 0.1f, 7, "gain"), "a"}));
  }
  const fs::path path = folder / (with_states ? "states.perfuse" : "subject.perfuse");
  perfuse::rig::write_rig(rig, path);
  return path;
}

// The runtime map's pixels (planar float) and names.
struct Pixels {
  int width = 0, height = 0;
  std::vector<std::string> names;
  std::vector<float> values;
  std::string color_space, unit;
};

Pixels pixels_of(const Runtime& rt, PerfuseMap map) {
  Pixels p;
  p.width = RT(rt, perfuse_map_width)(map);
  p.height = RT(rt, perfuse_map_height)(map);
  const int channels = RT(rt, perfuse_map_channels)(map);
  for (int c = 0; c < channels; ++c)
    p.names.emplace_back(RT(rt, perfuse_map_channel_name)(map, c));
  const float* data = RT(rt, perfuse_map_data)(map);
  p.values.assign(data, data + std::size_t(p.width) * p.height * channels);
  p.color_space = RT(rt, perfuse_map_color_space)(map);
  p.unit = RT(rt, perfuse_map_unit)(map);
  return p;
}

void expect_same_pixels(const Pixels& runtime, const Map& core) {
  ASSERT_EQ(runtime.width, core.width());
  ASSERT_EQ(runtime.height, core.height());
  ASSERT_EQ(runtime.names, core.channel_names());
  ASSERT_EQ(runtime.values.size(), core.pixel_count() * core.channels());
  std::size_t different = 0, first = 0;
  for (std::size_t i = 0; i < runtime.values.size(); ++i) {
    if (std::memcmp(&runtime.values[i], core.data() + i, sizeof(float)) != 0 && different++ == 0) first = i;
  }
  EXPECT_EQ(different, 0u) << "of " << runtime.values.size() << " values; the first at " << first << ": "
                           << runtime.values[first] << " (runtime) against " << core.data()[first]
                           << " (core)";
}

TEST(HostRuntime, LeavesOutOnlyTheColourFunctions) {
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  EXPECT_EQ(rt.symbol("perfuse_color_transform"), nullptr);
  EXPECT_EQ(rt.symbol("perfuse_color_space_names"), nullptr);
  for (const char* name : {"perfuse_rig_load",
                           "perfuse_rig_evaluate",
                           "perfuse_rig_evaluate_output",
                           "perfuse_rig_map",
                           "perfuse_rig_evaluate_states",
                           "perfuse_rig_state_count",
                           "perfuse_rig_state_name",
                           "perfuse_geometric_haemoglobin",
                           "perfuse_rig_wheel_weights",
                           "perfuse_divergence_create",
                           "perfuse_divergence_per_vertex",
                           "perfuse_divergence_set_uv_layout",
                           "perfuse_divergence_per_texel",
                           "perfuse_map_load",
                           "perfuse_map_save",
                           "perfuse_frame_list",
                           "perfuse_frame_pattern",
                           "perfuse_frame_path",
                           "perfuse_padded_frame",
                           "perfuse_sequence_plan"}) {
    EXPECT_NE(rt.symbol(name), nullptr) << name;
  }
  EXPECT_STREQ(RT(rt, perfuse_version_string)(), PERFUSE_VERSION_STRING);
}

// The runtime is linked -z nodelete: dlclose leaves it mapped, so its own static libstdc++ (and the
// exception pool that libstdc++ allocates at load) lives as long as the process, as in a host.
TEST(HostRuntime, StaysLoadedAfterItsLastDlclose) {
  {
    Runtime rt;
    ASSERT_TRUE(rt.loaded());
  }
  void* still_loaded = dlopen(PERFUSE_RUNTIME_LIBRARY, RTLD_NOW | RTLD_NOLOAD);
  EXPECT_NE(still_loaded, nullptr) << PERFUSE_RUNTIME_LIBRARY << " was unloaded by dlclose";
  if (still_loaded) dlclose(still_loaded);
}

TEST(HostRuntime, RigStatesEqualTheCoreBitForBit) {
  perfuse::testing::ScratchFolder scratch;
  const fs::path folder = small_rig(scratch.path(), true);
  const perfuse::rig::Rig core_rig = perfuse::rig::read_rig(folder);
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  PerfuseRig rig = nullptr;
  ASSERT_EQ(RT(rt, perfuse_rig_load)(folder.c_str(), &rig), PERFUSE_OK) << rt.last_error();
  ASSERT_EQ(RT(rt, perfuse_rig_state_count)(rig), 2);
  EXPECT_STREQ(RT(rt, perfuse_rig_state_name)(rig, 0), "exercise");
  EXPECT_STREQ(RT(rt, perfuse_rig_state_name)(rig, 1), "alcohol");
  EXPECT_EQ(RT(rt, perfuse_rig_state_name)(rig, 2), nullptr);
  const char* joy = "joy";
  const double half = 0.5;
  const char* states[] = {"exercise", "alcohol"};
  for (const auto& intensities : std::vector<std::vector<double>>{{0.8, 0.0}, {1.0, 0.3}, {0.0, 0.0}}) {
    PerfuseMap out = nullptr;
    ASSERT_EQ(
        RT(rt, perfuse_rig_evaluate_states)(rig, &joy, &half, 1, states, intensities.data(), 2, 0, &out),
        PERFUSE_OK)
        << rt.last_error();
    perfuse::rig::Weights weights = perfuse::rig::blend_weights({{"joy", 0.5}});
    weights.states = {{"exercise", intensities[0]}, {"alcohol", intensities[1]}};
    expect_same_pixels(pixels_of(rt, out), perfuse::rig::haemoglobin(core_rig, weights, 1));
    RT(rt, perfuse_map_release)(out);
  }
  // The graph's state inputs through perfuse_rig_evaluate_output (the interpreter).
  const char* names[] = {"joy", "exercise"};
  const double raw[] = {0.5, 0.8};
  PerfuseMap out = nullptr;
  ASSERT_EQ(RT(rt, perfuse_rig_evaluate_output)(rig, "haemoglobin", names, raw, 2, nullptr, &out), PERFUSE_OK)
      << rt.last_error();
  expect_same_pixels(pixels_of(rt, out),
                     perfuse::rig::interpret_graph(perfuse::rig::rig_graph(core_rig), core_rig,
                                                   {{"joy", 0.5}, {"exercise", 0.8}}));
  RT(rt, perfuse_map_release)(out);
  // A misspelt state and an intensity out of range are errors naming them.
  const char* misspelt = "exercize";
  EXPECT_EQ(RT(rt, perfuse_rig_evaluate_states)(rig, nullptr, nullptr, 0, &misspelt, &half, 1, 0, &out),
            PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(rt.last_error().find("did you mean exercise?"), std::string::npos) << rt.last_error();
  const double too_much = 1.5;
  EXPECT_EQ(RT(rt, perfuse_rig_evaluate_states)(rig, nullptr, nullptr, 0, states, &too_much, 1, 0, &out),
            PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(rt.last_error().find("expected 0 … 1"), std::string::npos) << rt.last_error();
  RT(rt, perfuse_rig_release)(rig);
}

TEST(HostRuntime, RigEvaluationEqualsTheCoreBitForBit) {
  perfuse::testing::ScratchFolder scratch;
  const fs::path folder = small_rig(scratch.path());
  const perfuse::rig::Rig core_rig = perfuse::rig::read_rig(folder);
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  PerfuseRig rig = nullptr;
  ASSERT_EQ(RT(rt, perfuse_rig_load)(folder.c_str(), &rig), PERFUSE_OK) << rt.last_error();
  ASSERT_EQ(RT(rt, perfuse_rig_expression_count)(rig), 3);

  const std::vector<std::map<std::string, double>> cases = {{},
                                                            {{"joy", 1.0}},
                                                            {{"joy", 0.6}, {"fear", 0.3}},
                                                            {{"anger", 0.5}, {"fear", 0.25}, {"joy", 0.25}},
                                                            {{"joy", 1.5}, {"anger", 0.7}}};
  for (int threads : {1, 3}) {
    ASSERT_EQ(RT(rt, perfuse_set_threads)(threads), PERFUSE_OK);
    for (const auto& weights : cases) {
      std::vector<const char*> names;
      std::vector<double> values;
      for (const auto& [name, value] : weights) {
        names.push_back(name.c_str());
        values.push_back(value);
      }
      PerfuseMap out = nullptr;
      ASSERT_EQ(RT(rt, perfuse_rig_evaluate)(rig, names.data(), values.data(), static_cast<int>(names.size()),
                                             0, &out),
                PERFUSE_OK)
          << rt.last_error();
      const Map expected = perfuse::rig::haemoglobin(core_rig, perfuse::rig::blend_weights(weights), 1);
      expect_same_pixels(pixels_of(rt, out), expected);
      RT(rt, perfuse_map_release)(out);
    }
  }
  // A negative weight is an error unless clamped, as in the core.
  const char* joy = "joy";
  const double negative = -0.5;
  PerfuseMap out = nullptr;
  EXPECT_EQ(RT(rt, perfuse_rig_evaluate)(rig, &joy, &negative, 1, 0, &out), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(rt.last_error().find("joy"), std::string::npos) << rt.last_error();
  ASSERT_EQ(RT(rt, perfuse_rig_evaluate)(rig, &joy, &negative, 1, 1, &out), PERFUSE_OK);
  expect_same_pixels(pixels_of(rt, out),
                     perfuse::rig::haemoglobin(core_rig, perfuse::rig::blend_weights({}), 1));
  RT(rt, perfuse_map_release)(out);

  // The wheel: the same barycentric weights as the core's at points all over the disc; outside it both
  // refuse the position.
  std::vector<perfuse::rig::WheelSpoke> wheel;
  for (const auto& e : core_rig.expressions)
    if (e.wheel_angle_degrees) wheel.push_back({e.name, *e.wheel_angle_degrees});
  for (double x = -1.1; x <= 1.1; x += 0.1) {
    for (double y = -1.1; y <= 1.1; y += 0.13) {
      double neutral = -1, weights[3] = {-1, -1, -1};
      if (x * x + y * y > 1.0) {
        EXPECT_EQ(RT(rt, perfuse_rig_wheel_weights)(rig, x, y, &neutral, weights),
                  PERFUSE_ERROR_INVALID_ARGUMENT);
        EXPECT_THROW(perfuse::rig::wheel_weights(wheel, x, y), perfuse::Error);
        continue;
      }
      ASSERT_EQ(RT(rt, perfuse_rig_wheel_weights)(rig, x, y, &neutral, weights), PERFUSE_OK)
          << rt.last_error();
      const perfuse::rig::Weights expected = perfuse::rig::wheel_weights(wheel, x, y);
      EXPECT_EQ(neutral, expected.neutral) << x << ", " << y;
      for (int i = 0; i < 3; ++i) {
        const auto it = expected.expressions.find(core_rig.expressions[i].name);
        EXPECT_EQ(weights[i], it == expected.expressions.end() ? 0.0 : it->second) << x << ", " << y;
      }
    }
  }
  // The rig's own maps, and the geometric model on them.
  PerfuseMap neutral = nullptr, beta = nullptr;
  ASSERT_EQ(RT(rt, perfuse_rig_map)(rig, "neutral_haemoglobin", &neutral), PERFUSE_OK) << rt.last_error();
  expect_same_pixels(pixels_of(rt, neutral), core_rig.neutral_haemoglobin);
  EXPECT_EQ(RT(rt, perfuse_rig_map)(rig, "beta", &beta), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(rt.last_error().find("--beta"), std::string::npos) << rt.last_error();
  EXPECT_EQ(RT(rt, perfuse_rig_map)(rig, "nose", &beta), PERFUSE_ERROR_INVALID_ARGUMENT);
  Map beta_map = noise(41, 29, 0.02f, 0.01f, 8, "beta"),
      divergence = noise(41, 29, 0.0f, 0.3f, 9, "divergence");
  divergence.data()[17] = std::numeric_limits<float>::quiet_NaN();  // no deformation known there
  const char* beta_name = "beta";
  const char* divergence_name = "divergence";
  PerfuseMap divergence_handle = nullptr;
  ASSERT_EQ(RT(rt, perfuse_map_create)(41, 29, 1, &beta_name, &beta), PERFUSE_OK);
  ASSERT_EQ(RT(rt, perfuse_map_create)(41, 29, 1, &divergence_name, &divergence_handle), PERFUSE_OK);
  std::memcpy(RT(rt, perfuse_map_data)(beta), beta_map.data(), sizeof(float) * beta_map.pixel_count());
  std::memcpy(RT(rt, perfuse_map_data)(divergence_handle), divergence.data(),
              sizeof(float) * divergence.pixel_count());
  PerfuseMap geometric = nullptr;
  ASSERT_EQ(RT(rt, perfuse_geometric_haemoglobin)(neutral, beta, divergence_handle, &geometric), PERFUSE_OK)
      << rt.last_error();
  const Map expected_geometric =
      perfuse::geometry::divergence_haemoglobin(core_rig.neutral_haemoglobin, beta_map, divergence);
  expect_same_pixels(pixels_of(rt, geometric), expected_geometric);
  EXPECT_EQ(pixels_of(rt, geometric).values[17], core_rig.neutral_haemoglobin.data()[17]);
  // A failed call sets its output to NULL (perfuse.h), so it gets a variable of its own: passing
  // &geometric again would lose the handle above (LeakSanitizer found that here).
  PerfuseMap refused = geometric;
  EXPECT_EQ(RT(rt, perfuse_geometric_haemoglobin)(neutral, beta, nullptr, &refused),
            PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(refused, nullptr);
  for (PerfuseMap m : {neutral, beta, divergence_handle, geometric})
    RT(rt, perfuse_map_release)(m);
  RT(rt, perfuse_rig_release)(rig);
}

TEST(HostRuntime, ReadsOpenImageIOsExrFilesExactlyForEveryCompressionAndType) {
  perfuse::testing::ScratchFolder scratch;
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  // Channels out of name order (OpenEXR sorts them; perfuse:ChannelOrder restores them), a unit, a space.
  Map map(37, 23, {"melanin", "haemoglobin", "beta"});
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> uniform(-2.0f, 2.0f);
  for (std::size_t i = 0; i < map.pixel_count() * 3; ++i)
    map.data()[i] = uniform(rng);
  map.set_unit("volume fraction");
  map.set_color_space("Raw");
  for (const char* compression : {"none", "rle", "zips", "zip", "piz"}) {
    for (PixelType type : {PixelType::kFloat, PixelType::kHalf}) {
      SCOPED_TRACE(std::string(compression) + (type == PixelType::kHalf ? " half" : " float"));
      const fs::path path = scratch.path() / (std::string(compression) + ".exr");
      perfuse::image::WriteOptions options;
      options.pixel_type = type;
      options.compression = compression;
      perfuse::image::write_map(map, path, options);
      const Map core = perfuse::image::read_map(path);
      PerfuseMap loaded = nullptr;
      ASSERT_EQ(RT(rt, perfuse_map_load)(path.c_str(), nullptr, 0, &loaded), PERFUSE_OK) << rt.last_error();
      const Pixels pixels = pixels_of(rt, loaded);
      expect_same_pixels(pixels, core);
      EXPECT_EQ(pixels.unit, "volume fraction");
      EXPECT_EQ(pixels.color_space, "Raw");
      RT(rt, perfuse_map_release)(loaded);
      // One channel by name, as a rig reads its maps.
      const char* beta = "beta";
      ASSERT_EQ(RT(rt, perfuse_map_load)(path.c_str(), &beta, 1, &loaded), PERFUSE_OK) << rt.last_error();
      perfuse::image::ReadOptions only_beta;
      only_beta.channels = {"beta"};
      expect_same_pixels(pixels_of(rt, loaded), perfuse::image::read_map(path, only_beta));
      RT(rt, perfuse_map_release)(loaded);
    }
  }
}

TEST(HostRuntime, PresentsAnotherToolsChannelsInOpenImageIOsOrder) {
  // oiiotool writes no perfuse:ChannelOrder: OpenEXR stores A, B, G, R, Z sorted; both read R, G, B, A, Z.
  perfuse::testing::ScratchFolder scratch;
  const fs::path path = scratch.path() / "rgbaz.exr";
  const std::string command =
      std::string(PERFUSE_OIIOTOOL) +
      " --pattern fill:color=0.1,0.2,0.3,0.4,0.5 4x3 5 --chnames R,G,B,A,Z -d float -o " + path.string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const Map core = perfuse::image::read_map(path);
  ASSERT_EQ(core.channel_names(), (std::vector<std::string>{"R", "G", "B", "A", "Z"}));
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  PerfuseMap loaded = nullptr;
  ASSERT_EQ(RT(rt, perfuse_map_load)(path.c_str(), nullptr, 0, &loaded), PERFUSE_OK) << rt.last_error();
  expect_same_pixels(pixels_of(rt, loaded), core);
  EXPECT_FLOAT_EQ(pixels_of(rt, loaded).values[0], 0.1f);
  RT(rt, perfuse_map_release)(loaded);
}

TEST(HostRuntime, WritesExrFilesOpenImageIOReadsExactly) {
  perfuse::testing::ScratchFolder scratch;
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  const char* names[] = {"scale", "bias"};
  PerfuseMap map = nullptr;
  ASSERT_EQ(RT(rt, perfuse_map_create)(19, 11, 2, names, &map), PERFUSE_OK);
  float* data = RT(rt, perfuse_map_data)(map);
  for (int i = 0; i < 19 * 11 * 2; ++i)
    data[i] = std::sin(0.37f * i) * 3.0f;
  ASSERT_EQ(RT(rt, perfuse_map_set_unit)(map, "1"), PERFUSE_OK);
  ASSERT_EQ(RT(rt, perfuse_map_set_color_space)(map, "Raw"), PERFUSE_OK);
  Map expected(19, 11, {"scale", "bias"});
  std::memcpy(expected.data(), data, sizeof(float) * 19 * 11 * 2);

  const fs::path float_path = scratch.path() / "float.exr";
  ASSERT_EQ(RT(rt, perfuse_map_save)(map, float_path.c_str(), PERFUSE_PIXEL_FLOAT), PERFUSE_OK)
      << rt.last_error();
  const Map read_back = perfuse::image::read_map(float_path);
  expect_same_pixels(pixels_of(rt, map), read_back);  // names in the map's order, values exact
  EXPECT_EQ(read_back.unit(), "1");
  EXPECT_EQ(read_back.color_space(), "Raw");

  // Half: the same rounding as OpenImageIO's own half writer.
  const fs::path half_path = scratch.path() / "half.exr", oiio_half = scratch.path() / "oiio_half.exr";
  ASSERT_EQ(RT(rt, perfuse_map_save)(map, half_path.c_str(), PERFUSE_PIXEL_HALF), PERFUSE_OK)
      << rt.last_error();
  perfuse::image::WriteOptions half;
  half.pixel_type = PixelType::kHalf;
  perfuse::image::write_map(expected, oiio_half, half);
  const Map ours = perfuse::image::read_map(half_path), theirs = perfuse::image::read_map(oiio_half);
  ASSERT_EQ(ours.channel_names(), theirs.channel_names());
  EXPECT_EQ(std::memcmp(ours.data(), theirs.data(), sizeof(float) * 19 * 11 * 2), 0);
  EXPECT_EQ(perfuse::image::read_file_info(half_path).pixel_types[0], PixelType::kHalf);

  // What the runtime cannot write is an error naming the file, and nothing is left behind.
  const fs::path png = scratch.path() / "preview.png";
  EXPECT_EQ(RT(rt, perfuse_map_save)(map, png.c_str(), PERFUSE_PIXEL_DEFAULT), PERFUSE_ERROR_FILE_READ);
  EXPECT_NE(rt.last_error().find(png.string()), std::string::npos) << rt.last_error();
  EXPECT_NE(rt.last_error().find("OpenEXR"), std::string::npos) << rt.last_error();
  EXPECT_FALSE(fs::exists(png));
  RT(rt, perfuse_map_release)(map);
}

TEST(HostRuntime, NamesTheFileItCannotRead) {
  perfuse::testing::ScratchFolder scratch;
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  PerfuseMap map = nullptr;
  const fs::path missing = scratch.path() / "missing.exr";
  EXPECT_EQ(RT(rt, perfuse_map_load)(missing.c_str(), nullptr, 0, &map), PERFUSE_ERROR_FILE_NOT_FOUND);
  EXPECT_NE(rt.last_error().find(missing.string()), std::string::npos) << rt.last_error();
  const fs::path png = scratch.path() / "photo.png";
  perfuse::image::write_map(Map(4, 4, {"R", "G", "B"}, 0.5f), png);
  EXPECT_EQ(RT(rt, perfuse_map_load)(png.c_str(), nullptr, 0, &map), PERFUSE_ERROR_FILE_READ);
  EXPECT_NE(rt.last_error().find("OpenEXR"), std::string::npos) << rt.last_error();
  const fs::path fake = scratch.path() / "not_really.exr";
  std::ofstream(fake) << "this is not an OpenEXR file";
  EXPECT_EQ(RT(rt, perfuse_map_load)(fake.c_str(), nullptr, 0, &map), PERFUSE_ERROR_FILE_READ);
  EXPECT_NE(rt.last_error().find(fake.string()), std::string::npos) << rt.last_error();
  const fs::path exr = scratch.path() / "one.exr";
  perfuse::image::write_map(Map(4, 4, {"haemoglobin"}, 0.5f), exr);
  const char* wrong = "melanin";
  EXPECT_EQ(RT(rt, perfuse_map_load)(exr.c_str(), &wrong, 1, &map), PERFUSE_ERROR_CHANNEL_NOT_FOUND);
  EXPECT_NE(rt.last_error().find("haemoglobin"), std::string::npos) << rt.last_error();
  EXPECT_EQ(map, nullptr);
}

TEST(HostRuntime, DivergencePerVertexAndPerTexelEqualTheCore) {
  // A 6 x 5 vertex grid of quads with UVs, deformed unevenly (a bulge and a shear).
  perfuse::geometry::Mesh rest, frame;
  const int nx = 6, ny = 5;
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      rest.positions.push_back({double(x), double(y), 0.0});
      // UVs a host hands over are floats: the core's raster below gets the same values.
      rest.uvs.push_back(
          {double(float(0.05 + 0.9 * x / (nx - 1))), double(float(0.05 + 0.9 * y / (ny - 1)))});
      const double bulge = 0.3 * std::exp(-((x - 2.5) * (x - 2.5) + (y - 2.0) * (y - 2.0)) / 2.0);
      frame.positions.push_back({x * (1.0 + 0.1 * y) + 0.2 * y, y * 0.9, bulge});
    }
  }
  std::vector<int> sizes, corners;
  for (int y = 0; y + 1 < ny; ++y) {
    for (int x = 0; x + 1 < nx; ++x) {
      const int v = y * nx + x;
      const std::vector<int> quad = {v, v + 1, v + nx + 1, v + nx};
      rest.add_face(quad, quad);
      sizes.push_back(4);
      corners.insert(corners.end(), quad.begin(), quad.end());
    }
  }
  const perfuse::geometry::DivergenceOperator core(rest);
  perfuse::geometry::DivergenceFrame expected;
  core.apply(frame.positions, expected);

  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  std::vector<float> rest_xyz, frame_xyz, uvs;
  for (const auto& p : rest.positions)
    rest_xyz.insert(rest_xyz.end(), {float(p[0]), float(p[1]), float(p[2])});
  for (const auto& p : frame.positions)
    frame_xyz.insert(frame_xyz.end(), {float(p[0]), float(p[1]), float(p[2])});
  for (const auto& uv : rest.uvs)
    uvs.insert(uvs.end(), {float(uv[0]), float(uv[1])});
  PerfuseDivergence divergence = nullptr;
  ASSERT_EQ(RT(rt, perfuse_divergence_create)(rest_xyz.data(), nx * ny, sizes.data(), int(sizes.size()),
                                              corners.data(), &divergence),
            PERFUSE_OK)
      << rt.last_error();
  std::vector<float> per_vertex(nx * ny);
  ASSERT_EQ(RT(rt, perfuse_divergence_per_vertex)(divergence, frame_xyz.data(), nx * ny, per_vertex.data()),
            PERFUSE_OK);
  // The core from the same float positions a host hands over.
  perfuse::geometry::DivergenceFrame from_floats;
  core.apply(frame_xyz.data(), nx * ny, from_floats);
  for (int v = 0; v < nx * ny; ++v) {
    EXPECT_EQ(per_vertex[v], static_cast<float>(from_floats.vertex[v])) << v;
    EXPECT_NEAR(per_vertex[v], expected.vertex[v], 1e-6) << v;
  }
  EXPECT_GT(*std::max_element(per_vertex.begin(), per_vertex.end()) -
                *std::min_element(per_vertex.begin(), per_vertex.end()),
            0.05f);  // the deformation is uneven, so the comparison is not of constants

  PerfuseMap texels = nullptr;
  EXPECT_EQ(RT(rt, perfuse_divergence_per_texel)(divergence, frame_xyz.data(), nx * ny, &texels),
            PERFUSE_ERROR_INVALID_ARGUMENT);  // no UV layout yet
  EXPECT_NE(rt.last_error().find("set_uv_layout"), std::string::npos) << rt.last_error();
  ASSERT_EQ(RT(rt, perfuse_divergence_set_uv_layout)(divergence, uvs.data(), int(rest.uvs.size()),
                                                     corners.data(), int(corners.size()), 48, 40, 2),
            PERFUSE_OK)
      << rt.last_error();
  ASSERT_EQ(RT(rt, perfuse_divergence_per_texel)(divergence, frame_xyz.data(), nx * ny, &texels), PERFUSE_OK)
      << rt.last_error();
  const perfuse::geometry::UvRaster raster = perfuse::geometry::rasterize_uv(rest, 48, 40, {2});
  Map core_texels = perfuse::geometry::bake_vertex_values(raster, {from_floats.vertex}, {"divergence"});
  // Within one float rounding of the core's bake (a third of the texels differ by one ulp from the core
  // linked into this test, while libperfuse.so and the runtime agree bit for bit: tests/python
  // compares those two; the cause of the last ulp here is not yet found).
  const Pixels runtime_texels = pixels_of(rt, texels);
  ASSERT_EQ(runtime_texels.values.size(), core_texels.pixel_count());
  int covered = 0;
  for (std::size_t i = 0; i < core_texels.pixel_count(); ++i) {
    const float a = runtime_texels.values[i], b = core_texels.data()[i];
    if (std::isnan(b)) {
      EXPECT_TRUE(std::isnan(a)) << i;
      continue;
    }
    ++covered;
    EXPECT_NEAR(a, b, 2e-7 * std::max(1.0f, std::abs(b))) << i;
  }
  EXPECT_GT(covered, 48 * 40 / 2);
  EXPECT_EQ(std::string(RT(rt, perfuse_map_unit)(texels)), "1");
  RT(rt, perfuse_map_release)(texels);
  EXPECT_EQ(RT(rt, perfuse_divergence_set_uv_layout)(divergence, uvs.data(), int(rest.uvs.size()),
                                                     corners.data(), int(corners.size()) - 1, 48, 40, 2),
            PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(rt.last_error().find("corner"), std::string::npos) << rt.last_error();
  RT(rt, perfuse_divergence_release)(divergence);
}

// The sequence layer in a host's process: the runtime's frame lists, paths and plans are the core's.
TEST(HostRuntime, FrameSequencesEqualTheCore) {
  Runtime rt;
  ASSERT_TRUE(rt.loaded());
  for (const char* text : {"1-150x2", "1,3,5-9", "-5--1", "1001-1100:7", "5-2", "1-10x0", "a"}) {
    const int* frames = nullptr;
    int count = 0;
    const PerfuseError status = RT(rt, perfuse_frame_list)(text, nullptr, 1, &frames, &count);
    perfuse::FrameListOptions options;
    options.allow_negative = true;
    try {
      const std::vector<int> core = perfuse::parse_frame_list(text, options);
      ASSERT_EQ(status, PERFUSE_OK) << text << ": " << rt.last_error();
      EXPECT_EQ(std::vector<int>(frames, frames + count), core) << text;
    } catch (const perfuse::Error& error) {
      EXPECT_EQ(status, static_cast<PerfuseError>(error.code())) << text;
      EXPECT_EQ(rt.last_error(), error.what()) << text;
    }
  }
  for (const char* pattern :
       {"H.%04d.exr", "f####/m_#.ply", "$HIP/d.$F4.exr", "100%%/%d", "plain.exr", "%4d"}) {
    for (const int frame : {-7, 0, 42, 123456}) {
      const char* path = nullptr;
      const PerfuseError status = RT(rt, perfuse_frame_path)(pattern, frame, "--out", &path);
      try {
        const std::string core = perfuse::parse_frame_pattern(pattern, "--out").path(frame);
        ASSERT_EQ(status, PERFUSE_OK) << pattern << ": " << rt.last_error();
        EXPECT_EQ(std::string(path), core) << pattern;
      } catch (const perfuse::Error& error) {
        EXPECT_EQ(status, static_cast<PerfuseError>(error.code())) << pattern;
        EXPECT_EQ(rt.last_error(), error.what()) << pattern;
      }
    }
  }
  perfuse::testing::ScratchFolder scratch;
  std::ofstream(scratch / "H.0001.exr") << "x";
  const std::string there = (scratch / "H.0001.exr").string(), absent = (scratch / "H.0002.exr").string();
  const int frames[] = {1, 2}, counts[] = {1, 1};
  const char* outputs[] = {there.c_str(), absent.c_str()};
  int actions[2] = {-1, -1};
  ASSERT_EQ(RT(rt, perfuse_sequence_plan)(frames, 2, counts, outputs, PERFUSE_EXISTING_SKIP, nullptr, nullptr,
                                          actions),
            PERFUSE_OK);
  EXPECT_EQ(actions[0], PERFUSE_FRAME_SKIP);
  EXPECT_EQ(actions[1], PERFUSE_FRAME_WRITE);
  EXPECT_EQ(RT(rt, perfuse_sequence_plan)(frames, 2, counts, outputs, PERFUSE_EXISTING_REFUSE, nullptr,
                                          nullptr, actions),
            PERFUSE_ERROR_FILE_WRITE);
  EXPECT_EQ(rt.last_error(), there + " already exists: pass --overwrite to replace it");
}

}  // namespace
