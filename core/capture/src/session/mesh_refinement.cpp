// Photometric mesh refinement: NCC along normals, parabola step, mean-curvature-flow blend (docs/science.md
// §5, Eq 7.2–7.5).
#include "perfuse/capture/mesh_refinement.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "embree_scene.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/geometry/vertex_normals.h"
#include "sampling.h"

namespace perfuse::capture {

namespace {

using geometry::Vec3;

double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// The red and green planes of a camera image as one two-channel map (for sampling both at once).
image::Map red_green(const image::Map& image, const RefinementOptions& options, const std::string& camera) {
  const int red = image.find_channel(options.red), green = image.find_channel(options.green);
  if (red < 0 || green < 0) {
    throw Error(ErrorCode::kChannelNotFound,
                fmt::format("refine_mesh: camera \"{}\": image has no channel \"{}\" or \"{}\"", camera,
                            options.red, options.green));
  }
  return image.select_channels({image.channel_names()[red], image.channel_names()[green]});
}

// NCC (Eq 7.2) of two sample sets, per channel, averaged over the channels; 0 when one is constant.
double ncc(const std::vector<float>& a, const std::vector<float>& b, int channels) {
  const std::size_t n = a.size() / channels;
  double total = 0;
  for (int c = 0; c < channels; ++c) {
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < n; ++i)
      ma += a[i * channels + c], mb += b[i * channels + c];
    ma /= n, mb /= n;
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double da = a[i * channels + c] - ma, db = b[i * channels + c] - mb;
      sab += da * db, saa += da * da, sbb += db * db;
    }
    total += saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
  }
  return total / channels;
}

void check_refinement_inputs(const std::vector<Camera>& cameras, const std::vector<const image::Map*>& images,
                             const RefinementOptions& options) {
  if (images.size() != cameras.size()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("refine_mesh: {} images for {} cameras", images.size(), cameras.size()));
  }
  if (options.patch_size < 3 || options.patch_size % 2 == 0 || !(options.step > 0) ||
      !(options.smoothing > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                "refine_mesh: patch_size must be odd and >= 3, step and smoothing > 0");
  }
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    if (!images[c])
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("refine_mesh: camera \"{}\" has no image", cameras[c].name));
    if (images[c]->width() != cameras[c].width || images[c]->height() != cameras[c].height) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("refine_mesh: camera \"{}\": image is {} × {}, its calibration says {} × {}",
                              cameras[c].name, images[c]->width(), images[c]->height(), cameras[c].width,
                              cameras[c].height));
    }
  }
}

// One-ring neighbours for the umbrella Laplacian.
std::vector<std::set<int>> one_rings(const geometry::Mesh& mesh) {
  std::vector<std::set<int>> neighbours(mesh.vertex_count());
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int size = mesh.face_size(f);
    for (int k = 0; k < size; ++k) {
      const int a = mesh.vertex(f, k), b = mesh.vertex(f, (k + 1) % size);
      neighbours[a].insert(b), neighbours[b].insert(a);
    }
  }
  return neighbours;
}

// The refinement of one iteration's positions, vertex by vertex.
class Refiner {
 public:
  Refiner(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
          const std::vector<const image::Map*>& images, const RefinementOptions& options)
      : cameras_(cameras), options_(options), neighbours_(one_rings(mesh)), half_(options.patch_size / 2) {
    for (std::size_t c = 0; c < cameras.size(); ++c)
      planes_.push_back(red_green(*images[c], options, cameras[c].name));
    for (const Camera& camera : cameras)
      centres_.push_back(camera.centre());
  }

  // Vertex v's next position from `positions` (its normal n): the photometric step blended with the
  // curvature flow where two cameras or more see it (photometric = true), else where it is.
  // Per-thread sample buffers (reused from vertex to vertex, as the loop ran before it was split).
  struct Buffers {
    std::vector<float> primary, other;
    std::vector<Vec3d> rays;
  };

