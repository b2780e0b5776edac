// A recorder take as a session: frame patterns, camera name matching, the strict take reader.
#include "perfuse/capture/take_session.h"

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

namespace fs = std::filesystem;

std::string error_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& error) {
    return error.what();
  }
  return "(no error)";
}

TEST(TakeSession, FramePatternsPutTheIdIn) {
  EXPECT_EQ(expand_frame_pattern("scan/mesh_####.obj", 7), "scan/mesh_0007.obj");
  EXPECT_EQ(expand_frame_pattern("f##/m#.ply", 12), "f12/m12.ply");
  EXPECT_EQ(expand_frame_pattern("mesh_%04d.obj", 31), "mesh_0031.obj");
  EXPECT_EQ(expand_frame_pattern("100%%_%d.obj", 5), "100%_5.obj");
  EXPECT_EQ(expand_frame_pattern("m##.obj", 123), "m123.obj");  // wider ids are not cut
  EXPECT_NE(error_of([] { expand_frame_pattern("mesh.obj", 1); }).find("--meshes \"mesh.obj\" has no place"),
            std::string::npos);
  EXPECT_NE(error_of([] { expand_frame_pattern("m%s.obj", 1); }).find("has no place"), std::string::npos);
  EXPECT_EQ(expand_frame_pattern("mesh_$F4.obj", 31), "mesh_0031.obj");
  EXPECT_NE(error_of([] { expand_frame_pattern("m%4d.obj", 1); }).find("write %0Nd"), std::string::npos);
}

TEST(TakeSession, CamerasMatchByOptionNameThenSerial) {
  std::vector<TakeCamera> take(3);
  take[0].name = "Basler-40012345", take[0].serial = "40012345";
  take[1].name = "cam1", take[1].serial = "777";
  take[2].name = "Basler-40012347", take[2].serial = "40012347";
  std::vector<Camera> rig(3);
  rig[0].name = "left_40012345", rig[1].name = "cam1", rig[2].name = "front";
  const auto names = match_take_cameras(take, rig, {{"Basler-40012347", "front"}});
  EXPECT_EQ(names.at("Basler-40012345"), "left_40012345");
  EXPECT_EQ(names.at("cam1"), "cam1");
  EXPECT_EQ(names.at("Basler-40012347"), "front");
  // Unmatched cameras: both sets listed.
  const std::string message = error_of([&] { match_take_cameras(take, rig, {}); });
  EXPECT_NE(message.find("of the take Basler-40012347, of the rig front"), std::string::npos) << message;
  EXPECT_NE(message.find("the take's cameras: Basler-40012345, cam1, Basler-40012347; the rig's: "
                         "left_40012345, cam1, front"),
            std::string::npos)
      << message;
  EXPECT_NE(error_of([&] {
              match_take_cameras(take, rig, {{"nope", "front"}});
            }).find("the take has no camera nope"),
            std::string::npos);
}

fs::path write_take(const fs::path& folder, const std::string& text) {
  fs::create_directories(folder);
  std::ofstream(folder / "session.json") << text;
  return folder;
}

TEST(TakeSession, TheTakeIsReadStrictly) {
  const fs::path root = fs::temp_directory_path() / ("perfuse_take_test_" + std::to_string(::getpid()));
  const std::string camera =
      R"({"name": "L", "serial": "1", "region": [0, 0, 4, 2], "pixel_format": "BayerRG12", "significant_bits": 12,
          "storage": "tiff-uint16-raw", "exposure_us": 100.0, "gain": 0.0})";
  const std::string head = R"({"schema": "perfuse.capture.session", "schema_version": 1, "kind": ")";
  const fs::path good =
      write_take(root / "good", head + R"(record", "cameras": [)" + camera + R"(], "frames": [
      {"index": 0, "cameras": {"L": {"frame_id": 1, "exposure_us": 100.0, "gain": 0.0, "temperature_c": 41.5,
                                     "image": "L/frame_000000.tif"}}},
      {"index": 1, "cameras": {"L": {"frame_id": 2, "exposure_us": 100.0, "gain": 0.0, "temperature_c": null,
                                     "image": null, "lost": "buffer_full"}}},
      {"index": 2, "cameras": {"L": null}}]})");
  const RecordedTake take = read_recorded_take(good);
  ASSERT_EQ(take.cameras.size(), 1u);
  EXPECT_EQ(take.cameras[0].width, 4);
  EXPECT_EQ(take.cameras[0].significant_bits, 12);
  ASSERT_EQ(take.frames.size(), 3u);
  EXPECT_EQ(*take.frames[0].cameras.at("L").image, take.folder / "L/frame_000000.tif");
  EXPECT_DOUBLE_EQ(*take.frames[0].cameras.at("L").temperature_c, 41.5);
  EXPECT_FALSE(take.frames[1].cameras.at("L").image);
  EXPECT_EQ(take.frames[1].cameras.at("L").lost, "buffer_full");
  EXPECT_TRUE(take.frames[2].cameras.empty());

  const fs::path dark =
      write_take(root / "dark", head + R"(dark", "cameras": [)" + camera + R"(], "frames": []})");
  EXPECT_NE(error_of([&] { read_recorded_take(dark); }).find("this is a dark series"), std::string::npos);
  EXPECT_NE(error_of([&] { read_recorded_take(dark); }).find("perfuse dark fit"), std::string::npos);
  const fs::path bits =
      write_take(root / "bits", head + R"(record", "cameras": [{"name": "L"}], "frames": []})");
  const std::string missing = error_of([&] { read_recorded_take(bits); });
  EXPECT_NE(missing.find("session.json: missing key cameras[0].serial"), std::string::npos) << missing;
  const fs::path outside =
      write_take(root / "outside", head + R"(record", "cameras": [)" + camera + R"(], "frames": [
      {"index": 0, "cameras": {"L": {"exposure_us": 1.0, "gain": 0.0, "temperature_c": null, "image": "../x.tif"}}}]})");
  EXPECT_NE(
      error_of([&] { read_recorded_take(outside); }).find("frames[0].cameras.L.image \"../x.tif\" leaves"),
      std::string::npos);
  // A frame path that stays inside by name but is a symlink out of the take folder.
  const fs::path linked =
      write_take(root / "linked", head + R"(record", "cameras": [)" + camera + R"(], "frames": [
      {"index": 0, "cameras": {"L": {"exposure_us": 1.0, "gain": 0.0, "temperature_c": null, "image": "L/x.tif"}}}]})");
  fs::create_directory_symlink(root / "good", linked / "L");
  EXPECT_NE(error_of([&] { read_recorded_take(linked); }).find("leaves the take folder (it resolves to"),
            std::string::npos);
  fs::remove_all(root);
}

}  // namespace
}  // namespace perfuse::capture
