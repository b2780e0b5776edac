// Camera rig: distortion inverse, projection against OpenCV's projectPoints (a second implementation),
// COLMAP and OpenCV YAML round trips and their errors, undistortion of an analytic image.
#include "perfuse/capture/camera_rig.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "perfuse/base/error.h"
#include "perfuse/capture/session_simulation.h"

namespace perfuse::capture {
namespace {

namespace fs = std::filesystem;

fs::path fresh_folder(const std::string& name) {
  const fs::path folder = fs::temp_directory_path() / ("perfuse_camera_rig_" + name);
  fs::remove_all(folder);
  fs::create_directories(folder);
  return folder;
}

std::vector<Camera> rig() {
  SessionSimulationOptions options;
  options.image_width = 640, options.image_height = 480;
  auto cameras = simulation_cameras(options);
  cameras[1].fy = cameras[1].fx * 1.01;  // an OPENCV-model camera in the COLMAP export
  return cameras;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(CameraRig, UndistortInvertsDistort) {
  Camera camera = rig()[0];
  camera.k1 = -0.25, camera.k2 = 0.09;
  for (double x = -0.45; x <= 0.45; x += 0.05) {
    for (double y = -0.35; y <= 0.35; y += 0.05) {
      const auto d = camera.distort(x, y);
      const auto u = camera.undistort(d[0], d[1]);
      EXPECT_NEAR(u[0], x, 1e-12);
      EXPECT_NEAR(u[1], y, 1e-12);
    }
  }
}

TEST(CameraRig, ProjectionAgreesWithOpenCvProjectPoints) {
  const Camera camera = rig()[2];
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 50; ++i)
    points.emplace_back(8 * std::sin(i * 0.7), 9 * std::cos(i * 1.3), 7 * std::sin(i * 0.31));
  cv::Mat r(3, 3, CV_64F), t(3, 1, CV_64F), rvec;
  for (int i = 0; i < 9; ++i)
    r.at<double>(i / 3, i % 3) = camera.rotation[i];
  for (int i = 0; i < 3; ++i)
    t.at<double>(i) = camera.translation[i];
  cv::Rodrigues(r, rvec);
  const cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const cv::Mat d = (cv::Mat_<double>(1, 4) << camera.k1, camera.k2, 0, 0);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, rvec, t, k, d, expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    double x, y;
    ASSERT_TRUE(camera.project({points[i].x, points[i].y, points[i].z}, x, y));
    EXPECT_NEAR(x, expected[i].x, 1e-7);
    EXPECT_NEAR(y, expected[i].y, 1e-7);
    // pixel_ray goes back through the point.
    const Vec3d c = camera.centre();
    const Vec3d ray = camera.pixel_ray(x, y);
    const Vec3d to{points[i].x - c[0], points[i].y - c[1], points[i].z - c[2]};
    const double n = std::sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
    EXPECT_NEAR(ray[0] * to[0] / n + ray[1] * to[1] / n + ray[2] * to[2] / n, 1.0, 1e-12);
  }
}

void expect_same_cameras(const std::vector<Camera>& a, const std::vector<Camera>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].width, b[i].width);
    for (auto [x, y] : {std::pair{a[i].fx, b[i].fx},
                        {a[i].fy, b[i].fy},
                        {a[i].cx, b[i].cx},
                        {a[i].cy, b[i].cy},
                        {a[i].k1, b[i].k1},
                        {a[i].k2, b[i].k2}})
      EXPECT_NEAR(x, y, 1e-9);
    for (int k = 0; k < 9; ++k)
      EXPECT_NEAR(a[i].rotation[k], b[i].rotation[k], 1e-9);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(a[i].translation[k], b[i].translation[k], 1e-9);
  }
}

TEST(CameraRig, ColmapRoundTrip) {
  const fs::path folder = fresh_folder("colmap");
  const auto cameras = rig();
  write_colmap_cameras(cameras, folder);
  expect_same_cameras(read_colmap_cameras(folder / "cameras.txt", folder / "images.txt"), cameras);
}