  Vec3 refine_vertex(int v, const std::vector<Vec3>& positions, const Vec3& n,
                     const detail::EmbreeScene& scene, Buffers& buffers, bool& photometric) const {
    const Vec3& x = positions[v];
    photometric = false;
    const std::vector<std::pair<double, int>> seeing = cameras_seeing(x, n, scene);
    if (seeing.size() < 2) return x;  // no photometric evidence: the vertex stays
    double error[3];
    if (!patch_errors(x, n, seeing, buffers, error)) return x;
    // Eq 7.3: the parabola through (−δ, ε−), (0, ε0), (+δ, ε+).
    const double curvature = error[0] - 2 * error[1] + error[2];
    double delta;
    if (error[1] <= error[0] && error[1] <= error[2] && curvature > 0) {
      delta = 0.5 * options_.step * (error[0] - error[2]) / curvature;
    } else {
      delta = error[0] < error[2] ? -options_.step : options_.step;
    }
    const Vec3 photometric_point{x[0] + delta * n[0], x[1] + delta * n[1], x[2] + delta * n[2]};
    const Vec3 smooth = smoothed(v, positions, n);
    const double wp = std::max(curvature, 0.0), ws = options_.smoothing;  // Eq 7.4–7.5
    Vec3 refined;
    for (int i = 0; i < 3; ++i)
      refined[i] = (wp * photometric_point[i] + ws * smooth[i]) / (wp + ws);
    photometric = true;
    return refined;
  }

 private:
  // Mean-curvature-flow step: the normal part of the umbrella Laplacian.
  Vec3 smoothed(int v, const std::vector<Vec3>& positions, const Vec3& n) const {
    const Vec3& x = positions[v];
    Vec3 smooth = x;
    if (neighbours_[v].empty()) return smooth;
    Vec3 mean{0, 0, 0};
    for (int u : neighbours_[v])
      for (int i = 0; i < 3; ++i)
        mean[i] += positions[u][i] / neighbours_[v].size();
    const double along = dot({mean[0] - x[0], mean[1] - x[1], mean[2] - x[2]}, n);
    for (int i = 0; i < 3; ++i)
      smooth[i] = x[i] + options_.flow_lambda * along * n[i];
    return smooth;
  }

  // Cameras that see the vertex (facing it, its patch inside the image, not occluded), most face-on first.
  std::vector<std::pair<double, int>> cameras_seeing(const Vec3& x, const Vec3& n,
                                                     const detail::EmbreeScene& scene) const {
    std::vector<std::pair<double, int>> seeing;
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      Vec3 to{centres_[c][0] - x[0], centres_[c][1] - x[1], centres_[c][2] - x[2]};
      const double distance = std::sqrt(dot(to, to));
      for (double& t : to)
        t /= distance;
      const double cosine = dot(to, n);
      if (!(cosine > options_.min_cosine)) continue;
      double px, py;
      if (!cameras_[c].project(x, px, py) || px < half_ || py < half_ || px > cameras_[c].width - 1 - half_ ||
          py > cameras_[c].height - 1 - half_)
        continue;
      const float eps = static_cast<float>(1e-4 * distance);
      if (scene.occluded({float(x[0] + eps * n[0]), float(x[1] + eps * n[1]), float(x[2] + eps * n[2])},
                         {float(to[0]), float(to[1]), float(to[2])}, 0.0f, float(distance) - 2 * eps))
        continue;
      seeing.push_back({cosine, static_cast<int>(c)});
    }
    std::sort(seeing.rbegin(), seeing.rend());
    return seeing;
  }

  // ε (Eq 7.2) at the offsets −step, 0, +step along the normal: the primary camera's patch, carried
  // through the plane at that offset into each other camera, compared by NCC. False when no other camera
  // holds the whole patch at some offset.
  bool patch_errors(const Vec3& x, const Vec3& n, const std::vector<std::pair<double, int>>& seeing,
                    Buffers& buffers, double error[3]) const {
    const Camera& primary = cameras_[seeing[0].second];
    double px, py;
    primary.project(x, px, py);
    const int cx = static_cast<int>(std::lround(px)), cy = static_cast<int>(std::lround(py));
    std::vector<float>& primary_samples = buffers.primary;
    std::vector<float>& other_samples = buffers.other;
    std::vector<Vec3d>& rays = buffers.rays;
    primary_samples.clear(), rays.clear();
    for (int j = -half_; j <= half_; ++j) {
      for (int i = -half_; i <= half_; ++i) {
        float value[2];
        detail::sample_bilinear(planes_[seeing[0].second], cx + i, cy + j, value);
        primary_samples.push_back(value[0]), primary_samples.push_back(value[1]);
        rays.push_back(primary.pixel_ray(cx + i, cy + j));
      }
    }
    const Vec3d& origin = centres_[seeing[0].second];
    for (int k = 0; k < 3; ++k) {
      const double d = (k - 1) * options_.step;
      const Vec3 plane_point{x[0] + d * n[0], x[1] + d * n[1], x[2] + d * n[2]};
      double sum = 0;
      int used = 0;
      for (std::size_t s = 1; s < seeing.size(); ++s) {
        if (!carried_patch(rays, origin, plane_point, n, seeing[s].second, other_samples)) continue;
        sum += 0.5 * (1.0 - std::abs(ncc(primary_samples, other_samples, 2)));  // ε, Eq 7.2
        ++used;
      }
      if (used == 0) return false;
      error[k] = sum / used;
    }
    return true;
  }

  // The primary's patch rays met with the plane through plane_point (normal n), sampled in camera c.
  bool carried_patch(const std::vector<Vec3d>& rays, const Vec3d& origin, const Vec3& plane_point,
                     const Vec3& n, int c, std::vector<float>& samples) const {
    samples.clear();
    for (const Vec3d& ray : rays) {
      const double denominator = dot(ray, n);
      if (std::abs(denominator) < 1e-9) return false;
      const double t =
          dot({plane_point[0] - origin[0], plane_point[1] - origin[1], plane_point[2] - origin[2]}, n) /
          denominator;
      const Vec3 p{origin[0] + t * ray[0], origin[1] + t * ray[1], origin[2] + t * ray[2]};
      double qx, qy;
      float value[2];
      if (!cameras_[c].project(p, qx, qy) || !detail::sample_bilinear(planes_[c], qx, qy, value))
        return false;
      samples.push_back(value[0]), samples.push_back(value[1]);
    }
    return true;
  }

  const std::vector<Camera>& cameras_;
  const RefinementOptions& options_;
  const std::vector<std::set<int>> neighbours_;
  const int half_;
  std::vector<image::Map> planes_;
  std::vector<Vec3d> centres_;
};

}  // namespace

