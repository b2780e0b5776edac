// Camera images into UV space: surface points from the UV raster, Embree visibility, Unstructured
// Lumigraph blending (docs/science.md §5, thesis §8.2.2).
#include "perfuse/capture/session_projection.h"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>

#include <fmt/format.h>

#include "embree_scene.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/version.h"
#include "perfuse/capture/mesh_icp.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/vertex_normals.h"
#include "perfuse/image/io.h"
#include "sampling.h"

namespace perfuse::capture {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// r = (n · v)^p; integer powers (the default 4) by multiplication, which std::pow does not do for a
// double exponent.
double view_rank(double cosine, double power) {
  if (power == std::floor(power) && power >= 1 && power <= 16) {
    double rank = cosine;
    for (int i = 1; i < static_cast<int>(power); ++i)
      rank *= cosine;
    return rank;
  }
  return std::pow(cosine, power);
}

struct Candidate {
  int camera;
  double rank;  // (n · v)^p
  double pixel_x, pixel_y;
};

void check_inputs(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
                  const std::vector<const image::Map*>& images, const ProjectionOptions& options) {
  if (!mesh.has_uvs()) throw Error(ErrorCode::kInvalidArgument, "project_frame: the mesh has no UVs");
  if (images.size() != cameras.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("project_frame: {} images for {} cameras", images.size(), cameras.size()));
  }
  if (options.max_views < 1 || options.weight_power <= 0 || options.width < 1 || options.height < 1) {
    throw Error(ErrorCode::kInvalidArgument,
                "project_frame: max_views must be >= 1, weight_power > 0, the UV size positive");
  }
  const image::Map* first = nullptr;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const image::Map* image = images[i];
    if (!image) continue;
    if (image->width() != cameras[i].width || image->height() != cameras[i].height) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("camera \"{}\": image is {} × {}, its calibration says {} × {}", cameras[i].name,
                      image->width(), image->height(), cameras[i].width, cameras[i].height));
    }
    if (!first) {
      first = image;
    } else if (image->channel_names() != first->channel_names()) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("camera \"{}\": image channels differ from the first camera's", cameras[i].name));
    }
  }
  if (!first) throw Error(ErrorCode::kInvalidArgument, "project_frame: no camera has an image");
}

}  // namespace

geometry::UvRaster projection_raster(const geometry::Mesh& mesh, const ProjectionOptions& options) {
  geometry::UvRasterOptions raster_options;
  raster_options.padding = options.padding;
  return geometry::rasterize_uv(mesh, options.width, options.height, raster_options);
}

bool same_uv_layout(const geometry::Mesh& a, const geometry::Mesh& b) {
  return a.vertex_count() == b.vertex_count() && a.face_offsets == b.face_offsets &&
         a.face_vertices == b.face_vertices && a.face_uvs == b.face_uvs && a.uvs == b.uvs;
}

ProjectedFrame project_frame(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
                             const std::vector<const image::Map*>& images, const ProjectionOptions& options) {
  check_inputs(mesh, cameras, images, options);
  const auto raster_start = std::chrono::steady_clock::now();
  const geometry::UvRaster raster = projection_raster(mesh, options);
  const double raster_seconds = seconds_since(raster_start);
  ProjectedFrame frame = project_frame(mesh, raster, cameras, images, options);
  frame.stats.raster_seconds = raster_seconds;
  return frame;
}

namespace {

void check_raster(const geometry::Mesh& mesh, const geometry::UvRaster& raster,
                  const ProjectionOptions& options) {
  if (raster.width != options.width || raster.height != options.height ||
      raster.texel_triangle.size() != std::size_t(options.width) * options.height) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("project_frame: the raster is {} × {}, the options ask for {} × {}", raster.width,
                            raster.height, options.width, options.height));
  }
  for (const auto& corners : raster.triangle_vertices) {
    for (int v : corners) {
      if (v < 0 || v >= mesh.vertex_count())
        throw Error(ErrorCode::kInvalidArgument, "project_frame: the raster was made for another mesh");
    }
  }
}

