// Tests for perfuse/color/color_config.h: the built-in config's transforms against published matrices
// and transfer functions, the colour-channel and data rules, config loading and threading.
#include "perfuse/color/color_config.h"

#include <OpenColorIO/OpenColorIO.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>

#include "perfuse/base/error.h"

namespace perfuse::color {
namespace {

namespace fs = std::filesystem;
using image::Map;
using Matrix3 = double[3][3];

// A 3 × 1 map whose pixels are the identity basis (1,0,0), (0,1,0), (0,0,1): after a linear transform M,
// pixel j holds column j of M, so channel i of pixel j is M[i][j].
Map identity_basis(const std::string& color_space) {
  Map map(3, 1, {"R", "G", "B"});
  for (int j = 0; j < 3; ++j)
    map.at(j, 0, j) = 1.0f;
  map.set_color_space(color_space);
  return map;
}

void expect_matrix(const Map& basis, const Matrix3& expected, double tolerance) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(basis.at(j, 0, i), expected[i][j], tolerance) << "row " << i << ", column " << j;
    }
  }
}

template <class Function>
Error error_of(Function&& function) {
  try {
    function();
  } catch (const Error& error) {
    return error;
  }
  ADD_FAILURE() << "expected a perfuse::Error";
  return Error(ErrorCode::kInternal, "no error thrown");
}