TEST(CameraRig, ColmapHandWrittenModel) {
  // COLMAP's documented example layout: the principal point is in COLMAP's pixel convention (+0.5).
  const fs::path folder = fresh_folder("colmap_hand");
  write_text(folder / "cameras.txt",
             "# Camera list with one line of data per camera:\n"
             "1 SIMPLE_RADIAL 3072 2304 2559.81 1536 1152 -0.0204997\n");
  write_text(folder / "images.txt",
             "# Image list with two lines of data per image:\n"
             "1 0.851773 0.0165051 0.503764 -0.142941 -0.737434 1.02973 3.74354 1 left/P1180141.JPG\n"
             "2362.39 248.498 58396 1784.7 268.254 59027\n");
  const auto cameras = read_colmap_cameras(folder / "cameras.txt", folder / "images.txt");
  ASSERT_EQ(cameras.size(), 1u);
  EXPECT_EQ(cameras[0].name, "left");
  EXPECT_DOUBLE_EQ(cameras[0].cx, 1535.5);
  EXPECT_DOUBLE_EQ(cameras[0].k1, -0.0204997);
  EXPECT_DOUBLE_EQ(cameras[0].k2, 0.0);
  // R from the unit quaternion: R[0][0] = 1 − 2(y² + z²).
  const double n =
      std::sqrt(0.851773 * 0.851773 + 0.0165051 * 0.0165051 + 0.503764 * 0.503764 + 0.142941 * 0.142941);
  const double y = 0.503764 / n, z = -0.142941 / n;
  EXPECT_NEAR(cameras[0].rotation[0], 1 - 2 * (y * y + z * z), 1e-12);
}

TEST(CameraRig, ColmapErrorsNameTheLine) {
  const fs::path folder = fresh_folder("colmap_bad");
  write_text(folder / "cameras.txt", "1 FULL_OPENCV 100 100 1 1 50 50 0 0 0 0 0 0 0 0\n");
  write_text(folder / "images.txt", "");
  try {
    read_colmap_cameras(folder / "cameras.txt", folder / "images.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cameras.txt:1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("FULL_OPENCV"), std::string::npos) << e.what();
  }
  write_text(folder / "cameras.txt", "1 OPENCV 100 100 90 90 50 50 0.1 0 0.01 0\n");
  EXPECT_THROW(read_colmap_cameras(folder / "cameras.txt", folder / "images.txt"), Error);
  write_text(folder / "cameras.txt", "1 RADIAL 100 100 90 50 50 0.1 0\n");
  write_text(folder / "images.txt", "1 1 0 0 0 0 0 5 7 cam0.png\n\n");
  try {
    read_colmap_cameras(folder / "cameras.txt", folder / "images.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("CAMERA_ID 7"), std::string::npos) << e.what();
  }
}

TEST(CameraRig, OpenCvYamlRoundTripAndSingleCamera) {
  const fs::path folder = fresh_folder("opencv");
  const auto cameras = rig();
  write_opencv_cameras({cameras[0], cameras[2]}, folder / "rig.yml");
  expect_same_cameras(read_opencv_cameras(folder / "rig.yml"), {cameras[0], cameras[2]});
  // A single top-level camera as OpenCV's calibration sample writes it (rvec, no name: the file stem).
  write_text(
      folder / "left.yml",
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
      "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
      "   data: [ -0.1, 0.02, 0., 0., 0. ]\n"
      "rvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0., 1.5707963267948966, 0. ]\n"
      "tvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 1., 2., 3. ]\n");
  const auto single = read_opencv_cameras(folder / "left.yml");
  ASSERT_EQ(single.size(), 1u);
  EXPECT_EQ(single[0].name, "left");
  EXPECT_DOUBLE_EQ(single[0].k1, -0.1);
  EXPECT_NEAR(single[0].rotation[2], 1.0, 1e-12);  // rotation by 90° about y: R[0][2] = sin 90°
  // A tangential term is refused, naming the coefficient.
  write_text(
      folder / "bad.yml",
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
      "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n"
      "   data: [ -0.1, 0.02, 0.003, 0. ]\n"
      "rotation_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1,0,0,0,1,0,0,0,1 ]\n"
      "tvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 1., 2., 3. ]\n");
  try {
    read_opencv_cameras(folder / "bad.yml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("distortion_coefficients[2]"), std::string::npos) << e.what();
  }
}

TEST(CameraRig, UndistortImageStraightensAnalyticImage) {
  // An image whose value is the undistorted normalised x coordinate of each pixel, rendered through the
  // distortion: undistortion must give back x_u = (x − cx) / fx at every pixel it can fill.
  Camera camera = rig()[0];
  camera.k1 = -0.2, camera.k2 = 0.05;
  image::Map distorted(camera.width, camera.height, {"Y"});
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const auto u = camera.undistort((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy);
      distorted.at(x, y, 0) = static_cast<float>(u[0]);
    }
  }
  const image::Map straight = undistort_image(distorted, camera, 1);
  double worst = 0;
  int filled = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const float value = straight.at(x, y, 0);
      if (std::isnan(value)) continue;
      ++filled;
      worst = std::max(worst, std::abs(value - (x - camera.cx) / camera.fx));
    }
  }
  EXPECT_GT(filled, camera.width * camera.height * 9 / 10);
  EXPECT_LT(worst, 1e-4);  // bilinear interpolation of a smooth field, pixel spacing 1 / fx ≈ 1.2e-3
}