// Offset of ray origins along the normal, against self-intersection: 1e-5 of the mesh's size.
double ray_offset(const geometry::Mesh& mesh) {
  geometry::Vec3 low{1e300, 1e300, 1e300}, high{-1e300, -1e300, -1e300};
  for (const auto& p : mesh.positions) {
    for (int k = 0; k < 3; ++k)
      low[k] = std::min(low[k], p[k]), high[k] = std::max(high[k], p[k]);
  }
  return 1e-5 * std::sqrt((high[0] - low[0]) * (high[0] - low[0]) + (high[1] - low[1]) * (high[1] - low[1]) +
                          (high[2] - low[2]) * (high[2] - low[2]));
}

// Occlusion rays go to Embree eight at a time (rtcOccluded8: 1.2–1.5 × the single-ray rate on a head,
// bench/session_bench.cpp); each lane's answer does not depend on the others. A visible ray sets its
// camera's bit at its texel.
class OcclusionPacket {
 public:
  OcclusionPacket(const detail::EmbreeScene& scene, std::vector<std::uint32_t>& visible)
      : scene_(scene), visible_(visible) {}
  void add(const std::array<float, 3>& origin, const Vec3d& direction, double tfar, std::size_t texel,
           int camera) {
    const int lane = size_++;
    packet_.org_x[lane] = origin[0], packet_.org_y[lane] = origin[1], packet_.org_z[lane] = origin[2];
    packet_.dir_x[lane] = static_cast<float>(direction[0]);
    packet_.dir_y[lane] = static_cast<float>(direction[1]);
    packet_.dir_z[lane] = static_cast<float>(direction[2]);
    packet_.tnear[lane] = 0.0f, packet_.tfar[lane] = static_cast<float>(tfar);
    packet_.time[lane] = 0.0f, packet_.mask[lane] = ~0u, packet_.id[lane] = 0, packet_.flags[lane] = 0;
    texel_[lane] = texel, camera_[lane] = camera;
    if (size_ == 8) flush();
  }
  void flush() {
    if (size_ == 0) return;
    int valid[8];
    for (int i = 0; i < 8; ++i)
      valid[i] = i < size_ ? -1 : 0;
    bool occluded[8];
    scene_.occluded8(packet_, valid, occluded);
    for (int i = 0; i < size_; ++i) {
      if (!occluded[i]) visible_[texel_[i]] |= 1u << camera_[i];
    }
    size_ = 0;
  }

 private:
  const detail::EmbreeScene& scene_;
  std::vector<std::uint32_t>& visible_;
  RTCRay8 packet_{};
  int size_ = 0;
  std::size_t texel_[8];
  int camera_[8];
};

// One frame's projection: pass 1 finds each texel's surface point, normal and visible cameras; pass 2
// blends the clean views (Unstructured Lumigraph weights).
class FrameProjector {
 public:
  FrameProjector(const geometry::Mesh& mesh, const geometry::UvRaster& raster,
                 const std::vector<Camera>& cameras, const std::vector<const image::Map*>& images,
                 const ProjectionOptions& options, const detail::EmbreeScene& scene)
      : mesh_(mesh),
        raster_(raster),
        cameras_(cameras),
        images_(images),
        options_(options),
        scene_(scene),
        width_(options.width),
        height_(options.height),
        plane_(std::size_t(width_) * height_),
        epsilon_(ray_offset(mesh)),
        visible_(plane_, 0) {
    for (const Camera& camera : cameras)
      centres_.push_back(camera.centre());
  }

  void allocate(ProjectedFrame& frame, const image::Map& first) const {
    frame.colour = image::Map(width_, height_, first.channel_names(), kNaN);
    frame.colour.set_color_space(first.color_space());
    frame.colour.set_unit(first.unit());
    frame.geometry = image::Map(width_, height_, {"X", "Y", "Z"}, kNaN);
    frame.normal = image::Map(width_, height_, {"NX", "NY", "NZ"}, kNaN);
    frame.views = image::Map(width_, height_, {"views", "best_camera"}, 0.0f);
  }

