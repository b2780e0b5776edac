// The C ABI, used as a C caller would: handles, error codes, last-error messages, no exceptions.
#include "perfuse.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "scratch_folder.h"

namespace fs = std::filesystem;

namespace {

struct CallbackLog {
  int calls = 0;
  PerfuseError last = PERFUSE_OK;
  std::string message;
};

void record(void* user_data, PerfuseError code, const char* message) {
  auto* log = static_cast<CallbackLog*>(user_data);
  ++log->calls;
  log->last = code;
  log->message = message;
}

TEST(CApi, VersionAgreesWithItsParts) {
  int major = -1, minor = -1, patch = -1;
  perfuse_version(&major, &minor, &patch);
  EXPECT_EQ(std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch),
            perfuse_version_string());
}

TEST(CApi, CreateWriteSaveLoadRelease) {
  const perfuse::testing::ScratchFolder scratch;
  const char* names[] = {"melanin", "haemoglobin"};
  PerfuseMap map = nullptr;
  ASSERT_EQ(perfuse_map_create(5, 3, 2, names, &map), PERFUSE_OK) << perfuse_last_error_message();
  EXPECT_EQ(perfuse_map_width(map), 5);
  EXPECT_EQ(perfuse_map_height(map), 3);
  EXPECT_STREQ(perfuse_map_channel_name(map, 1), "haemoglobin");
  EXPECT_EQ(perfuse_map_channel_name(map, 2), nullptr);
  float* data = perfuse_map_data(map);
  for (int i = 0; i < 5 * 3 * 2; ++i)
    data[i] = 0.01f * i;
  ASSERT_EQ(perfuse_map_set_unit(map, "volume fraction"), PERFUSE_OK);
  const std::string path = (scratch / "chromophores.exr").string();
  ASSERT_EQ(perfuse_map_save(map, path.c_str(), PERFUSE_PIXEL_FLOAT), PERFUSE_OK)
      << perfuse_last_error_message();

  PerfuseMap loaded = nullptr;
  ASSERT_EQ(perfuse_map_load(path.c_str(), nullptr, 0, &loaded), PERFUSE_OK) << perfuse_last_error_message();
  EXPECT_EQ(std::memcmp(perfuse_map_data(loaded), data, sizeof(float) * 30), 0);
  EXPECT_STREQ(perfuse_map_unit(loaded), "volume fraction");
  // (channel 1, row 2, column 4) sits where perfuse.h says it does.
  EXPECT_EQ(perfuse_map_data(loaded)[(1 * 3 + 2) * 5 + 4], data[29]);

  PerfuseMap quantity = nullptr;
  const char* pick[] = {"haemoglobin"};
  PerfuseMap picked = nullptr;
  ASSERT_EQ(perfuse_map_load(path.c_str(), pick, 1, &picked), PERFUSE_OK);
  EXPECT_EQ(perfuse_map_channels(picked), 1);
  EXPECT_EQ(perfuse_map_data(picked)[0], data[15]);
  EXPECT_EQ(perfuse_map_load_quantity(path.c_str(), "melanin", &quantity), PERFUSE_OK);
  EXPECT_STREQ(perfuse_map_channel_name(quantity, 0), "melanin");

  perfuse_map_retain(loaded);
  perfuse_map_release(loaded);
  EXPECT_EQ(perfuse_map_width(loaded), 5) << "still alive after retain + release";
  perfuse_map_release(loaded);
  perfuse_map_release(picked);
  perfuse_map_release(quantity);
  perfuse_map_release(map);
  perfuse_map_release(nullptr);
}