// Regressions from tests/fuzz/opencv_rig_fuzz (issue 26), found while cv::FileStorage parsed rigs: a
// mangled matrix (":daat[" for "data:") let std::length_error out of open(); a document that is not a map
// let cv::Exception out of cv::FileNode; a "rows" given twice, once not a number, had OpenCV allocate a
// huge matrix before reading its three values (minutes, gigabytes). Our own parser (opencv_yaml.h) refuses
// each naming the file and the line; a camera's matrices are still checked at most 16 × 16, rows × cols
// values, before they are read.
TEST(CameraRig, OpenCvParserErrorsNameTheFile) {
  const auto folder =
      std::filesystem::temp_directory_path() / ("perfuse_rig_fuzz_" + std::to_string(::getpid()));
  std::filesystem::create_directories(folder);
  const auto expect_error = [&](const std::string& name, const std::string& expected) {
    try {
      read_opencv_cameras(folder / name);
      ADD_FAILURE() << name << ": no error";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind((folder / name).string() + expected, 0), 0u) << e.what();
    }
  };
  std::ofstream(folder / "mangled.yaml")
      << "%YAML:1.0\n---\nname: cam0\nimage_width: 64\nimage_height: 48\n"
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
         "   data: [ 50., 0., 32., 0., 50., 24., 0., 0., 1. ]\n"
         "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
         "   data: [ 0.01, 0.001, 0., 0., 0. ]\n"
         "rvec: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0., 0.1, 0. ]\n"
         "tvec: !!opencv-matrix\n   vows: 3\n   cols: 1\n   dt: d\n   :daat[  0., 0., 1. ]\n";
  expect_error("mangled.yaml", ":25: expected key: value");
  std::ofstream(folder / "scalar.yaml") << "%YAML:1.0%\n--Y";
  expect_error("scalar.yaml", ":1: expected the header %YAML:1.0");
  const auto write_rows = [&](const std::string& rows) {
    std::ofstream(folder / "rows.yaml")
        << "%YAML:1.0\n---\nname: cam0\nimage_width: 64\nimage_height: 48\n"
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 50., 0., 32., 0., 50., 24., 0., 0., 1. ]\n"
           "distortion_coefficients: !!opencv-matrix\n   "
        << rows << "\n   cols: 1\n   dt: d\n   data: [ 0., 0., 1. ]\n";
  };
  write_rows("rows: x\n   rows: 3");
  expect_error("rows.yaml", ":13: key \"rows\" repeats in the same map");
  for (const std::string& rows :
       {std::string("rows: 100000"), std::string("rows: 2"), std::string("rows: 0")}) {
    write_rows(rows);
    expect_error(
        "rows.yaml",
        ":11: key \"distortion_coefficients\" is not an opencv-matrix of integer rows and cols 1 … 16 "
        "with rows × cols data values");
  }
  // The camera's own checks name the line of what they refuse.
  write_rows("rows: 3");
  std::ofstream(folder / "skew.yaml") << "%YAML:1.0\nname: cam0\nimage_width: 64\nimage_height: 48\n"
                                         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                                         "   data: [ 50., 1., 32., 0., 50., 24., 0., 0., 1. ]\n";
  expect_error("skew.yaml", ":5: camera_matrix must be [fx 0 cx; 0 fy cy; 0 0 1]");
  std::ofstream(folder / "width.yaml") << "%YAML:1.0\nname: cam0\nimage_width: 64.\n";
  expect_error("width.yaml", ":3: key \"image_width\" must be an integer");
  std::ofstream(folder / "name.yaml") << "%YAML:1.0\nname: 7\n";
  expect_error("name.yaml", ":2: key \"name\" must be a string");
  std::ofstream(folder / "list.yaml") << "%YAML:1.0\ncameras: [ 1, 2 ]\n";
  expect_error("list.yaml", ":2: key \"cameras\" must be a sequence of cameras");
  std::ofstream(folder / "item.yaml") << "%YAML:1.0\ncameras:\n  - 1\n";
  expect_error("item.yaml", ":3: cameras[0]: expected a camera's keys");
  std::ofstream(folder / "missing.yaml") << "%YAML:1.0\ncameras:\n  - image_width: 3\n";
  expect_error("missing.yaml", ":3: cameras[0]: missing key \"name\"");
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace perfuse::capture
