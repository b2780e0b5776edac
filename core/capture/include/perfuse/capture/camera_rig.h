// perfuse/capture/camera_rig.h — the geometric cameras of a capture rig (docs/science.md §2.4, thesis App.
// B).
//
// Pinhole intrinsics fx, fy, principal point (cx, cy), zero skew; radial Brown–Conrady distortion with two
// coefficients, x_d = x_u (1 + K1 r² + K2 r⁴) (same for y, r² = x_u² + y_u², no tangential terms);
// extrinsics as world → camera: X_c = R X_w + t, the camera looking down +z with x right and y down (the
// convention of OpenCV and COLMAP). Pixel coordinates follow OpenCV: pixel (0, 0) has its centre at
// (0, 0); COLMAP's principal point (pixel centre at 0.5) is shifted by −0.5 on import.
//
// Imports: COLMAP's text model (cameras.txt, images.txt; one image per rig camera) and OpenCV's
// calibration YAML (read by Perfuse's own parser, opencv_yaml.h; written by cv::FileStorage). Every error
// names the file, the line or key, and what was expected.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "perfuse/image/map.h"

namespace perfuse::capture {

using Vec3d = std::array<double, 3>;
using Mat3d = std::array<double, 9>;  // row-major

struct Camera {
  std::string name;
  int width = 0, height = 0;  // image size in pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double k1 = 0, k2 = 0;
  Mat3d rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // world → camera
  Vec3d translation{0, 0, 0};                 // world → camera

  // Centre of projection in world coordinates, −Rᵀ t.
  Vec3d centre() const;
  // World → camera coordinates.
  Vec3d to_camera(const Vec3d& world) const;
  // Normalised undistorted (x_u, y_u) → distorted (x_d, y_d), docs/science.md §2.4.
  std::array<double, 2> distort(double x_u, double y_u) const;
  // The inverse, by fixed-point iteration (converges for the moderate K1, K2 of real lenses; the result
  // is refined until distort() reproduces the input to 1e-12).
  std::array<double, 2> undistort(double x_d, double y_d) const;
  // World point → pixel (x, y), distortion applied; returns false for a point at or behind the camera.
  bool project(const Vec3d& world, double& pixel_x, double& pixel_y) const;
  // Pixel → unit ray direction in world coordinates (distortion removed).
  Vec3d pixel_ray(double pixel_x, double pixel_y) const;
};

// Throws Error(kInvalidArgument) naming `what` and the camera unless the intrinsics are positive and
// finite, the image size positive and the rotation orthonormal with determinant +1 (to 1e-6).
void check_camera(const Camera& camera, const std::string& what);

// COLMAP's text model: cameras.txt (CAMERA_ID MODEL WIDTH HEIGHT PARAMS…; models SIMPLE_PINHOLE,
// PINHOLE, SIMPLE_RADIAL, RADIAL, and OPENCV with zero tangential terms) and images.txt (IMAGE_ID QW QX
// QY QZ TX TY TZ CAMERA_ID NAME, then one line of 2D points, possibly empty). One camera per image; the
// camera's name is the image NAME's first folder when it has one ("cam0/0001.png" → "cam0"), else the
// NAME without its extension ("cam0.png" → "cam0").
std::vector<Camera> read_colmap_cameras(const std::filesystem::path& cameras_txt,
                                        const std::filesystem::path& images_txt);
// Writes the same model (PINHOLE-free: always model RADIAL when fx = fy, else OPENCV with p1 = p2 = 0).
void write_colmap_cameras(const std::vector<Camera>& cameras, const std::filesystem::path& folder);

// OpenCV calibration YAML (the subset opencv_yaml.h reads; OpenCV's XML form is refused, naming it).
// Either one camera at the top level or a sequence `cameras` of them (at least one); each has `name` (a
// string; optional for a single top-level camera: the file's stem), `image_width`, `image_height`,
// `camera_matrix` (3 × 3), `distortion_coefficients` (1 × 2, 4, 5 or 8: k1, k2[, p1, p2[, k3, …]], every
// term after k2 zero), the rotation as `rotation_matrix` (3 × 3) or `rvec` (Rodrigues, 3 × 1), and the
// translation as `tvec` (3 × 1); each matrix at most 16 × 16. Other keys are read past. The writer is
// cv::FileStorage's (its output is what the reader is tested against).
std::vector<Camera> read_opencv_cameras(const std::filesystem::path& path);
void write_opencv_cameras(const std::vector<Camera>& cameras, const std::filesystem::path& path);

// The image a distortion-free camera with the same intrinsics would have taken: each output pixel
// samples `image` (bilinear) at its distorted position; pixels that fall outside are NaN.
image::Map undistort_image(const image::Map& image, const Camera& camera, int nthreads = 0);

}  // namespace perfuse::capture
