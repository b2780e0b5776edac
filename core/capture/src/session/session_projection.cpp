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

ProjectedFrame project_frame(const geometry::Mesh& mesh, const geometry::UvRaster& raster,
                             const std::vector<Camera>& cameras, const std::vector<const image::Map*>& images,
                             const ProjectionOptions& options) {
  check_inputs(mesh, cameras, images, options);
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
  const image::Map* first =
      *std::find_if(images.begin(), images.end(), [](const image::Map* m) { return m; });
  const int channels = first->channels();
  const int width = options.width, height = options.height;
  const double raster_seconds = 0;
  const auto scene_start = std::chrono::steady_clock::now();
  const std::vector<geometry::Vec3> normals = geometry::vertex_normals(mesh);
  const detail::EmbreeScene scene(mesh.positions, detail::fan_triangles(mesh));
  const double scene_seconds = seconds_since(scene_start);

  ProjectedFrame frame;
  frame.colour = image::Map(width, height, first->channel_names(), kNaN);
  frame.colour.set_color_space(first->color_space());
  frame.colour.set_unit(first->unit());
  frame.geometry = image::Map(width, height, {"X", "Y", "Z"}, kNaN);
  frame.normal = image::Map(width, height, {"NX", "NY", "NZ"}, kNaN);
  frame.views = image::Map(width, height, {"views", "best_camera"}, 0.0f);
  frame.stats.raster_seconds = raster_seconds;
  frame.stats.scene_seconds = scene_seconds;

  // Offset of ray origins along the normal, against self-intersection: 1e-5 of the mesh's size.
  geometry::Vec3 low{1e300, 1e300, 1e300}, high{-1e300, -1e300, -1e300};
  for (const auto& p : mesh.positions) {
    for (int k = 0; k < 3; ++k)
      low[k] = std::min(low[k], p[k]), high[k] = std::max(high[k], p[k]);
  }
  const double epsilon =
      1e-5 * std::sqrt((high[0] - low[0]) * (high[0] - low[0]) + (high[1] - low[1]) * (high[1] - low[1]) +
                       (high[2] - low[2]) * (high[2] - low[2]));
  std::vector<Vec3d> centres;
  for (const Camera& camera : cameras)
    centres.push_back(camera.centre());

  const auto project_start = std::chrono::steady_clock::now();
  if (cameras.size() > 32) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("project_frame: {} cameras, at most 32", cameras.size()));
  }
  const std::size_t plane = std::size_t(width) * height;
  // Pass 1: surface point, normal and, per camera, one visibility bit (faces it, inside its image, not
  // occluded).
  std::vector<std::uint32_t> visible(plane, 0);
  std::atomic<std::int64_t> texels{0}, seen{0}, rays{0};
  parallel_chunks(height, 4, options.nthreads, [&](int row_begin, int row_end) {
    std::int64_t local_texels = 0, local_rays = 0;
    // Occlusion rays go to Embree eight at a time (rtcOccluded8: 1.2–1.5 × the single-ray rate on a
    // head, bench/session_bench.cpp); each lane's answer does not depend on the others.
    RTCRay8 packet{};
    int packet_size = 0, valid[8];
    std::size_t packet_texel[8];
    int packet_camera[8];
    auto flush = [&] {
      if (packet_size == 0) return;
      for (int i = 0; i < 8; ++i)
        valid[i] = i < packet_size ? -1 : 0;
      bool occluded[8];
      scene.occluded8(packet, valid, occluded);
      for (int i = 0; i < packet_size; ++i) {
        if (!occluded[i]) visible[packet_texel[i]] |= 1u << packet_camera[i];
      }
      packet_size = 0;
    };
    for (int y = row_begin; y < row_end; ++y) {
      for (int x = 0; x < width; ++x) {
        const std::size_t texel = std::size_t(y) * width + x;
        const int triangle = raster.texel_triangle[texel];
        if (triangle < 0) continue;
        ++local_texels;
        const auto& corners = raster.triangle_vertices[triangle];
        const auto& b = raster.texel_barycentric[texel];
        Vec3d point{0, 0, 0}, normal{0, 0, 0};
        for (int k = 0; k < 3; ++k) {
          for (int i = 0; i < 3; ++i) {
            point[i] += b[k] * mesh.positions[corners[k]][i];
            normal[i] += b[k] * normals[corners[k]][i];
          }
        }
        const double length =
            std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
        if (length > 0) normal = {normal[0] / length, normal[1] / length, normal[2] / length};
        for (int i = 0; i < 3; ++i) {
          frame.geometry.data()[i * plane + texel] = static_cast<float>(point[i]);
          frame.normal.data()[i * plane + texel] = static_cast<float>(normal[i]);
        }
        for (std::size_t c = 0; c < cameras.size(); ++c) {
          if (!images[c]) continue;
          Vec3d to_camera{centres[c][0] - point[0], centres[c][1] - point[1], centres[c][2] - point[2]};
          const double distance = std::sqrt(to_camera[0] * to_camera[0] + to_camera[1] * to_camera[1] +
                                            to_camera[2] * to_camera[2]);
          for (double& v : to_camera)
            v /= distance;
          const double cosine =
              normal[0] * to_camera[0] + normal[1] * to_camera[1] + normal[2] * to_camera[2];
          if (!(cosine > options.min_cosine)) continue;
          double px, py;
          if (!cameras[c].project(point, px, py)) continue;
          if (!(px >= 0 && py >= 0 && px <= cameras[c].width - 1 && py <= cameras[c].height - 1)) continue;
          const std::array<float, 3> origin{static_cast<float>(point[0] + epsilon * normal[0]),
                                            static_cast<float>(point[1] + epsilon * normal[1]),
                                            static_cast<float>(point[2] + epsilon * normal[2])};
          ++local_rays;
          const int lane = packet_size++;
          packet.org_x[lane] = origin[0], packet.org_y[lane] = origin[1], packet.org_z[lane] = origin[2];
          packet.dir_x[lane] = static_cast<float>(to_camera[0]);
          packet.dir_y[lane] = static_cast<float>(to_camera[1]);
          packet.dir_z[lane] = static_cast<float>(to_camera[2]);
          packet.tnear[lane] = 0.0f, packet.tfar[lane] = static_cast<float>(distance - 2 * epsilon);
          packet.time[lane] = 0.0f, packet.mask[lane] = ~0u, packet.id[lane] = 0, packet.flags[lane] = 0;
          packet_texel[lane] = texel, packet_camera[lane] = static_cast<int>(c);
          if (packet_size == 8) flush();
        }
      }
    }
    flush();
    texels += local_texels, rays += local_rays;
  });

  const double visibility_seconds = seconds_since(project_start);
  // Pass 2: blend. A view is clean at a texel when every texel within its image footprint (one image
  // pixel on the surface, in texels) sees it too: next to a silhouette or an occlusion boundary the
  // bilinear sample would take in the background or the occluder. Clean views are blended; a texel
  // without one falls back to the views that see it.
  const float* gx = frame.geometry.plane(0);
  auto texel_spacing = [&](int x, int y) {
    const std::size_t t = std::size_t(y) * width + x;
    double spacing = std::numeric_limits<double>::infinity();
    for (auto [dx, dy] : {std::pair{1, 0}, {0, 1}, {-1, 0}, {0, -1}}) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= width || ny >= height) continue;
      const std::size_t n = std::size_t(ny) * width + nx;
      if (raster.texel_triangle[n] < 0) continue;
      double d2 = 0;
      for (int i = 0; i < 3; ++i)
        d2 += double(gx[i * plane + n] - gx[i * plane + t]) * (gx[i * plane + n] - gx[i * plane + t]);
      if (d2 > 0) spacing = std::min(spacing, std::sqrt(d2));
    }
    return spacing;
  };
  parallel_chunks(height, 4, options.nthreads, [&](int row_begin, int row_end) {
    std::vector<Candidate> candidates, fallback;
    std::vector<float> sample(channels), blended(channels);
    std::int64_t local_seen = 0;
    for (int y = row_begin; y < row_end; ++y) {
      for (int x = 0; x < width; ++x) {
        const std::size_t texel = std::size_t(y) * width + x;
        if (raster.texel_triangle[texel] < 0) continue;
        const std::uint32_t bits = visible[texel];
        if (bits == 0) {
          frame.views.data()[plane + texel] = -1.0f;
          continue;
        }
        const Vec3d point{gx[texel], gx[plane + texel], gx[2 * plane + texel]};
        const Vec3d normal{frame.normal.data()[texel], frame.normal.data()[plane + texel],
                           frame.normal.data()[2 * plane + texel]};
        const double spacing = texel_spacing(x, y);
        candidates.clear(), fallback.clear();
        for (std::size_t c = 0; c < cameras.size(); ++c) {
          if (!(bits & (1u << c))) continue;
          const Vec3d d{centres[c][0] - point[0], centres[c][1] - point[1], centres[c][2] - point[2]};
          const double distance = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
          const double cosine = (normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2]) / distance;
          double px, py;
          cameras[c].project(point, px, py);
          const Candidate candidate{static_cast<int>(c), view_rank(cosine, options.weight_power), px, py};
          fallback.push_back(candidate);
          // The footprint: one pixel at this distance, stretched by 1 / cos along the slope.
          const double footprint = distance / (std::min(cameras[c].fx, cameras[c].fy) * cosine);
          const int radius =
              std::isfinite(spacing) ? std::clamp(static_cast<int>(std::ceil(footprint / spacing)), 1, 8) : 1;
          bool clean = true;
          for (int step : {1, radius}) {
            for (int oy = -step; oy <= step && clean; oy += step) {
              for (int ox = -step; ox <= step && clean; ox += step) {
                const int nx = x + ox, ny = y + oy;
                if (nx < 0 || ny < 0 || nx >= width || ny >= height) continue;
                const std::size_t n = std::size_t(ny) * width + nx;
                if (raster.texel_triangle[n] >= 0 && !(visible[n] & (1u << c))) clean = false;
              }
            }
            if (radius == 1) break;
          }
          if (clean) candidates.push_back(candidate);
        }
        if (candidates.empty()) candidates.swap(fallback);
        std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
          return a.rank > b.rank || (a.rank == b.rank && a.camera < b.camera);
        });
        const std::size_t kept = std::min<std::size_t>(candidates.size(), options.max_views);
        const double threshold = candidates.size() > kept ? candidates[kept].rank : 0.0;
        // Unstructured Lumigraph weights w_i = r_i − r_(k+1); equal ranks fall back to r_i.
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
          if (!detail::sample_bilinear(*images[candidates[i].camera], candidates[i].pixel_x,
                                       candidates[i].pixel_y, sample.data()))
            continue;
          for (int ch = 0; ch < channels; ++ch)
            blended[ch] += static_cast<float>(weight) * sample[ch];
          weight_sum += weight;
          ++used;
        }
        if (used == 0) {
          frame.views.data()[plane + texel] = -1.0f;
          continue;
        }
        ++local_seen;
        for (int ch = 0; ch < channels; ++ch)
          frame.colour.data()[ch * plane + texel] = static_cast<float>(blended[ch] / weight_sum);
        frame.views.data()[texel] = static_cast<float>(used);
        frame.views.data()[plane + texel] = static_cast<float>(candidates[0].camera);
      }
    }
    seen += local_seen;
  });
  // Texels no surface maps to: best_camera −1 as well.
  for (std::size_t texel = 0; texel < plane; ++texel) {
    if (raster.texel_triangle[texel] < 0) frame.views.data()[plane + texel] = -1.0f;
  }
  frame.stats.texels = texels, frame.stats.texels_seen = seen, frame.stats.rays = rays;
  frame.stats.camera_texels.assign(cameras.size(), 0);
  for (std::uint32_t bits : visible) {
    for (std::size_t c = 0; c < cameras.size(); ++c)
      frame.stats.camera_texels[c] += (bits >> c) & 1u;
  }
  frame.stats.projection_seconds = seconds_since(project_start);
  frame.stats.visibility_seconds = visibility_seconds;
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