// A folder for one test's files, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::random_device seed;
    path_ = fs::temp_directory_path() / ("perfuse_color_test_" + std::to_string(seed()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path file = path_ / name;
    std::ofstream(file) << text;
    return file;
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Sets or clears $OCIO for one scope and restores what was there.
class ScopedOcioEnvironment {
 public:
  explicit ScopedOcioEnvironment(const std::optional<std::string>& value) {
    if (const char* old = std::getenv("OCIO")) old_ = old;
    if (value) {
      setenv("OCIO", value->c_str(), 1);
    } else {
      unsetenv("OCIO");
    }
  }
  ~ScopedOcioEnvironment() {
    if (old_) {
      setenv("OCIO", old_->c_str(), 1);
    } else {
      unsetenv("OCIO");
    }
  }

 private:
  std::optional<std::string> old_;
};

// A small valid config of two spaces, the second twice the first.
constexpr const char* kDoublingConfig = R"(ocio_profile_version: 2
roles:
  default: plain
  scene_linear: plain
file_rules:
  - !<Rule> {name: Default, colorspace: default}
displays:
  screen:
    - !<View> {name: Plain, colorspace: plain}
colorspaces:
  - !<ColorSpace>
    name: plain
  - !<ColorSpace>
    name: doubled
    to_scene_reference: !<MatrixTransform> {matrix: [0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1]}
)";

TEST(ColorConfig, BuiltinHasTheDocumentedSpacesAndValidates) {
  const Config config = Config::builtin();
  EXPECT_EQ(config.source(), "built-in");
  const std::vector<std::string> expected{"ACES2065-1", "ACEScg",      "Linear Rec.709",
                                          "sRGB",       "CIE XYZ D65", "Raw"};
  EXPECT_EQ(config.color_space_names(), expected);
  EXPECT_NO_THROW(std::static_pointer_cast<const OCIO_NAMESPACE::Config>(config.native())->validate());
  EXPECT_NE(std::strstr(Config::builtin_text(), "ocio_profile_version"), nullptr);
}

TEST(ColorConfig, ResolvesAliasesAndRolesIgnoringCase) {
  const Config config = Config::builtin();
  EXPECT_EQ(config.resolve("lin_rec709"), "Linear Rec.709");
  EXPECT_EQ(config.resolve("LINEAR"), "Linear Rec.709");
  EXPECT_EQ(config.resolve("scene_linear"), "Linear Rec.709");
  EXPECT_EQ(config.resolve("scene-linear Rec.709"), "Linear Rec.709");
  EXPECT_EQ(config.resolve("srgb_texture"), "sRGB");
  EXPECT_EQ(config.resolve("ACES - ACEScg"), "ACEScg");
  EXPECT_EQ(config.resolve("lin_ap1"), "ACEScg");
  EXPECT_EQ(config.resolve("lin_ap0"), "ACES2065-1");
  EXPECT_EQ(config.resolve("aces_interchange"), "ACES2065-1");
  EXPECT_EQ(config.resolve("xyz"), "CIE XYZ D65");
  EXPECT_EQ(config.resolve("cie_xyz_d65_interchange"), "CIE XYZ D65");
  EXPECT_EQ(config.resolve("utility - raw"), "Raw");
  EXPECT_EQ(config.resolve("data"), "Raw");
  EXPECT_TRUE(config.is_data("raw"));
  EXPECT_FALSE(config.is_data("sRGB"));
}

// IEC 61966-2-1:1999, the Rec.709 (linear sRGB) -> CIE XYZ matrix.
TEST(ColorTransform, LinearRec709ToXyzIsIec61966) {
  const Matrix3 iec_61966_2_1 = {
      {0.4124, 0.3576, 0.1805}, {0.2126, 0.7152, 0.0722}, {0.0193, 0.1192, 0.9505}};
  Map basis = identity_basis("Linear Rec.709");
  transform(basis, "", "CIE XYZ D65", Config::builtin());
  expect_matrix(basis, iec_61966_2_1, 1e-4);
  EXPECT_EQ(basis.color_space(), "CIE XYZ D65");
}

// The CIE D65 white point, X = 0.95047, Y = 1, Z = 1.08883.
TEST(ColorTransform, Rec709WhiteIsD65) {
  Map white(1, 1, {"R", "G", "B"}, 1.0f);
  transform(white, "Linear Rec.709", "XYZ", Config::builtin());
  EXPECT_NEAR(white.at(0, 0, 0), 0.95047, 1e-3);
  EXPECT_NEAR(white.at(0, 0, 1), 1.0, 1e-3);
  EXPECT_NEAR(white.at(0, 0, 2), 1.08883, 1e-3);
}

// The config stores AP1 -> AP0; its inverse must be the published AP0 -> AP1 (S-2014-004).
TEST(ColorTransform, Aces2065ToAcescgIsPublishedAp0ToAp1) {
  const Matrix3 ap0_to_ap1 = {{1.4514393161, -0.2365107469, -0.2149285693},
                              {-0.0765537734, 1.1762296998, -0.0996759264},
                              {0.0083161484, -0.0060324498, 0.9977163014}};
  Map basis = identity_basis("ACES2065-1");
  transform(basis, "", "ACEScg", Config::builtin());
  expect_matrix(basis, ap0_to_ap1, 1e-4);
}

// Through the reference space: the published linear sRGB -> ACEScg (Bradford D65 -> ACES white) matrix.
TEST(ColorTransform, LinearRec709ToAcescgIsPublishedMatrix) {
  const Matrix3 srgb_to_ap1 = {{0.6130973, 0.3395229, 0.0473793},
                               {0.0701942, 0.9163556, 0.0134526},
                               {0.0206156, 0.1095698, 0.8698151}};
  Map basis = identity_basis("lin_rec709");
  transform(basis, "", "acescg", Config::builtin());
  expect_matrix(basis, srgb_to_ap1, 1e-4);
  EXPECT_EQ(basis.color_space(), "ACEScg");
}

// IEC 61966-2-1 section 5.2: decode ((V + 0.055) / 1.055)^2.4 above the toe, V / 12.92 on it.
TEST(ColorTransform, SrgbDecodeIsIec61966) {
  Map encoded(4, 1, {"R", "G", "B"});
  const float values[4] = {0.5f, 0.04f, 0.02f, 1.0f};
  for (int x = 0; x < 4; ++x) {
    for (int c = 0; c < 3; ++c)
      encoded.at(x, 0, c) = values[x];
  }
  transform(encoded, "sRGB", "Linear Rec.709", Config::builtin());
  const double expected[4] = {std::pow((0.5 + 0.055) / 1.055, 2.4), 0.04 / 12.92, 0.02 / 12.92, 1.0};
  for (int x = 0; x < 4; ++x) {
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(encoded.at(x, 0, c), expected[x], 1e-5) << "value " << values[x];
  }
}

TEST(ColorTransform, SrgbEncodeIsIec61966) {
  Map linear(2, 1, {"R", "G", "B"});
  const double values[2] = {std::pow((0.5 + 0.055) / 1.055, 2.4), 0.02 / 12.92};
  for (int x = 0; x < 2; ++x) {
    for (int c = 0; c < 3; ++c)
      linear.at(x, 0, c) = static_cast<float>(values[x]);
  }
  transform(linear, "Linear Rec.709", "srgb_texture", Config::builtin());
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(linear.at(0, 0, c), 0.5, 1e-5);
    EXPECT_NEAR(linear.at(1, 0, c), 0.02, 1e-5);
  }
}