  // Pass 1: surface point, normal and, per camera, one visibility bit (faces it, inside its image, not
  // occluded).
  void visibility(ProjectedFrame& frame, const std::vector<geometry::Vec3>& normals) {
    std::atomic<std::int64_t> texels{0}, rays{0};
    parallel_chunks(height_, 4, options_.nthreads, [&](int row_begin, int row_end) {
      std::int64_t local_texels = 0, local_rays = 0;
      OcclusionPacket packet(scene_, visible_);
      for (int y = row_begin; y < row_end; ++y) {
        for (int x = 0; x < width_; ++x) {
          const std::size_t texel = std::size_t(y) * width_ + x;
          const int triangle = raster_.texel_triangle[texel];
          if (triangle < 0) continue;
          ++local_texels;
          const auto [point, normal] = surface_point(frame, normals, texel, triangle);
          for (std::size_t c = 0; c < cameras_.size(); ++c)
            local_rays += cast_to_camera(packet, point, normal, texel, c);
        }
      }
      packet.flush();
      texels += local_texels, rays += local_rays;
    });
    frame.stats.texels = texels, frame.stats.rays = rays;
  }

  // Pass 2: blend. A view is clean at a texel when every texel within its image footprint (one image
  // pixel on the surface, in texels) sees it too: next to a silhouette or an occlusion boundary the
  // bilinear sample would take in the background or the occluder. Clean views are blended; a texel
  // without one falls back to the views that see it.
  void blend(ProjectedFrame& frame, int channels) {
    std::atomic<std::int64_t> seen{0};
    parallel_chunks(height_, 4, options_.nthreads, [&](int row_begin, int row_end) {
      std::vector<Candidate> candidates, fallback;
      std::vector<float> sample(channels), blended(channels);
      std::int64_t local_seen = 0;
      for (int y = row_begin; y < row_end; ++y)
        for (int x = 0; x < width_; ++x) {
          const std::size_t texel = std::size_t(y) * width_ + x;
          if (raster_.texel_triangle[texel] < 0) continue;
          if (visible_[texel] == 0) {
            frame.views.data()[plane_ + texel] = -1.0f;
            continue;
          }
          views_at(frame, x, y, candidates, fallback);
          local_seen += blend_texel(frame, texel, candidates, sample, blended);
        }
      seen += local_seen;
    });
    frame.stats.texels_seen = seen;
  }

  void finish(ProjectedFrame& frame) const {
    // Texels no surface maps to: best_camera −1 as well.
    for (std::size_t texel = 0; texel < plane_; ++texel) {
      if (raster_.texel_triangle[texel] < 0) frame.views.data()[plane_ + texel] = -1.0f;
    }
    frame.stats.camera_texels.assign(cameras_.size(), 0);
    for (std::uint32_t bits : visible_) {
      for (std::size_t c = 0; c < cameras_.size(); ++c)
        frame.stats.camera_texels[c] += (bits >> c) & 1u;
    }
  }

