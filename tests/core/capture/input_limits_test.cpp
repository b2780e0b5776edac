// Declared sizes bounded before allocation, the capture suite's readers (issue 26): charts, camera rigs
// (COLMAP text, OpenCV YAML), session and take manifests, camera.json each check their file against
// perfuse/base/input_limits.h and name the file and the limit. Tiny crafted files, lowered limits.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>
#include <optional>
#include <string>

#include "perfuse/base/error.h"
#include "perfuse/capture/camera_rig.h"
#include "perfuse/capture/chart.h"
#include "perfuse/capture/session_manifest.h"
#include "perfuse/capture/spectral_calibration.h"
#include "perfuse/capture/take_session.h"
#include "scratch_folder.h"

using perfuse::Error;
using perfuse::ErrorCode;
using perfuse::testing::ScratchFolder;

namespace {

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

TEST(CaptureInputLimits, TextInputsOverTheTextLimit) {
  ScratchFolder scratch;
  const std::string filler(200, '#');
  write_file(scratch / "chart.csv", filler + "\n");
  write_file(scratch / "cameras.txt", filler + "\n");
  write_file(scratch / "images.txt", "# none\n");
  write_file(scratch / "rig.yaml", "%YAML:1.0\n#" + filler + "\n");
  ScopedVariable text("PERFUSE_MAX_TEXT_BYTES", "128");
  const perfuse::spectral::WavelengthGrid grid;
  const std::string chart = error_message(
      [&] { perfuse::capture::read_chart((scratch / "chart.csv").string(), grid); }, ErrorCode::kFileRead);
  EXPECT_HAS(chart, (scratch / "chart.csv").string() +
                        ": the file is 201 bytes (201 bytes), more than the "
                        "limit of 128 bytes for a text input");
  const std::string colmap = error_message(
      [&] { perfuse::capture::read_colmap_cameras(scratch / "cameras.txt", scratch / "images.txt"); },
      ErrorCode::kFileRead);
  EXPECT_HAS(colmap, (scratch / "cameras.txt").string());
  EXPECT_HAS(colmap, "PERFUSE_MAX_TEXT_BYTES");
  const std::string opencv = error_message(
      [&] { perfuse::capture::read_opencv_cameras(scratch / "rig.yaml"); }, ErrorCode::kFileRead);
  EXPECT_HAS(opencv, (scratch / "rig.yaml").string() + ": the file is 212 bytes");
}

TEST(CaptureInputLimits, ManifestsOverTheJsonLimit) {
  ScratchFolder scratch;
  const std::string padding(100, ' ');
  std::filesystem::create_directories(scratch / "session");
  std::filesystem::create_directories(scratch / "take");
  write_file(scratch / "session" / "perfuse_session.json", "{}" + padding);
  write_file(scratch / "take" / "session.json", "{}" + padding);
  write_file(scratch / "camera.json", "{}" + padding);
  ScopedVariable json("PERFUSE_MAX_JSON_BYTES", "101");
  for (const std::string& message :
       {error_message([&] { perfuse::capture::read_session(scratch / "session"); }, ErrorCode::kFileRead),
        error_message([&] { perfuse::capture::read_recorded_take(scratch / "take"); }, ErrorCode::kFileRead),
        error_message(
            [&] {
              perfuse::capture::read_camera((scratch / "camera.json").string(),
                                            perfuse::spectral::WavelengthGrid());
            },
            ErrorCode::kFileRead)}) {
    EXPECT_HAS(message,
               "the file is 102 bytes (102 bytes), more than the limit of 101 bytes for a JSON input");
  }
}
