#include "perfuse/image/io.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <Imath/half.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "perfuse/base/error.h"
#include "scratch_folder.h"

namespace fs = std::filesystem;
using perfuse::ErrorCode;
using perfuse::image::Map;
using perfuse::image::PixelType;

namespace {

class IoTest : public ::testing::Test {
 protected:
  static Map random_map(int width, int height, std::vector<std::string> names, unsigned seed = 7) {
    Map map(width, height, std::move(names));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> uniform(-2.0f, 5.0f);
    for (std::size_t i = 0; i < map.pixel_count() * map.channels(); ++i)
      map.data()[i] = uniform(rng);
    return map;
  }
  int entries(const fs::path&) const { return scratch_.entries(); }
  static std::string read_bytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  static ErrorCode code_of(const std::function<void()>& body, std::string* message = nullptr) {
    try {
      body();
    } catch (const perfuse::Error& error) {
      if (message) *message = error.what();
      return error.code();
    }
    return ErrorCode::kInternal;
  }

  perfuse::testing::ScratchFolder scratch_;
  const fs::path folder_ = scratch_.path();
};

TEST_F(IoTest, FloatExrRoundTripIsBitExactAndKeepsNames) {
  Map map = random_map(33, 17, {"melanin", "haemoglobin", "shading"});
  map.set_color_space("Raw");
  map.set_unit("volume fraction");
  const fs::path path = folder_ / "maps.exr";
  perfuse::image::write_map(map, path);
  const Map back = perfuse::image::read_map(path);
  EXPECT_EQ(back.channel_names(), map.channel_names());
  EXPECT_EQ(back.unit(), "volume fraction");
  EXPECT_EQ(back.color_space(), "Raw");
  ASSERT_EQ(back.file_pixel_types(), std::vector<PixelType>(3, PixelType::kFloat));
  EXPECT_EQ(std::memcmp(back.data(), map.data(), map.pixel_count() * 3 * sizeof(float)), 0);
}

TEST_F(IoTest, HalfExrRoundTripIsBitExactAndStaysHalf) {
  Map map = random_map(20, 11, {"R", "G", "B", "A"});
  // Independent expectation: OpenEXR's own half conversion of each value.
  for (std::size_t i = 0; i < map.pixel_count() * 4; ++i)
    map.data()[i] = float(half(map.data()[i]));
  const fs::path first = folder_ / "half.exr", second = folder_ / "half_again.exr";
  perfuse::image::WriteOptions options;
  options.pixel_type = PixelType::kHalf;
  perfuse::image::write_map(map, first, options);
  const Map back = perfuse::image::read_map(first);
  ASSERT_EQ(back.file_pixel_types(), std::vector<PixelType>(4, PixelType::kHalf));
  EXPECT_EQ(std::memcmp(back.data(), map.data(), map.pixel_count() * 4 * sizeof(float)), 0);
  perfuse::image::write_map(back, second);  // no type asked for: stays half
  EXPECT_EQ(perfuse::image::read_file_info(second).pixel_types, std::vector<PixelType>(4, PixelType::kHalf));
}

TEST_F(IoTest, MixedHalfAndFloatChannelsRoundTrip) {
  Map map = random_map(8, 8, {"H", "M"});
  for (std::size_t i = 0; i < map.pixel_count(); ++i)
    map.plane(0)[i] = float(half(map.plane(0)[i]));
  map.set_file_pixel_types({PixelType::kHalf, PixelType::kFloat});
  perfuse::image::write_map(map, folder_ / "mixed.exr");
  const Map back = perfuse::image::read_map(folder_ / "mixed.exr");
  EXPECT_EQ(back.file_pixel_types(), (std::vector<PixelType>{PixelType::kHalf, PixelType::kFloat}));
  EXPECT_EQ(std::memcmp(back.data(), map.data(), map.pixel_count() * 2 * sizeof(float)), 0);
}

TEST_F(IoTest, MetadataRoundTripsWithItsType) {
  Map map = random_map(4, 4, {"Y"});
  map.metadata()["perfuse:subject"] = perfuse::image::MetadataValue::from_string("S01");
  map.metadata()["perfuse:frame"] = perfuse::image::MetadataValue::from_int(42);
  map.metadata()["perfuse:exposure"] = perfuse::image::MetadataValue::from_float(0.125f);
  perfuse::image::write_map(map, folder_ / "meta.exr");
  const auto info = perfuse::image::read_file_info(folder_ / "meta.exr");
  ASSERT_TRUE(info.metadata.count("perfuse:subject"));
  EXPECT_EQ(info.metadata.at("perfuse:subject").to_string(), "S01");
  EXPECT_EQ(info.metadata.at("perfuse:frame").type, "int");
  EXPECT_EQ(info.metadata.at("perfuse:frame").to_string(), "42");
  EXPECT_EQ(info.metadata.at("perfuse:exposure").to_string(), "0.125");
}

TEST_F(IoTest, Tiff16AndPng8QuantiseAsExpected) {
  Map map(5, 1, {"R", "G", "B"});
  const float values[5] = {0.0f, 0.25f, 0.5f, 1.0f, 1.5f};
  for (int c = 0; c < 3; ++c)
    for (int x = 0; x < 5; ++x)
      map.at(x, 0, c) = values[x];
  perfuse::image::write_map(map, folder_ / "out.tif");
  perfuse::image::write_map(map, folder_ / "out.png");
  const Map tiff = perfuse::image::read_map(folder_ / "out.tif");
  const Map png = perfuse::image::read_map(folder_ / "out.png");
  EXPECT_EQ(tiff.file_pixel_types()[0], PixelType::kUInt16);
  EXPECT_EQ(png.file_pixel_types()[0], PixelType::kUInt8);
  for (int x = 0; x < 5; ++x) {
    const float clamped = std::min(values[x], 1.0f);
    EXPECT_EQ(tiff.at(x, 0, 1), std::round(clamped * 65535.0f) / 65535.0f) << x;
    EXPECT_EQ(png.at(x, 0, 1), std::round(clamped * 255.0f) / 255.0f) << x;
  }
}

TEST_F(IoTest, PngCompressionLevelChangesTheBytesNotThePixels) {
  Map map = random_map(96, 64, {"R", "G", "B"});
  for (std::size_t i = 0; i < map.pixel_count() * 3; ++i)
    map.data()[i] = std::clamp(map.data()[i] / 5.0f, 0.0f, 1.0f);
  perfuse::image::WriteOptions stored, fast;
  stored.png_compression_level = 0;  // zlib "stored": no deflate at all, so the file holds every byte
  fast.png_compression_level = 1;
  perfuse::image::write_map(map, folder_ / "default.png");
  perfuse::image::write_map(map, folder_ / "stored.png", stored);
  perfuse::image::write_map(map, folder_ / "fast.png", fast);
  const Map reference = perfuse::image::read_map(folder_ / "default.png");
  for (const char* name : {"stored.png", "fast.png"}) {
    const Map back = perfuse::image::read_map(folder_ / name);
    for (std::size_t i = 0; i < map.pixel_count() * 3; ++i)
      ASSERT_EQ(back.data()[i], reference.data()[i]) << name << " value " << i;
  }
  // 96 x 64 RGB bytes (plus a filter byte a row) cannot be stored in fewer bytes than that.
  EXPECT_GE(fs::file_size(folder_ / "stored.png"), 96u * 64 * 3 + 64);
  EXPECT_LT(fs::file_size(folder_ / "fast.png"), fs::file_size(folder_ / "stored.png"));
  perfuse::image::WriteOptions bad;
  bad.png_compression_level = 10;
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(map, folder_ / "bad.png", bad); }, &message),
            ErrorCode::kInvalidArgument);
  EXPECT_NE(message.find("bad.png"), std::string::npos) << message;
}