ProjectionStats project_session_frame(const Session& session, const SessionFrame& frame,
                                      const SessionProjectionOptions& session_options,
                                      const ProjectedFrameStep& step, const std::filesystem::path& target,
                                      ProjectionCache* cache) {
  namespace fs = std::filesystem;
  const ProjectionOptions& options = session_options.projection;
  const bool allow_missing_views = session_options.allow_missing_views;
  ProjectionCache local;
  if (!cache) cache = &local;
  geometry::Mesh mesh = geometry::read_mesh(frame.mesh);
  RigidTransform to_axes;
  if (session_options.uv == "cylindrical") {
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
  } else if (session_options.uv != "mesh") {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("uv \"{}\": expected \"mesh\" or \"cylindrical\"", session_options.uv));
  }
  std::vector<image::Map> images(session.cameras.size());
  std::vector<const image::Map*> pointers(session.cameras.size(), nullptr);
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
  ProjectedFrame projected;
  {
    double raster_seconds = 0;
    if (!cache->valid || !same_uv_layout(cache->layout, mesh) || cache->raster.width != options.width ||
        cache->raster.height != options.height) {
      const auto start = std::chrono::steady_clock::now();
      cache->raster = projection_raster(mesh, options);
      cache->layout = mesh;
      cache->valid = true;
      raster_seconds = seconds_since(start);
    }
    projected = project_frame(mesh, cache->raster, session.cameras, pointers, options);
    projected.stats.raster_seconds = raster_seconds;
  }
  if (session_options.uv == "cylindrical") {
    // G in the aligned coordinates.
    const std::size_t plane = projected.geometry.pixel_count();
    float* g = projected.geometry.data();
    for (std::size_t i = 0; i < plane; ++i) {
      if (std::isnan(g[i])) continue;
      const Vec3d p = to_axes.apply({g[i], g[plane + i], g[2 * plane + i]});
      g[i] = static_cast<float>(p[0]), g[plane + i] = static_cast<float>(p[1]),
      g[2 * plane + i] = static_cast<float>(p[2]);
    }
  }
  if (projected.stats.texels_seen == 0) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("frame {}: no camera sees any texel of mesh {} (is it outside every view, or not in "
                    "the camera rig's coordinates?)",
                    frame.id, frame.mesh.string()));
  }
  const std::vector<image::Map> extra = step ? step(projected) : std::vector<image::Map>{};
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
  write_projected_frame(projected, extra, metadata, target);
  return projected.stats;
}

}  // namespace perfuse::capture