 private:
  // The texel's surface point and unit normal (barycentric over its triangle), stored in the frame.
  std::pair<Vec3d, Vec3d> surface_point(ProjectedFrame& frame, const std::vector<geometry::Vec3>& normals,
                                        std::size_t texel, int triangle) const {
    const auto& corners = raster_.triangle_vertices[triangle];
    const auto& b = raster_.texel_barycentric[texel];
    Vec3d point{0, 0, 0}, normal{0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 3; ++i) {
        point[i] += b[k] * mesh_.positions[corners[k]][i];
        normal[i] += b[k] * normals[corners[k]][i];
      }
    }
    const double length = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    if (length > 0) normal = {normal[0] / length, normal[1] / length, normal[2] / length};
    for (int i = 0; i < 3; ++i) {
      frame.geometry.data()[i * plane_ + texel] = static_cast<float>(point[i]);
      frame.normal.data()[i * plane_ + texel] = static_cast<float>(normal[i]);
    }
    return {point, normal};
  }

  // An occlusion ray from the point to camera c when it faces the camera and lands inside its image
  // (1 ray cast, else 0).
  int cast_to_camera(OcclusionPacket& packet, const Vec3d& point, const Vec3d& normal, std::size_t texel,
                     std::size_t c) const {
    if (!images_[c]) return 0;
    Vec3d to_camera{centres_[c][0] - point[0], centres_[c][1] - point[1], centres_[c][2] - point[2]};
    const double distance =
        std::sqrt(to_camera[0] * to_camera[0] + to_camera[1] * to_camera[1] + to_camera[2] * to_camera[2]);
    for (double& v : to_camera)
      v /= distance;
    const double cosine = normal[0] * to_camera[0] + normal[1] * to_camera[1] + normal[2] * to_camera[2];
    if (!(cosine > options_.min_cosine)) return 0;
    double px, py;
    if (!cameras_[c].project(point, px, py)) return 0;
    if (!(px >= 0 && py >= 0 && px <= cameras_[c].width - 1 && py <= cameras_[c].height - 1)) return 0;
    const std::array<float, 3> origin{static_cast<float>(point[0] + epsilon_ * normal[0]),
                                      static_cast<float>(point[1] + epsilon_ * normal[1]),
                                      static_cast<float>(point[2] + epsilon_ * normal[2])};
    packet.add(origin, to_camera, distance - 2 * epsilon_, texel, static_cast<int>(c));
    return 1;
  }

  double texel_spacing(const float* gx, int x, int y) const {
    const std::size_t t = std::size_t(y) * width_ + x;
    double spacing = std::numeric_limits<double>::infinity();
    for (auto [dx, dy] : {std::pair{1, 0}, {0, 1}, {-1, 0}, {0, -1}}) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
      const std::size_t n = std::size_t(ny) * width_ + nx;
      if (raster_.texel_triangle[n] < 0) continue;
      double d2 = 0;
      for (int i = 0; i < 3; ++i)
        d2 += double(gx[i * plane_ + n] - gx[i * plane_ + t]) * (gx[i * plane_ + n] - gx[i * plane_ + t]);
      if (d2 > 0) spacing = std::min(spacing, std::sqrt(d2));
    }
    return spacing;
  }

  // Whether every mapped texel within `radius` (and next to the texel) sees camera c.
  bool clean_view(int x, int y, std::size_t c, int radius) const {
    for (int step : {1, radius}) {
      for (int oy = -step; oy <= step; oy += step) {
        for (int ox = -step; ox <= step; ox += step) {
          const int nx = x + ox, ny = y + oy;
          if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
          const std::size_t n = std::size_t(ny) * width_ + nx;
          if (raster_.texel_triangle[n] >= 0 && !(visible_[n] & (1u << c))) return false;
        }
      }
      if (radius == 1) break;
    }
    return true;
  }

  // The views to blend at (x, y), best first: the clean ones, or every one that sees it.
  void views_at(const ProjectedFrame& frame, int x, int y, std::vector<Candidate>& candidates,
                std::vector<Candidate>& fallback) const {
    const std::size_t texel = std::size_t(y) * width_ + x;
    const float* gx = frame.geometry.plane(0);
    const float* nd = frame.normal.data();
    const Vec3d point{gx[texel], gx[plane_ + texel], gx[2 * plane_ + texel]};
    const Vec3d normal{nd[texel], nd[plane_ + texel], nd[2 * plane_ + texel]};
    const double spacing = texel_spacing(gx, x, y);
    candidates.clear(), fallback.clear();
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      if (!(visible_[texel] & (1u << c))) continue;
      const Vec3d d{centres_[c][0] - point[0], centres_[c][1] - point[1], centres_[c][2] - point[2]};
      const double distance = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      const double cosine = (normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2]) / distance;
      double px, py;
      cameras_[c].project(point, px, py);
      const Candidate candidate{static_cast<int>(c), view_rank(cosine, options_.weight_power), px, py};
      fallback.push_back(candidate);
      // The footprint: one pixel at this distance, stretched by 1 / cos along the slope.
      const double footprint = distance / (std::min(cameras_[c].fx, cameras_[c].fy) * cosine);
      const int radius =
          std::isfinite(spacing) ? std::clamp(static_cast<int>(std::ceil(footprint / spacing)), 1, 8) : 1;
      if (clean_view(x, y, c, radius)) candidates.push_back(candidate);
    }
    if (candidates.empty()) candidates.swap(fallback);
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
      return a.rank > b.rank || (a.rank == b.rank && a.camera < b.camera);
    });
  }

  // The texel's colour from its best views (Unstructured Lumigraph weights w_i = r_i − r_(k+1); equal
  // ranks fall back to r_i); 1 when some view gave a sample, else 0 (best_camera −1).
  int blend_texel(ProjectedFrame& frame, std::size_t texel, const std::vector<Candidate>& candidates,
                  std::vector<float>& sample, std::vector<float>& blended) const {
    const int channels = static_cast<int>(blended.size());
    const std::size_t kept = std::min<std::size_t>(candidates.size(), options_.max_views);
    const double threshold = candidates.size() > kept ? candidates[kept].rank : 0.0;
    double total = 0;
    for (std::size_t i = 0; i < kept; ++i)
      total += candidates[i].rank - threshold;
    const bool tied = !(total > 1e-12 * candidates[0].rank);
    std::fill(blended.begin(), blended.end(), 0.0f);
    double weight_sum = 0;
    int used = 0;
    for (std::size_t i = 0; i < kept; ++i) {
      const double weight = tied ? candidates[i].rank : candidates[i].rank - threshold;
      if (!(weight > 0)) continue;
      if (!detail::sample_bilinear(*images_[candidates[i].camera], candidates[i].pixel_x,
                                   candidates[i].pixel_y, sample.data()))
        continue;
      for (int ch = 0; ch < channels; ++ch)
        blended[ch] += static_cast<float>(weight) * sample[ch];
      weight_sum += weight;
      ++used;
    }
    if (used == 0) {
      frame.views.data()[plane_ + texel] = -1.0f;
      return 0;
    }
    for (int ch = 0; ch < channels; ++ch)
      frame.colour.data()[ch * plane_ + texel] = static_cast<float>(blended[ch] / weight_sum);
    frame.views.data()[texel] = static_cast<float>(used);
    frame.views.data()[plane_ + texel] = static_cast<float>(candidates[0].camera);
    return 1;
  }

  const geometry::Mesh& mesh_;
  const geometry::UvRaster& raster_;
  const std::vector<Camera>& cameras_;
  const std::vector<const image::Map*>& images_;
  const ProjectionOptions& options_;
  const detail::EmbreeScene& scene_;
  const int width_, height_;
  const std::size_t plane_;
  const double epsilon_;
  std::vector<Vec3d> centres_;
  std::vector<std::uint32_t> visible_;
};

}  // namespace