TEST_F(IoTest, PngStrategyChangesTheBytesNotThePixels) {
  // Rows of runs and of noise, as in a false-colour preview: every strategy must decode to the same bytes.
  Map map = random_map(96, 64, {"R", "G", "B"});
  for (std::size_t i = 0; i < map.pixel_count() * 3; ++i)
    map.data()[i] = (i / 288) % 2 ? 0.5f : std::clamp(map.data()[i] / 5.0f, 0.0f, 1.0f);
  perfuse::image::WriteOptions fast;
  fast.png_compression_level = 1;
  perfuse::image::write_map(map, folder_ / "default.png", fast);
  const Map reference = perfuse::image::read_map(folder_ / "default.png");
  const std::string default_bytes = read_bytes(folder_ / "default.png");
  for (const char* strategy : {"rle", "huffman", "filtered", "fixed"}) {
    perfuse::image::WriteOptions options = fast;
    options.compression = strategy;
    const fs::path path = folder_ / (std::string(strategy) + ".png");
    perfuse::image::write_map(map, path, options);
    const Map back = perfuse::image::read_map(path);
    for (std::size_t i = 0; i < map.pixel_count() * 3; ++i)
      ASSERT_EQ(back.data()[i], reference.data()[i]) << strategy << " value " << i;
    // The strategy reached zlib (OpenImageIO takes an unknown name as the default): other deflate bytes.
    if (std::string(strategy) != "filtered") EXPECT_NE(read_bytes(path), default_bytes) << strategy;
  }
  perfuse::image::WriteOptions bad = fast;
  bad.compression = "zip";
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(map, folder_ / "bad.png", bad); }, &message),
            ErrorCode::kInvalidArgument);
  EXPECT_NE(message.find("bad.png"), std::string::npos) << message;
  EXPECT_NE(message.find("rle"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(folder_ / "bad.png"));
}
TEST_F(IoTest, UnknownExrCompressionIsRefusedNamingTheFile) {
  perfuse::image::WriteOptions options;
  options.compression = "lzma";
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(random_map(4, 3, {"Y"}), folder_ / "y.exr", options); },
                    &message),
            ErrorCode::kInvalidArgument);
  EXPECT_NE(message.find("y.exr"), std::string::npos) << message;
  EXPECT_NE(message.find("lzma"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(folder_ / "y.exr"));
}

