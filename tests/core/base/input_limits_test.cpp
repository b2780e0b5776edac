// Declared sizes are bounded before allocation (issue 26): each reader of the core checks what its file
// declares against perfuse/base/input_limits.h and names the file, the declaration and the limit. The
// files are tiny and crafted; the limits are lowered through their variables where the point is a file
// over the limit, so no test allocates much.
#include "perfuse/base/input_limits.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>
#include <optional>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/rig/weights_curve.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/skin_presets.h"
#include "perfuse/spectral/spectral_table.h"
#include "scratch_folder.h"

using perfuse::Error;
using perfuse::ErrorCode;
using perfuse::testing::ScratchFolder;

namespace {

// Sets an environment variable for one scope, restoring what was there.
class ScopedVariable {
 public:
  ScopedVariable(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedVariable() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

void write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

template <class Body>
std::string error_message(Body body, ErrorCode code) {
  try {
    body();
  } catch (const Error& error) {
    EXPECT_EQ(error.code(), code) << error.what();
    return error.what();
  }
  ADD_FAILURE() << "no perfuse::Error thrown";
  return "";
}

#define EXPECT_HAS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << (text)

}  // namespace

TEST(InputLimits, DefaultsAndVariables) {
  const perfuse::InputLimits defaults = perfuse::input_limits();
  EXPECT_EQ(defaults.image_bytes, 4ull << 30);
  EXPECT_EQ(defaults.text_bytes, 2ull << 30);
  EXPECT_EQ(defaults.json_bytes, 256ull << 20);
  EXPECT_EQ(defaults.columns, 65536u);
  EXPECT_EQ(defaults.table_bytes, 4ull << 30);
  {
    ScopedVariable image("PERFUSE_MAX_IMAGE_BYTES", "16G");
    ScopedVariable text("PERFUSE_MAX_TEXT_BYTES", "3k");
    ScopedVariable columns("PERFUSE_MAX_COLUMNS", "12");
    EXPECT_EQ(perfuse::input_limits().image_bytes, 16ull << 30);
    EXPECT_EQ(perfuse::input_limits().text_bytes, 3072u);
    EXPECT_EQ(perfuse::input_limits().columns, 12u);
  }
  for (const char* bad : {"-1", "0", "1.5G", "12X", "G", "99999999999999999999", "20000000000T"}) {
    ScopedVariable image("PERFUSE_MAX_IMAGE_BYTES", bad);
    const std::string message = error_message([] { perfuse::input_limits(); }, ErrorCode::kInvalidArgument);
    EXPECT_HAS(message, "PERFUSE_MAX_IMAGE_BYTES");
    EXPECT_HAS(message, bad);
  }
  {
    ScopedVariable columns("PERFUSE_MAX_COLUMNS", "4K");  // a count takes no suffix
    error_message([] { perfuse::input_limits(); }, ErrorCode::kInvalidArgument);
  }
}

TEST(InputLimits, ByteSizeText) {
  EXPECT_EQ(perfuse::byte_size_text(20), "20 bytes");
  EXPECT_EQ(perfuse::byte_size_text(1024), "1 KiB");
  EXPECT_EQ(perfuse::byte_size_text(256ull << 20), "256 MiB");
  EXPECT_EQ(perfuse::byte_size_text(3ull << 29), "1.5 GiB");
}

TEST(InputLimits, ImageSizeAtTheBoundary) {
  // 2 x 3 pixels of 4 channels as float: 96 bytes, exactly.
  ScopedVariable image("PERFUSE_MAX_IMAGE_BYTES", "96");
  EXPECT_NO_THROW(perfuse::check_image_size("a.exr", 2, 3, 4));
  const std::string message =
      error_message([] { perfuse::check_image_size("a.exr", 2, 3, 5); }, ErrorCode::kFileRead);
  EXPECT_HAS(message,
             "a.exr: declares 2 x 3 pixels of 5 channels (120 bytes as float), more than the limit "
             "of 96 bytes");
  error_message([] { perfuse::check_image_size("a.exr", 0, 3, 1); }, ErrorCode::kFileRead);
  error_message([] { perfuse::check_image_size("a.exr", 1ll << 40, 1ll << 40, 1ll << 30); },
                ErrorCode::kFileRead);
}

// The issue's own case: `perfuse info` on a 20-byte PPM declaring 99999 x 99999 ended in std::bad_alloc.
TEST(InputLimits, HugePpmIsRefusedNamingFileAndLimit) {
  ScratchFolder scratch;
  const auto path = scratch / "huge.ppm";
  write_file(path, std::string("P6\n99999 99999\n255\n") + '\x7f');
  ASSERT_EQ(std::filesystem::file_size(path), 20u);
  const std::string message = error_message([&] { perfuse::image::read_map(path); }, ErrorCode::kFileRead);
  EXPECT_HAS(message, path.string());
  EXPECT_HAS(message, "99999 x 99999 pixels of 3 channels");
  // 99999² × 3 × 4 bytes = 119997600012 bytes = 111.8 GiB.
  EXPECT_HAS(message, "(111.8 GiB as float)");
  EXPECT_HAS(message, "the limit of 4 GiB");
  EXPECT_HAS(message, "PERFUSE_MAX_IMAGE_BYTES");
}

// Regression from the 10-minute raw_tiff_fuzz run (issue 26): a 213 × 2 16-bit TIFF (213 bytes) declaring
// 1 296 911 618 rows per strip; OpenImageIO allocates a whole strip as declared (552 GB). The strip is
// bounded like an image now, and the message names the file and the strip.
TEST(InputLimits, TiffStripTallerThanTheLimitIsRefused) {
  ScratchFolder scratch;
  const auto path = scratch / "strip.tif";
  static const char kBytes[] =
      "\x49\x49\x2a\x00\x08\x00\x00\x00\x0d\x00\x00\x01\x04\x00\x01\x00\x00\x00\xd5\x00\x00\x00\x01\x01"
      "\x04\x00\x01\x00\x00\x00\x02\x00\x00\x00\x02\x01\x03\x00\x01\x00\x00\x00\x10\x00\x00\x00\x03\x01"
      "\x03\x00\x01\x00\x00\x00\x00\xfb\x00\x00\x06\x01\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x0e\x01"
      "\x02\x00\x12\x00\x00\x00\xaa\x00\x00\x00\x11\x01\x04\x00\x01\x00\x00\x00\xce\x00\x00\x00\x15\x01"
      "\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x16\x01\x04\x00\x01\x00\x00\x00\x02\x4d\x4d\x4d\x4d\x01"
      "\x04\x00\x01\x00\x00\x00\x08\x00\x00\x00\x1c\x01\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\x31\x01"
      "\x02\x00\x12\x00\x00\x00\xbc\x00\x00\x00\x53\x01\x03\x00\x01\x00\x00\x00\x01\x00\x00\x00\xfb\xff"
      "\xff\xff\x00\x00\x00\x00\x70\x65\x72\x66\x75\x73\x65\x20\x72\x61\x77\x20\x66\x72\x61\x6d\x65\x00"
      "\x70\x65\x72\x66\x75\x73\x65\x20\x66\x75\x65\x64\x00\x00\x00\xe8\x03\xd0\x07\xff\xff";
  write_file(path, std::string(kBytes, sizeof(kBytes) - 1));
  ASSERT_EQ(std::filesystem::file_size(path), 213u);
  const std::string message = error_message([&] { perfuse::image::read_map(path); }, ErrorCode::kFileRead);
  EXPECT_HAS(message, path.string() + " (TIFF strips of 1296911618 rows)");
  EXPECT_HAS(message, "declares 213 x 1296911618 pixels of 1 channel");
  EXPECT_HAS(message, "PERFUSE_MAX_IMAGE_BYTES");
}

TEST(InputLimits, SmallImageUnderALoweredLimit) {
  ScratchFolder scratch;
  const auto path = scratch / "small.ppm";
  write_file(path, std::string("P6\n2 2\n255\n") + std::string(12, '\x40'));
  {
    ScopedVariable image("PERFUSE_MAX_IMAGE_BYTES", "48");  // 2 x 2 x 3 x 4
    const perfuse::image::Map map = perfuse::image::read_map(path);
    EXPECT_EQ(map.width(), 2);
    EXPECT_NEAR(map.plane(0)[0], 64.0 / 255.0, 1e-6);
  }
  ScopedVariable image("PERFUSE_MAX_IMAGE_BYTES", "47");
  EXPECT_HAS(error_message([&] { perfuse::image::read_map(path); }, ErrorCode::kFileRead),
             "limit of 47 bytes");
}

TEST(InputLimits, MeshFilesOverTheTextLimit) {
  ScratchFolder scratch;
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";  // 32 bytes
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  write_file(scratch / "a.obj", obj);
  write_file(scratch / "a.ply", ply);
  {
    ScopedVariable text("PERFUSE_MAX_TEXT_BYTES", std::to_string(ply.size()));
    EXPECT_EQ(perfuse::geometry::read_obj(scratch / "a.obj").face_count(), 1);
    EXPECT_EQ(perfuse::geometry::read_ply(scratch / "a.ply").face_count(), 1);
  }
  ScopedVariable text("PERFUSE_MAX_TEXT_BYTES", "31");
  const std::string message =
      error_message([&] { perfuse::geometry::read_obj(scratch / "a.obj"); }, ErrorCode::kFileRead);
  EXPECT_HAS(message, (scratch / "a.obj").string());
  EXPECT_HAS(message, "the file is 32 bytes (32 bytes), more than the limit of 31 bytes");
  EXPECT_HAS(message, "PERFUSE_MAX_TEXT_BYTES");
  EXPECT_HAS(error_message([&] { perfuse::geometry::read_ply(scratch / "a.ply"); }, ErrorCode::kFileRead),
             "PERFUSE_MAX_TEXT_BYTES");
}

TEST(InputLimits, SpectralTableWithMillionsOfColumns) {
  // A header of 2^16 + 1 spectra (about 400 KB of text), one over the default column limit.
  std::string csv = "wavelength_nm";
  for (int c = 0; c <= 65536; ++c)
    csv += ",s" + std::to_string(c);
  const std::string message = error_message(
      [&] { perfuse::spectral::parse_spectral_table(csv + "\n500,1\n", "wide.csv"); }, ErrorCode::kFileRead);
  EXPECT_HAS(message, "wide.csv: declares 65537 columns, more than the limit of 65536");
  EXPECT_HAS(message, "PERFUSE_MAX_COLUMNS");
  ScratchFolder scratch;
  write_file(scratch / "narrow.csv", "wavelength_nm,a,b\n500,1,2\n510,3,4\n");
  ScopedVariable columns("PERFUSE_MAX_COLUMNS", "2");
  EXPECT_EQ(perfuse::spectral::read_spectral_table(scratch / "narrow.csv").column_names.size(), 2u);
  ScopedVariable text("PERFUSE_MAX_TEXT_BYTES", "10");
  EXPECT_HAS(error_message([&] { perfuse::spectral::read_spectral_table(scratch / "narrow.csv"); },
                           ErrorCode::kFileRead),
             "more than the limit of 10 bytes");
}

TEST(InputLimits, WeightsCurveColumnsAndCells) {
  ScratchFolder scratch;
  write_file(scratch / "w.csv", "frame,smile,blink,jaw\n1,0,0,0\n2,1,0.5,0\n");
  {
    ScopedVariable columns("PERFUSE_MAX_COLUMNS", "3");
    EXPECT_EQ(perfuse::rig::read_weights_curve(scratch / "w.csv").names.size(), 3u);
  }
  {
    ScopedVariable columns("PERFUSE_MAX_COLUMNS", "2");
    EXPECT_HAS(
        error_message([&] { perfuse::rig::read_weights_curve(scratch / "w.csv"); }, ErrorCode::kFileRead),
        "declares 3 columns, more than the limit of 2");
  }
  // JSON rows naming different expressions: every row gets every name, 4 rows x 4 names x 8 bytes = 128.
  write_file(scratch / "w.json",
             R"([{"frame":1,"a":1},{"frame":2,"b":1},{"frame":3,"c":1},{"frame":4,"d":1}])");
  {
    ScopedVariable table("PERFUSE_MAX_TABLE_BYTES", "128");
    const perfuse::rig::WeightsCurve curve = perfuse::rig::read_weights_curve(scratch / "w.json");
    EXPECT_EQ(curve.rows.size() * curve.names.size(), 16u);
  }
  ScopedVariable table("PERFUSE_MAX_TABLE_BYTES", "127");
  EXPECT_HAS(
      error_message([&] { perfuse::rig::read_weights_curve(scratch / "w.json"); }, ErrorCode::kFileRead),
      "declares 4 rows of 4 columns (128 bytes as double), more than the limit of 127 bytes");
}

TEST(InputLimits, JsonInputsOverTheJsonLimit) {
  ScratchFolder scratch;
  const std::string big(300, ' ');
  write_file(scratch / "camera.json", "{}" + big);
  write_file(scratch / "params.json", "{}" + big);
  std::filesystem::create_directories(scratch / "face.perfuse");
  write_file(scratch / "face.perfuse" / "rig.json", "{}" + big);
  ScopedVariable json("PERFUSE_MAX_JSON_BYTES", "256");
  const perfuse::spectral::WavelengthGrid grid;  // 400:700:10
  for (const std::string& message :
       {error_message([&] { perfuse::spectral::read_camera_response(scratch / "camera.json", grid); },
                      ErrorCode::kFileRead),
        error_message([&] { perfuse::spectral::read_skin_parameters(scratch / "params.json"); },
                      ErrorCode::kFileRead),
        error_message([&] { perfuse::rig::read_rig(scratch / "face.perfuse"); }, ErrorCode::kFileRead)}) {
    EXPECT_HAS(message,
               "the file is 302 bytes (302 bytes), more than the limit of 256 bytes for a JSON input");
    EXPECT_HAS(message, "PERFUSE_MAX_JSON_BYTES");
  }
}