ProjectedFrame project_frame(const geometry::Mesh& mesh, const geometry::UvRaster& raster,
                             const std::vector<Camera>& cameras, const std::vector<const image::Map*>& images,
                             const ProjectionOptions& options) {
  check_inputs(mesh, cameras, images, options);
  check_raster(mesh, raster, options);
  const image::Map* first =
      *std::find_if(images.begin(), images.end(), [](const image::Map* m) { return m; });
  const auto scene_start = std::chrono::steady_clock::now();
  const std::vector<geometry::Vec3> normals = geometry::vertex_normals(mesh);
  const detail::EmbreeScene scene(mesh.positions, detail::fan_triangles(mesh));
  ProjectedFrame frame;
  frame.stats.raster_seconds = 0;
  frame.stats.scene_seconds = seconds_since(scene_start);
  FrameProjector projector(mesh, raster, cameras, images, options, scene);
  projector.allocate(frame, *first);
  const auto project_start = std::chrono::steady_clock::now();
  if (cameras.size() > 32) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("project_frame: {} cameras, at most 32", cameras.size()));
  }
  projector.visibility(frame, normals);
  frame.stats.visibility_seconds = seconds_since(project_start);
  projector.blend(frame, first->channels());
  projector.finish(frame);
  frame.stats.projection_seconds = seconds_since(project_start);
  return frame;
}

image::Map colour_magnitude_irradiance(const ProjectedFrame& frame) {
  const image::Map& colour = frame.colour;
  image::Map irradiance(colour.width(), colour.height(), {"irradiance"}, kNaN);
  irradiance.set_unit(colour.unit());
  const std::size_t plane = colour.pixel_count();
  for (std::size_t i = 0; i < plane; ++i) {
    double sum = 0;
    for (int c = 0; c < colour.channels(); ++c)
      sum += double(colour.data()[c * plane + i]) * colour.data()[c * plane + i];
    irradiance.data()[i] = static_cast<float>(std::sqrt(sum));  // NaN stays NaN
  }
  return irradiance;
}