RefinementResult refine_mesh(const geometry::Mesh& mesh, const std::vector<Camera>& cameras,
                             const std::vector<const image::Map*>& images, const RefinementOptions& options) {
  check_refinement_inputs(cameras, images, options);
  const Refiner refiner(mesh, cameras, images, options);
  const auto triangles = detail::fan_triangles(mesh);
  RefinementResult result;
  result.positions = mesh.positions;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const std::vector<Vec3> normals = geometry::vertex_normals(mesh, result.positions);
    const detail::EmbreeScene scene(result.positions, triangles);
    std::vector<Vec3> next(result.positions.size());
    std::vector<double> movement(result.positions.size(), 0.0);
    std::vector<int> photometric(result.positions.size(), 0);
    parallel_chunks(mesh.vertex_count(), 64, options.nthreads, [&](int begin, int end) {
      Refiner::Buffers buffers;
      for (int v = begin; v < end; ++v) {
        bool moved_photometrically = false;
        next[v] =
            refiner.refine_vertex(v, result.positions, normals[v], scene, buffers, moved_photometrically);
        photometric[v] = moved_photometrically;
        const Vec3& x = result.positions[v];
        const Vec3 moved{next[v][0] - x[0], next[v][1] - x[1], next[v][2] - x[2]};
        movement[v] = std::sqrt(dot(moved, moved));
      }
    });
    // The mean over the vertices with photometric evidence (the others do not move).
    double mean = 0;
    int moving = 0;
    for (std::size_t v = 0; v < movement.size(); ++v) {
      if (photometric[v]) mean += movement[v], ++moving;
    }
    mean = moving ? mean / moving : 0.0;
    result.positions = std::move(next);
    result.mean_movement.push_back(mean);
    result.iterations = iteration + 1;
    result.photometric = photometric;
    result.photometric_vertices = 0;
    for (int p : photometric)
      result.photometric_vertices += p;
    if (mean < options.stop_movement) break;
  }
  return result;
}

}  // namespace perfuse::capture
