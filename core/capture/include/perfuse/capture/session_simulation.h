// perfuse/capture/session_simulation.h — a synthetic capture session with known ground truth (docs/science.md
// §5).
//
// A known textured mesh (a bumpy head-sized ellipsoid, 10 cm radius, latitude–longitude UVs with a seam
// at u = 0 | 1) moves rigidly from frame to frame by a known transform and is rendered with Embree ray
// casting (one ray per pixel centre, lens distortion applied exactly) from calibrated cameras placed
// around it. The texture is analytic in (u, v) and periodic in u, so its value at any texel centre is
// known exactly. `perfuse session simulate` writes such a session; the tests project it back.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "perfuse/capture/camera_rig.h"
#include "perfuse/capture/session_manifest.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

struct RigidTransform {
  Mat3d rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Vec3d translation{0, 0, 0};
  Vec3d apply(const Vec3d& p) const;
};

struct SessionSimulationOptions {
  int frames = 3;
  int cameras = 4;
  int image_width = 320, image_height = 256;
  int uv_size = 256;                  // uv_resolution of the session and of texture.exr
  int mesh_segments = 96;             // longitude segments (latitude rings: half as many)
  double k1 = -0.2, k2 = 0.08;        // Brown–Conrady radial terms of every camera
  double degrees_per_frame = 2.0;     // rotation about a tilted axis per frame
  double shift_per_frame = 0.25;      // translation per frame (cm)
  std::string rig_format = "colmap";  // or "opencv"
  int nthreads = 0;
};

// The known texture: linear RGB in [0.1, 0.9] at (u, v), periodic in u.
std::array<float, 3> simulation_texture(double u, double v);
// The texture at every texel centre of a width × height UV map (channels R, G, B).
image::Map simulation_texture_map(int width, int height);
// The neutral mesh (frame 0) with UVs.
geometry::Mesh simulation_mesh(int segments);
// Cameras in a ring around the origin, looking at it, alternately 12° above and below the equator.
std::vector<Camera> simulation_cameras(const SessionSimulationOptions& options);
// Frame f's transform from frame 0: a rotation by f · degrees_per_frame about a tilted axis and a shift.
RigidTransform simulation_frame_transform(int frame, const SessionSimulationOptions& options);

// A texture as a function of (u, v): linear RGB.
using TextureFunction = std::function<std::array<float, 3>(double u, double v)>;

// Renders `mesh` (with UVs) as `camera` sees it, colour from `texture` (empty: simulation_texture) at
// the hit's UV; black where the ray misses.
image::Map render_textured_view(const geometry::Mesh& mesh, const Camera& camera, int nthreads = 0,
                                const TextureFunction& texture = {});

// Writes a whole session into `folder` (created; must be empty or absent): perfuse_session.json, the rig
// (rig/cameras.txt + rig/images.txt, or rig.yml), meshes/NNNN.obj, images/<camera>/NNNN.exr, the
// ground truth texture.exr and truth.json (each frame's transform from frame 0). Returns the session.
Session simulate_session(const std::filesystem::path& folder, const SessionSimulationOptions& options);

}  // namespace perfuse::capture