void write_projected_frame(const ProjectedFrame& frame, const std::vector<image::Map>& extra,
                           const image::Metadata& metadata, const std::filesystem::path& path) {
  std::vector<const image::Map*> parts{&frame.colour};
  const image::Map irradiance = colour_magnitude_irradiance(frame);
  bool step_irradiance = false;
  for (const image::Map& map : extra)
    step_irradiance |= map.find_channel("irradiance") >= 0;
  if (!step_irradiance) parts.push_back(&irradiance);
  parts.push_back(&frame.geometry);
  parts.push_back(&frame.views);
  for (const image::Map& map : extra)
    parts.push_back(&map);
  std::vector<std::string> names;
  for (const image::Map* part : parts) {
    if (part->width() != frame.colour.width() || part->height() != frame.colour.height()) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: a step's map is {} × {}, the frame {} × {}", path.string(), part->width(),
                              part->height(), frame.colour.width(), frame.colour.height()));
    }
    for (const std::string& name : part->channel_names()) {
      if (std::find(names.begin(), names.end(), name) != names.end()) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{}: channel \"{}\" is written twice (a step's map repeats a frame channel)",
                                path.string(), name));
      }
      names.push_back(name);
    }
  }
  image::Map out(frame.colour.width(), frame.colour.height(), names);
  out.set_color_space(frame.colour.color_space());
  const std::size_t plane = out.pixel_count();
  int channel = 0;
  for (const image::Map* part : parts) {
    std::copy(part->data(), part->data() + plane * part->channels(), out.data() + channel * plane);
    channel += part->channels();
  }
  out.metadata() = metadata;
  image::write_map(out, path);
}

namespace {

// The cylindrical layout of a frame's mesh (docs/sessions.md): the head's axes from the first frame
// (cached), this frame aligned to it by ICP; returns the transform to the aligned coordinates.
RigidTransform cylindrical_layout(const Session& session, const SessionFrame& frame,
                                  const SessionProjectionOptions& session_options, ProjectionCache* cache,
                                  geometry::Mesh& mesh) {
  RigidTransform to_axes;
  if (!cache->axes_valid) {
    cache->reference =
        frame.id == session.frames.front().id ? mesh : geometry::read_mesh(session.frames.front().mesh);
    std::vector<Camera> facing;
    for (const Camera& camera : session.cameras) {
      if (session_options.facing_camera.empty() || camera.name == session_options.facing_camera)
        facing.push_back(camera);
    }
    if (facing.empty()) {
      throw Error(ErrorCode::kInvalidArgument, fmt::format("facing camera \"{}\" is not in the camera rig",
                                                           session_options.facing_camera));
    }
    cache->axes = head_axes(cache->reference, facing);
    cache->range = cylindrical_range(cache->reference.positions, cache->axes);
    cache->axes_valid = true;
  }
  RigidTransform to_reference;
  if (frame.id != session.frames.front().id)
    to_reference = rigid_icp(mesh.positions, cache->reference).transform;
  // to_axes = axes ∘ to_reference
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double sum = 0;
      for (int k = 0; k < 3; ++k)
        sum += cache->axes.rotation[r * 3 + k] * to_reference.rotation[k * 3 + c];
      to_axes.rotation[r * 3 + c] = sum;
    }
  }
  to_axes.translation = cache->axes.apply(to_reference.translation);
  mesh = cylindrical_uv_mesh(mesh, to_axes, cache->range);
  return to_axes;
}

// The frame's camera images (null where a camera has none and missing views are allowed).
std::vector<image::Map> frame_images(const Session& session, const SessionFrame& frame,
                                     bool allow_missing_views, std::vector<const image::Map*>& pointers) {
  namespace fs = std::filesystem;
  std::vector<image::Map> images(session.cameras.size());
  pointers.assign(session.cameras.size(), nullptr);
  for (std::size_t c = 0; c < session.cameras.size(); ++c) {
    const auto path = frame.images.find(session.cameras[c].name);
    const bool present = path != frame.images.end() && fs::exists(path->second);
    if (!present) {
      if (allow_missing_views) continue;
      throw Error(
          ErrorCode::kFileNotFound,
          fmt::format("frame {}: camera {} has no image{} (--allow-missing-views projects the others)",
                      frame.id, session.cameras[c].name,
                      path == frame.images.end() ? " in the manifest" : " at " + path->second.string()));
    }
    images[c] = image::read_map(path->second);
    pointers[c] = &images[c];
  }
  return images;
}