TEST(ColorTransform, RoundTripThroughAcescgIsExact) {
  Map original(16, 8, {"R", "G", "B"});
  std::mt19937 random(7);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (std::size_t i = 0; i < original.pixel_count() * 3; ++i)
    original.data()[i] = uniform(random);
  original.set_color_space("Linear Rec.709");
  const Map acescg = transformed(original, "", "ACEScg", Config::builtin());
  EXPECT_GT(std::abs(acescg.at(0, 0, 0) - original.at(0, 0, 0)), 1e-3) << "ACEScg should differ from Rec.709";
  const Map back = transformed(acescg, "", "Linear Rec.709", Config::builtin());
  for (std::size_t i = 0; i < original.pixel_count() * 3; ++i) {
    ASSERT_NEAR(back.data()[i], original.data()[i], 1e-6) << "value " << i;
  }
}

TEST(ColorTransform, ChannelsAreFoundByNameAndAlphaIsLeftAlone) {
  // R, G, B stored out of order, with alpha first.
  Map map(3, 1, {"A", "B", "G", "R"});
  for (int j = 0; j < 3; ++j) {
    map.at(j, 0, map.channel("R")) = j == 0;
    map.at(j, 0, map.channel("G")) = j == 1;
    map.at(j, 0, map.channel("B")) = j == 2;
    map.at(j, 0, 0) = 0.25f * (j + 1);
  }
  transform(map, "Linear Rec.709", "CIE XYZ D65", Config::builtin());
  EXPECT_NEAR(map.at(0, 0, map.channel("R")), 0.4124, 1e-4);  // X of pure red
  EXPECT_NEAR(map.at(1, 0, map.channel("G")), 0.7152, 1e-4);  // Y of pure green
  EXPECT_NEAR(map.at(2, 0, map.channel("B")), 0.9505, 1e-4);  // Z of pure blue
  for (int j = 0; j < 3; ++j)
    EXPECT_EQ(map.at(j, 0, 0), 0.25f * (j + 1)) << "alpha of pixel " << j;
}

TEST(ColorTransform, UnnamedChannelsAreTheFirstThreeBesideAlpha) {
  Map map(1, 1, {"A", "X", "Y", "Z"}, 1.0f);
  transform(map, "Linear Rec.709", "CIE XYZ D65", Config::builtin());
  EXPECT_EQ(map.at(0, 0, 0), 1.0f);
  EXPECT_NEAR(map.at(0, 0, 1), 0.95047, 1e-3);
  EXPECT_NEAR(map.at(0, 0, 3), 1.08883, 1e-3);
}

TEST(ColorTransform, TransformedLeavesItsInputAlone) {
  const Map input = identity_basis("ACEScg");
  const Map output = transformed(input, "", "ACES2065-1", Config::builtin());
  EXPECT_EQ(input.at(0, 0, 0), 1.0f);
  EXPECT_EQ(input.color_space(), "ACEScg");
  EXPECT_NEAR(output.at(0, 0, 0), 0.6954522414, 1e-6);  // S-2014-004 AP1 -> AP0, first entry
  EXPECT_EQ(output.color_space(), "ACES2065-1");
}

TEST(ColorTransform, MultithreadedEqualsSingleThreadedBitForBit) {
  Map map(257, 131, {"R", "G", "B", "A"});
  std::mt19937 random(2024);
  std::uniform_real_distribution<float> uniform(-0.1f, 2.0f);
  for (std::size_t i = 0; i < map.pixel_count() * 4; ++i)
    map.data()[i] = uniform(random);
  const Map single = transformed(map, "sRGB", "ACEScg", Config::builtin(), 1);
  ASSERT_NE(std::memcmp(single.data(), map.data(), map.pixel_count() * sizeof(float)), 0);
  for (int nthreads : {0, 2, 7}) {
    const Map threaded = transformed(map, "sRGB", "ACEScg", Config::builtin(), nthreads);
    EXPECT_EQ(std::memcmp(threaded.data(), single.data(), map.pixel_count() * 4 * sizeof(float)), 0)
        << "nthreads " << nthreads;
  }
}