TEST(CApi, ErrorsAreCodesMessagesAndCallbacksNeverExceptions) {
  const perfuse::testing::ScratchFolder scratch;
  CallbackLog log;
  perfuse_set_error_callback(record, &log);
  PerfuseMap map = reinterpret_cast<PerfuseMap>(0x1);
  const std::string missing = (scratch / "does_not_exist.exr").string();
  EXPECT_EQ(perfuse_map_load(missing.c_str(), nullptr, 0, &map), PERFUSE_ERROR_FILE_NOT_FOUND);
  EXPECT_EQ(map, nullptr) << "the out handle is cleared on failure";
  EXPECT_EQ(perfuse_last_error(), PERFUSE_ERROR_FILE_NOT_FOUND);
  EXPECT_NE(std::string(perfuse_last_error_message()).find("does_not_exist.exr"), std::string::npos);
  EXPECT_EQ(log.calls, 1);
  EXPECT_EQ(log.last, PERFUSE_ERROR_FILE_NOT_FOUND);

  EXPECT_EQ(perfuse_map_create(0, 3, 1, nullptr, &map), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(perfuse_map_load(nullptr, nullptr, 0, &map), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(perfuse_map_save(nullptr, "x.exr", PERFUSE_PIXEL_DEFAULT), PERFUSE_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(log.calls, 4);
  perfuse_set_error_callback(nullptr, nullptr);

  PerfuseMap rgb = nullptr;
  ASSERT_EQ(perfuse_map_create(2, 2, 3, nullptr, &rgb), PERFUSE_OK);
  EXPECT_EQ(perfuse_last_error(), PERFUSE_OK) << "success clears the last error";
  EXPECT_EQ(perfuse_color_transform(rgb, "Linear Rec.709", "No Such Space", nullptr),
            PERFUSE_ERROR_COLOR_SPACE);
  EXPECT_NE(std::string(perfuse_last_error_message()).find("No Such Space"), std::string::npos);
  const std::string unwritable = (scratch / "no_folder/out.exr").string();
  EXPECT_EQ(perfuse_map_save(rgb, unwritable.c_str(), PERFUSE_PIXEL_DEFAULT), PERFUSE_ERROR_FILE_WRITE);
  EXPECT_FALSE(fs::exists(unwritable));
  EXPECT_STREQ(perfuse_error_name(PERFUSE_ERROR_FILE_WRITE), "cannot write file");
  perfuse_map_release(rgb);
}

TEST(CApi, ColourTransformOfPrimariesGivesThePublishedMatrix) {
  PerfuseMap map = nullptr;
  ASSERT_EQ(perfuse_map_create(3, 1, 3, nullptr, &map), PERFUSE_OK);
  float* data = perfuse_map_data(map);
  std::memset(data, 0, sizeof(float) * 9);
  for (int i = 0; i < 3; ++i)
    data[i * 3 + i] = 1.0f;  // pixel i is primary i
  ASSERT_EQ(perfuse_color_transform(map, "Linear Rec.709", "CIE XYZ D65", nullptr), PERFUSE_OK)
      << perfuse_last_error_message();
  // IEC 61966-2-1: column j of the Rec.709 → XYZ matrix is primary j's XYZ.
  const double m[3][3] = {{0.4124, 0.3576, 0.1805}, {0.2126, 0.7152, 0.0722}, {0.0193, 0.1192, 0.9505}};
  for (int pixel = 0; pixel < 3; ++pixel)
    for (int row = 0; row < 3; ++row)
      EXPECT_NEAR(data[row * 3 + pixel], m[row][pixel], 2e-4);
  EXPECT_STREQ(perfuse_map_color_space(map), "CIE XYZ D65");
  const char* names = perfuse_color_space_names(nullptr);
  ASSERT_NE(names, nullptr);
  EXPECT_NE(std::string(names).find("ACEScg\n"), std::string::npos);
  perfuse_map_release(map);
}

}  // namespace

namespace {

TEST(CApi, DivergenceOfAUniformScaleIsTwiceTheStretch) {
  // A 3 x 3 vertex grid of four quads in the plane z = 0; scaling by s gives 2(s - 1) at every vertex.
  std::vector<float> rest, scaled;
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 3; ++x)
      rest.insert(rest.end(), {float(x), float(y), 0.0f});
  for (float v : rest)
    scaled.push_back(1.2f * v);
  const int sizes[] = {4, 4, 4, 4};
  const int corners[] = {0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7};
  PerfuseDivergence divergence = nullptr;
  ASSERT_EQ(perfuse_divergence_create(rest.data(), 9, sizes, 4, corners, &divergence), PERFUSE_OK)
      << perfuse_last_error_message();
  float out[9];
  ASSERT_EQ(perfuse_divergence_per_vertex(divergence, scaled.data(), 9, out), PERFUSE_OK);
  for (float value : out)
    EXPECT_NEAR(value, 0.4f, 1e-5f);
  EXPECT_EQ(perfuse_divergence_per_vertex(divergence, scaled.data(), 8, out), PERFUSE_ERROR_INVALID_ARGUMENT);
  perfuse_divergence_release(divergence);
  const int bad_corners[] = {0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 99};
  EXPECT_NE(perfuse_divergence_create(rest.data(), 9, sizes, 4, bad_corners, &divergence), PERFUSE_OK);
  EXPECT_EQ(divergence, nullptr);
}

TEST(CApi, RigLoadNamesAMissingFolder) {
  const perfuse::testing::ScratchFolder scratch;
  PerfuseRig rig = reinterpret_cast<PerfuseRig>(0x1);
  const std::string folder = (scratch / "absent.perfuse").string();
  EXPECT_NE(perfuse_rig_load(folder.c_str(), &rig), PERFUSE_OK);
  EXPECT_EQ(rig, nullptr);
  EXPECT_NE(std::string(perfuse_last_error_message()).find("absent.perfuse"), std::string::npos)
      << perfuse_last_error_message();
  EXPECT_EQ(perfuse_rig_expression_count(nullptr), 0);
  perfuse_rig_release(nullptr);
}

}  // namespace