// The projection with the cached UV raster (made again when the layout or the size changed).
ProjectedFrame project_cached(const Session& session, const geometry::Mesh& mesh,
                              const std::vector<const image::Map*>& pointers,
                              const ProjectionOptions& options, ProjectionCache* cache) {
  double raster_seconds = 0;
  if (!cache->valid || !same_uv_layout(cache->layout, mesh) || cache->raster.width != options.width ||
      cache->raster.height != options.height) {
    const auto start = std::chrono::steady_clock::now();
    cache->raster = projection_raster(mesh, options);
    cache->layout = mesh;
    cache->valid = true;
    raster_seconds = seconds_since(start);
  }
  ProjectedFrame projected = project_frame(mesh, cache->raster, session.cameras, pointers, options);
  projected.stats.raster_seconds = raster_seconds;
  return projected;
}

// G in the aligned coordinates.
void align_geometry(ProjectedFrame& projected, const RigidTransform& to_axes) {
  const std::size_t plane = projected.geometry.pixel_count();
  float* g = projected.geometry.data();
  for (std::size_t i = 0; i < plane; ++i) {
    if (std::isnan(g[i])) continue;
    const Vec3d p = to_axes.apply({g[i], g[plane + i], g[2 * plane + i]});
    g[i] = static_cast<float>(p[0]), g[plane + i] = static_cast<float>(p[1]),
    g[2 * plane + i] = static_cast<float>(p[2]);
  }
}

image::Metadata projection_metadata(const Session& session, const SessionFrame& frame,
                                    const SessionProjectionOptions& session_options) {
  const ProjectionOptions& options = session_options.projection;
  image::Metadata metadata;
  metadata["perfuse:Session"] = image::MetadataValue::from_string(session.manifest.string());
  metadata["perfuse:Frame"] = image::MetadataValue::from_int(frame.id);
  metadata["perfuse:Version"] = image::MetadataValue::from_string(version_string());
  metadata["perfuse:Blend"] = image::MetadataValue::from_string(
      fmt::format("unstructured lumigraph, k = {}, r = (n.v)^{}", options.max_views, options.weight_power));
  metadata["perfuse:UV"] = image::MetadataValue::from_string(session_options.uv);
  struct stat status {};
  const std::time_t seconds = ::stat(session.manifest.c_str(), &status) == 0 ? status.st_mtime : 0;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char date[32];
  std::strftime(date, sizeof date, "%Y:%m:%d %H:%M:%S", &utc);
  metadata["DateTime"] = image::MetadataValue::from_string(date);
  return metadata;
}

}  // namespace

ProjectionStats project_session_frame(const Session& session, const SessionFrame& frame,
                                      const SessionProjectionOptions& session_options,
                                      const ProjectedFrameStep& step, const std::filesystem::path& target,
                                      ProjectionCache* cache) {
  ProjectionCache local;
  if (!cache) cache = &local;
  geometry::Mesh mesh = geometry::read_mesh(frame.mesh);
  RigidTransform to_axes;
  if (session_options.uv == "cylindrical") {
    to_axes = cylindrical_layout(session, frame, session_options, cache, mesh);
  } else if (session_options.uv != "mesh") {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("uv \"{}\": expected \"mesh\" or \"cylindrical\"", session_options.uv));
  }
  std::vector<const image::Map*> pointers;
  const std::vector<image::Map> images =
      frame_images(session, frame, session_options.allow_missing_views, pointers);
  ProjectedFrame projected = project_cached(session, mesh, pointers, session_options.projection, cache);
  if (session_options.uv == "cylindrical") align_geometry(projected, to_axes);
  if (projected.stats.texels_seen == 0) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("frame {}: no camera sees any texel of mesh {} (is it outside every view, or not in "
                    "the camera rig's coordinates?)",
                    frame.id, frame.mesh.string()));
  }
  const std::vector<image::Map> extra = step ? step(projected) : std::vector<image::Map>{};
  write_projected_frame(projected, extra, projection_metadata(session, frame, session_options), target);
  return projected.stats;
}

}  // namespace perfuse::capture
