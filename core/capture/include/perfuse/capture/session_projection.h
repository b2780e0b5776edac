// perfuse/capture/session_projection.h — camera images of one frame into UV space (docs/science.md §5, thesis
// §8.2.2).
//
// Per texel (texel (x, y) centred at u = (x + 0.5) / W, v = 1 − (y + 0.5) / H, see rasterize_uv.h) the
// surface point P and interpolated normal n come from the frame's mesh and its UVs. A camera sees P when
// P projects inside its image (distortion applied), faces it (n · v > min_cosine, v the unit vector to
// the camera centre) and an Embree occlusion ray from P to the camera centre hits nothing. Of the views
// that see P, Unstructured Lumigraph blending keeps the k = max_views best by r = (n · v)^p and weighs
// them w_i = r_i − r_(k+1) (r_(k+1) the best view left out, 0 when none), so a view's weight falls to
// zero continuously as it leaves the k best and no seam appears where the chosen set changes.
//
// Channel-agnostic: the images may carry any channels (linear RGB photos, or per-view maps); every
// camera's image must have the same channels. Padding texels (the raster's gutter) are projected too, so
// each chart continues past its border with its own values.
//
// Errors: an image whose size differs from its camera's calibration, images with different channels, a
// mesh without UVs: perfuse::Error naming the camera and what was expected.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "perfuse/capture/camera_rig.h"
#include "perfuse/capture/cylindrical_uv.h"
#include "perfuse/capture/session_manifest.h"
#include "perfuse/geometry/mesh.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/image/map.h"

namespace perfuse::capture {

struct ProjectionOptions {
  int width = 2048, height = 2048;  // UV map size
  int max_views = 3;                // k of the Unstructured Lumigraph blend (thesis §8.2.2: 3)
  double weight_power = 4.0;        // p in r = (n · v)^p
  double min_cosine =
      0.3;          // views more grazing than this (72.5°) are not used: their samples straddle silhouettes
  int padding = 2;  // UV gutter in texels
  int nthreads = 0;
};

struct ProjectionStats {
  std::int64_t texels = 0;                  // texels with a surface point (covered + padding)
  std::int64_t texels_seen = 0;             // of those, seen by at least one camera
  std::int64_t rays = 0;                    // Embree occlusion rays cast
  std::vector<std::int64_t> camera_texels;  // per camera, the texels it sees
  double raster_seconds = 0;                // the UV raster (0 when it was given)
  double scene_seconds = 0;                 // vertex normals and the Embree BVH
  double projection_seconds = 0;            // both passes
  double visibility_seconds = 0;            // of which pass 1: surface points and visibility rays
};

// One frame in UV space: W × H maps, NaN where no camera sees a texel (colour) or no surface maps to it
// (geometry).
struct ProjectedFrame {
  image::Map colour;    // the images' channels, blended
  image::Map geometry;  // X, Y, Z: the geometry image G of thesis §8.2.2 (the mesh's units)
  image::Map normal;    // NX, NY, NZ: interpolated unit normals
  image::Map views;     // "views" (cameras blended, 0 … max_views), "best_camera" (index, −1 none)
  ProjectionStats stats;
};

// Inputs: the frame's mesh (with UVs), the rig's cameras, one image per camera (nullptr: that camera
// has no image this frame and is skipped). Output: the frame in UV space.
ProjectedFrame project_frame(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
                             const std::vector<const image::Map*>& images, const ProjectionOptions& options);

// The same with the UV raster made once (projection_raster) and reused for frames whose meshes share
// their faces and UVs (same_uv_layout): consistent-topology sessions skip the raster after frame one.
ProjectedFrame project_frame(const geometry::Mesh& mesh, const geometry::UvRaster& raster,
                             const std::vector<Camera>& cameras, const std::vector<const image::Map*>& images,
                             const ProjectionOptions& options);
geometry::UvRaster projection_raster(const geometry::Mesh& mesh, const ProjectionOptions& options);
bool same_uv_layout(const geometry::Mesh& a, const geometry::Mesh& b);

// The seam for per-texel work on the projected colour (for example the chromophore inversion of
// docs/science.md §3, which adds haemoglobin, melanin and replaces irradiance): given the frame, it returns
// extra maps whose channels are written beside the frame's own. A map it returns with a channel named like
// one of the frame's own (e.g. "irradiance") replaces that channel.
using ProjectedFrameStep = std::function<std::vector<image::Map>(const ProjectedFrame& frame)>;

// The irradiance without an inversion step: docs/science.md §3's shading d = |o| / |k(m, h)| with |k| taken
// as 1, i.e. the length of the projected colour vector (one channel "irradiance"; NaN where unseen).
image::Map colour_magnitude_irradiance(const ProjectedFrame& frame);

// Writes the frame as one EXR (atomically): the colour channels, "irradiance", geometry "X", "Y", "Z",
// "views", then the step's channels; the colour space tag of the first image. `metadata` is added to
// the file's attributes (frame id, session, tool version).
void write_projected_frame(const ProjectedFrame& frame, const std::vector<image::Map>& extra,
                           const image::Metadata& metadata, const std::filesystem::path& path);

// How a session's frames are projected.
struct SessionProjectionOptions {
  ProjectionOptions projection;
  bool allow_missing_views = false;
  // "mesh": the meshes' own UVs, G in the rig's coordinates. "cylindrical": each frame's mesh is aligned
  // to the session's first frame by ICP and the first frame to the axes (cylindrical_uv.h, facing the
  // camera `facing_camera`, or the mean of all cameras when empty); the UVs are the cylindrical map of
  // the aligned mesh and G is written in the aligned coordinates (docs/science.md §5, thesis §8.2.1).
  std::string uv = "mesh";
  std::string facing_camera;
};

// What a run keeps from frame to frame: the last UV raster (reused for the next frame with the same UV
// layout) and, for cylindrical UVs, the first frame's mesh and axes.
struct ProjectionCache {
  geometry::Mesh layout;  // the mesh the raster was made from
  geometry::UvRaster raster;
  bool valid = false;
  bool axes_valid = false;
  geometry::Mesh reference;  // the session's first frame
  RigidTransform axes;       // reference → axes
  CylindricalRange range;
};

// One frame of a session, end to end: reads its mesh and images, projects them, applies `step` (may be
// empty) and writes `target` atomically with the session, frame id, tool version and blend in the
// metadata, and the manifest's modification time as DateTime (so the file is a pure function of the
// session, byte for byte, however a farm chunks or retries the range). A camera without an image is
// an Error(kFileNotFound) naming the frame and camera unless `allow_missing_views`; a mesh no camera
// sees (outside every view, or not in the rig's coordinates) is an Error(kInvalidArgument) naming the
// frame and mesh. `cache` may be null. Returns the stats (camera_texels says which cameras saw nothing).
ProjectionStats project_session_frame(const Session& session, const SessionFrame& frame,
                                      const SessionProjectionOptions& options, const ProjectedFrameStep& step,
                                      const std::filesystem::path& target, ProjectionCache* cache = nullptr);

}  // namespace perfuse::capture