TEST_F(IoTest, AgreesWithOpenImageIOReadingTheSameFile) {
  // A second reader: OpenImageIO's ImageBuf, interleaved, must see what read_map put in the planes.
  const Map map = random_map(13, 9, {"R", "G", "B"}, 3);
  perfuse::image::write_map(map, folder_ / "check.exr");
  OIIO::ImageBuf buffer((folder_ / "check.exr").string());
  ASSERT_TRUE(buffer.read(0, 0, true, OIIO::TypeDesc::FLOAT));
  const Map back = perfuse::image::read_map(folder_ / "check.exr");
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 13; ++x)
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(back.at(x, y, c), buffer.getchannel(x, y, 0, c));
}

TEST_F(IoTest, ReadQuantityTakesASingleChannelWhateverItsName) {
  Map single = random_map(6, 5, {"Y"});
  perfuse::image::write_map(single, folder_ / "h.exr");
  const Map haemoglobin = perfuse::image::read_quantity(folder_ / "h.exr", "haemoglobin");
  EXPECT_EQ(haemoglobin.channel_names(), std::vector<std::string>{"haemoglobin"});
  EXPECT_EQ(std::memcmp(haemoglobin.data(), single.data(), single.pixel_count() * sizeof(float)), 0);

  Map both = random_map(6, 5, {"Melanin", "haemoglobin"});
  perfuse::image::write_map(both, folder_ / "both.exr");
  const Map melanin = perfuse::image::read_quantity(folder_ / "both.exr", "melanin");
  EXPECT_EQ(melanin.at(3, 2, 0), both.at(3, 2, 0));
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::read_quantity(folder_ / "both.exr", "shading"); }, &message),
            ErrorCode::kChannelNotFound);
  EXPECT_NE(message.find("both.exr"), std::string::npos) << message;
  EXPECT_NE(message.find("\"shading\""), std::string::npos) << message;
  EXPECT_NE(message.find("Melanin, haemoglobin"), std::string::npos) << message;
}

TEST_F(IoTest, SelectsChannelsByNameAndNamesAMissingOne) {
  Map map = random_map(4, 3, {"R", "G", "B"});
  perfuse::image::write_map(map, folder_ / "rgb.exr");
  const Map gb = perfuse::image::read_map(folder_ / "rgb.exr", {{"B", "G"}});
  EXPECT_EQ(gb.at(2, 1, 0), map.at(2, 1, 2));
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::read_map(folder_ / "rgb.exr", {{"Z"}}); }, &message),
            ErrorCode::kChannelNotFound);
  EXPECT_NE(message.find("rgb.exr: no channel \"Z\" (the file has: R, G, B)"), std::string::npos) << message;
}

TEST_F(IoTest, MissingFileDirectoryAndCorruptFileAreNamed) {
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::read_map(folder_ / "nope.exr"); }, &message),
            ErrorCode::kFileNotFound);
  EXPECT_NE(message.find("nope.exr"), std::string::npos);

  fs::create_directories(folder_ / "folder.exr");
  EXPECT_EQ(code_of([&] { perfuse::image::read_map(folder_ / "folder.exr"); }, &message),
            ErrorCode::kFileRead);
  EXPECT_NE(message.find("is a directory"), std::string::npos) << message;

  std::ofstream(folder_ / "garbage.exr") << "this is not an OpenEXR file at all";
  EXPECT_EQ(code_of([&] { perfuse::image::read_map(folder_ / "garbage.exr"); }, &message),
            ErrorCode::kFileRead);
  EXPECT_NE(message.find("garbage.exr"), std::string::npos) << message;
}