TEST(ColorTransform, DataStaysData) {
  const Config config = Config::builtin();
  Map data(2, 2, {"R", "G", "B"}, 0.5f);
  const Error to_colour = error_of([&] { transform(data, "Raw", "sRGB", config); });
  EXPECT_EQ(to_colour.code(), ErrorCode::kColorSpace);
  EXPECT_NE(std::string(to_colour.what()).find("Raw"), std::string::npos) << to_colour.what();
  EXPECT_EQ(error_of([&] { transform(data, "sRGB", "raw", config); }).code(), ErrorCode::kColorSpace);
  transform(data, "utility - raw", "Raw", config);
  EXPECT_EQ(data.at(1, 1, 2), 0.5f);
  EXPECT_EQ(data.color_space(), "Raw");
}

TEST(ColorErrors, UnknownSpaceIsNamed) {
  const Config config = Config::builtin();
  const Error error = error_of([&] { config.resolve("Rec.2020 Sparkle"); });
  EXPECT_EQ(error.code(), ErrorCode::kColorSpace);
  EXPECT_NE(std::string(error.what()).find("\"Rec.2020 Sparkle\""), std::string::npos) << error.what();
  EXPECT_NE(std::string(error.what()).find("ACEScg"), std::string::npos) << error.what();

  Map map = identity_basis("Linear Rec.709");
  const Error transform_error = error_of([&] { transform(map, "", "Rec.2020 Sparkle", config); });
  EXPECT_EQ(transform_error.code(), ErrorCode::kColorSpace);
  EXPECT_EQ(map.at(0, 0, 0), 1.0f);
  EXPECT_EQ(map.color_space(), "Linear Rec.709");
}

TEST(ColorErrors, TooFewColourChannelsAreNamed) {
  Map grey(2, 2, {"Y"}, 0.5f);
  const Error error = error_of([&] { transform(grey, "Linear Rec.709", "ACEScg", Config::builtin()); });
  EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(std::string(error.what()).find("Y"), std::string::npos) << error.what();

  Map partial(1, 1, {"R", "G", "Z"});
  const Error partial_error =
      error_of([&] { transform(partial, "Linear Rec.709", "ACEScg", Config::builtin()); });
  EXPECT_EQ(partial_error.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(std::string(partial_error.what()).find("R, G, Z"), std::string::npos) << partial_error.what();
}

TEST(ColorErrors, MissingConfigFileIsNamed) {
  const fs::path missing = fs::temp_directory_path() / "perfuse_no_such_config" / "missing.ocio";
  const Error error = error_of([&] { Config::from_file(missing); });
  EXPECT_EQ(error.code(), ErrorCode::kFileNotFound);
  EXPECT_NE(std::string(error.what()).find(missing.string()), std::string::npos) << error.what();
  EXPECT_EQ(error_of([&] { Config::load(missing); }).code(), ErrorCode::kFileNotFound);
}

TEST(ColorErrors, GarbageConfigFileIsAColourSpaceError) {
  const TempDir dir;
  const fs::path garbage = dir.write("garbage.ocio", "this: is [not an OpenColorIO config\n\x01\x02 {{{\n");
  const Error error = error_of([&] { Config::from_file(garbage); });
  EXPECT_EQ(error.code(), ErrorCode::kColorSpace);
  EXPECT_NE(std::string(error.what()).find(garbage.string()), std::string::npos) << error.what();
}

TEST(ColorConfig, LoadHonoursOcioEnvironmentThenExplicitPath) {
  const TempDir dir;
  const fs::path doubling = dir.write("doubling.ocio", kDoublingConfig);
  {
    const ScopedOcioEnvironment environment(doubling.string());
    const Config config = Config::load();
    EXPECT_EQ(config.source(), doubling.string());
    EXPECT_EQ(config.color_space_names(), (std::vector<std::string>{"plain", "doubled"}));
    Map map(1, 1, {"R", "G", "B"}, 0.75f);
    transform(map, "plain", "doubled", config);
    EXPECT_FLOAT_EQ(map.at(0, 0, 1), 1.5f);

    // An explicit path wins over $OCIO.
    const fs::path missing = dir.path() / "missing.ocio";
    EXPECT_EQ(error_of([&] { Config::load(missing); }).code(), ErrorCode::kFileNotFound);
  }
  {
    const ScopedOcioEnvironment environment(std::nullopt);
    EXPECT_EQ(Config::load().source(), "built-in");
  }
  {
    const ScopedOcioEnvironment environment((dir.path() / "absent.ocio").string());
    const Error error = error_of([] { Config::load(); });
    EXPECT_EQ(error.code(), ErrorCode::kFileNotFound);
    EXPECT_NE(std::string(error.what()).find("$OCIO"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace perfuse::color