TEST_F(IoTest, TruncatedExrFailsOnThePixels) {
  const Map map = random_map(64, 64, {"R", "G", "B"});
  perfuse::image::WriteOptions options;
  options.compression = "none";
  perfuse::image::write_map(map, folder_ / "whole.exr", options);
  const auto size = fs::file_size(folder_ / "whole.exr");
  fs::copy_file(folder_ / "whole.exr", folder_ / "cut.exr");
  fs::resize_file(folder_ / "cut.exr", size / 2);
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::read_map(folder_ / "cut.exr"); }, &message), ErrorCode::kFileRead);
  EXPECT_NE(message.find("cut.exr"), std::string::npos) << message;
}

TEST_F(IoTest, FailedWritesLeaveNothingBehind) {
  const Map map = random_map(4, 4, {"R", "G", "B"});
  std::string message;
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(map, folder_ / "missing" / "out.exr"); }, &message),
            ErrorCode::kFileWrite);
  EXPECT_NE(message.find("missing"), std::string::npos);
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(map, folder_ / "out.unknownformat"); }),
            ErrorCode::kFileWrite);
  // JPEG cannot hold five channels: refused rather than silently dropping two.
  const Map five = random_map(4, 4, {"C0", "C1", "C2", "C3", "C4"});
  std::ofstream(folder_ / "keep.jpg") << "old";
  EXPECT_EQ(code_of([&] { perfuse::image::write_map(five, folder_ / "keep.jpg"); }, &message),
            ErrorCode::kFileWrite);
  EXPECT_NE(message.find("keep.jpg: jpeg cannot hold 5 channels"), std::string::npos) << message;
  EXPECT_EQ(fs::file_size(folder_ / "keep.jpg"), 3u)
      << "an existing file is replaced only by a whole new one";
  EXPECT_EQ(entries(folder_), 1) << "no temporary may be left behind";
}

TEST_F(IoTest, AWriteThatFailsHalfwayLeavesTheOldFileWhole) {
  // A real failure in the middle of writing: the file-size limit makes write(2) fail with EFBIG once
  // 64 KiB of the 4 MiB temporary are on disk.
  const Map big = random_map(512, 512, {"R", "G", "B", "A"});
  const fs::path target = folder_ / "shot.exr";
  std::ofstream(target) << "the user's previous file";
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit small = old_limit;
  small.rlim_cur = 64 * 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  perfuse::image::WriteOptions options;
  options.compression = "none";
  const ErrorCode code = code_of([&] { perfuse::image::write_map(big, target, options); }, &message);
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(code, ErrorCode::kFileWrite) << message;
  EXPECT_NE(message.find("shot.exr"), std::string::npos) << message;
  std::ifstream in(target);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "the user's previous file");
  EXPECT_EQ(entries(folder_), 1) << "the half-written temporary must be removed";
}

}  // namespace

namespace {

TEST(IoPixelTypes, ExplicitTypesTheFormatCannotStoreAreRefusedFileTypesFallBack) {
  const fs::path folder = fs::temp_directory_path() / ("perfuse_io_types_" + std::to_string(::getpid()));
  fs::create_directories(folder);
  Map map(4, 4, {"R", "G", "B"}, 0.5f);
  perfuse::image::WriteOptions as_uint8;
  as_uint8.pixel_type = PixelType::kUInt8;
  try {
    perfuse::image::write_map(map, folder / "x.exr", as_uint8);
    FAIL() << "uint8 EXR must be refused";
  } catch (const perfuse::Error& error) {
    EXPECT_EQ(error.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(error.what()).find("openexr cannot store uint8"), std::string::npos)
        << error.what();
  }
  EXPECT_FALSE(fs::exists(folder / "x.exr"));
  // A map read from a 16-bit TIFF written to EXR without a type: the EXR default (float), not an error.
  perfuse::image::write_map(map, folder / "in.tif");
  perfuse::image::write_map(perfuse::image::read_map(folder / "in.tif"), folder / "out.exr");
  EXPECT_EQ(perfuse::image::read_file_info(folder / "out.exr").pixel_types[0], PixelType::kFloat);
  fs::remove_all(folder);
}

}  // namespace
