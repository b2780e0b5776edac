// A synthetic capture session rendered with Embree from calibrated, distorting cameras (docs/science.md §5).
#include "perfuse/capture/session_simulation.h"

#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "embree_scene.h"
#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/geometry/write_mesh.h"
#include "perfuse/image/io.h"

namespace perfuse::capture {

namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3d normalised(const Vec3d& a) {
  const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  return {a[0] / n, a[1] / n, a[2] / n};
}

Mat3d axis_angle(Vec3d axis, double radians) {
  axis = normalised(axis);
  const double c = std::cos(radians), s = std::sin(radians), t = 1 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {t * x * x + c,     t * x * y - s * z, t * x * z + s * y, t * x * y + s * z, t * y * y + c,
          t * y * z - s * x, t * x * z - s * y, t * y * z + s * x, t * z * z + c};
}

// The surface of the neutral head: a bumpy ellipsoid over (θ from +y, φ about y).
geometry::Vec3 head_point(double theta, double phi) {
  const double radius =
      10.0 * (1.0 + 0.08 * std::sin(3 * phi) * std::sin(2 * theta) + 0.05 * std::cos(theta));
  return {radius * std::sin(theta) * std::sin(phi), 1.25 * radius * std::cos(theta),
          radius * std::sin(theta) * std::cos(phi)};
}

}  // namespace

Vec3d RigidTransform::apply(const Vec3d& p) const {
  const Mat3d& r = rotation;
  return {r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + translation[0],
          r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + translation[1],
          r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + translation[2]};
}

std::array<float, 3> simulation_texture(double u, double v) {
  const double a = 2 * kPi * u, b = kPi * v;
  return {static_cast<float>(0.5 + 0.25 * std::sin(4 * a) * std::sin(3 * b) + 0.1 * std::cos(a)),
          static_cast<float>(0.5 + 0.3 * std::cos(6 * a + 2 * b) * std::sin(b)),
          static_cast<float>(0.45 + 0.2 * std::sin(2 * a) * std::cos(5 * b) + 0.1 * std::sin(b))};
}

image::Map simulation_texture_map(int width, int height) {
  image::Map map(width, height, {"R", "G", "B"});
  map.set_color_space("Linear Rec.709");
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const auto rgb = simulation_texture((x + 0.5) / width, 1.0 - (y + 0.5) / height);
      for (int c = 0; c < 3; ++c)
        map.at(x, y, c) = rgb[c];
    }
  }
  return map;
}

geometry::Mesh simulation_mesh(int segments) {
  if (segments < 8) throw Error(ErrorCode::kInvalidArgument, "simulation mesh: segments must be >= 8");
  const int rings = segments / 2;
  geometry::Mesh mesh;
  // Vertices: the north pole, rings 1 … rings − 1 of `segments` vertices each, the south pole.
  mesh.positions.push_back(head_point(0, 0));
  for (int j = 1; j < rings; ++j) {
    for (int i = 0; i < segments; ++i)
      mesh.positions.push_back(head_point(kPi * j / rings, 2 * kPi * i / segments));
  }
  mesh.positions.push_back(head_point(kPi, 0));
  const int south = mesh.vertex_count() - 1;
  auto ring_vertex = [&](int j, int i) { return 1 + (j - 1) * segments + (i % segments); };
  // UVs: a (segments + 1) × (rings + 1) grid, so the seam u = 0 | 1 has two UV indices per vertex.
  for (int j = 0; j <= rings; ++j) {
    for (int i = 0; i <= segments; ++i)
      mesh.uvs.push_back({double(i) / segments, 1.0 - double(j) / rings});
  }
  auto uv = [&](int j, int i) { return j * (segments + 1) + i; };
  for (int i = 0; i < segments; ++i) {
    // Pole triangles use the UV of their own column at the pole (a degenerate UV edge there is fine).
    mesh.add_face({0, ring_vertex(1, i), ring_vertex(1, i + 1)}, {uv(0, i), uv(1, i), uv(1, i + 1)});
    mesh.add_face({south, ring_vertex(rings - 1, i + 1), ring_vertex(rings - 1, i)},
                  {uv(rings, i), uv(rings - 1, i + 1), uv(rings - 1, i)});
    for (int j = 1; j + 1 < rings; ++j) {
      mesh.add_face(
          {ring_vertex(j, i), ring_vertex(j + 1, i), ring_vertex(j + 1, i + 1), ring_vertex(j, i + 1)},
          {uv(j, i), uv(j + 1, i), uv(j + 1, i + 1), uv(j, i + 1)});
    }
  }
  // Counter-clockwise seen from outside: check one quad and flip every face if it points in.
  const auto& a = mesh.positions[ring_vertex(rings / 2, 0)];
  const auto& b = mesh.positions[ring_vertex(rings / 2 + 1, 0)];
  const auto& c = mesh.positions[ring_vertex(rings / 2 + 1, 1)];
  const Vec3d n = cross({b[0] - a[0], b[1] - a[1], b[2] - a[2]}, {c[0] - a[0], c[1] - a[1], c[2] - a[2]});
  if (n[0] * a[0] + n[1] * a[1] + n[2] * a[2] < 0) {
    geometry::Mesh flipped = mesh;
    flipped.face_offsets = {0};
    flipped.face_vertices.clear();
    flipped.face_uvs.clear();
    for (int f = 0; f < mesh.face_count(); ++f) {
      std::vector<int> vertices, uvs;
      for (int k = mesh.face_size(f) - 1; k >= 0; --k) {
        vertices.push_back(mesh.vertex(f, k));
        uvs.push_back(mesh.face_uvs[mesh.corner(f, k)]);
      }
      flipped.add_face(vertices, uvs);
    }
    return flipped;
  }
  return mesh;
}

std::vector<Camera> simulation_cameras(const SessionSimulationOptions& options) {
  std::vector<Camera> cameras;
  const double distance = 45.0;
  for (int k = 0; k < options.cameras; ++k) {
    const double azimuth = 2 * kPi * (k + 0.125) / options.cameras;
    const double elevation = (k % 2 == 0 ? 12.0 : -12.0) * kPi / 180;
    const Vec3d centre{distance * std::cos(elevation) * std::sin(azimuth), distance * std::sin(elevation),
                       distance * std::cos(elevation) * std::cos(azimuth)};
    const Vec3d forward = normalised({-centre[0], -centre[1], -centre[2]});
    const Vec3d right = normalised(cross(forward, {0, 1, 0}));
    const Vec3d down = cross(forward, right);
    Camera camera;
    camera.name = fmt::format("cam{}", k);
    camera.width = options.image_width, camera.height = options.image_height;
    camera.fx = camera.fy = 1.8 * options.image_height;
    camera.cx = 0.5 * (options.image_width - 1) + 0.013 * options.image_width;
    camera.cy = 0.5 * (options.image_height - 1) - 0.011 * options.image_height;
    camera.k1 = options.k1, camera.k2 = options.k2;
    camera.rotation = {right[0], right[1],   right[2],   down[0],   down[1],
                       down[2],  forward[0], forward[1], forward[2]};
    const Mat3d& r = camera.rotation;
    for (int i = 0; i < 3; ++i)
      camera.translation[i] = -(r[3 * i] * centre[0] + r[3 * i + 1] * centre[1] + r[3 * i + 2] * centre[2]);
    cameras.push_back(camera);
  }
  return cameras;
}

RigidTransform simulation_frame_transform(int frame, const SessionSimulationOptions& options) {
  RigidTransform transform;
  transform.rotation = axis_angle({0.2, 1.0, 0.3}, frame * options.degrees_per_frame * kPi / 180);
  transform.translation = {frame * options.shift_per_frame, -0.6 * frame * options.shift_per_frame,
                           0.4 * frame * options.shift_per_frame};
  return transform;
}

image::Map render_textured_view(const geometry::Mesh& mesh, const Camera& camera, int nthreads,
                                const TextureFunction& texture) {
  if (!mesh.has_uvs()) throw Error(ErrorCode::kInvalidArgument, "render_textured_view: the mesh has no UVs");
  std::vector<std::array<int, 3>> triangles, triangle_uvs;
  for (int f = 0; f < mesh.face_count(); ++f) {
    for (int k = 1; k + 1 < mesh.face_size(f); ++k) {
      triangles.push_back({mesh.vertex(f, 0), mesh.vertex(f, k), mesh.vertex(f, k + 1)});
      triangle_uvs.push_back({mesh.face_uvs[mesh.corner(f, 0)], mesh.face_uvs[mesh.corner(f, k)],
                              mesh.face_uvs[mesh.corner(f, k + 1)]});
    }
  }
  const detail::EmbreeScene scene(mesh.positions, triangles);
  image::Map image(camera.width, camera.height, {"R", "G", "B"});
  image.set_color_space("Linear Rec.709");
  const Vec3d centre = camera.centre();
  const std::array<float, 3> origin{float(centre[0]), float(centre[1]), float(centre[2])};
  parallel_chunks(camera.height, 4, nthreads, [&](int begin, int end) {
    for (int y = begin; y < end; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const Vec3d d = camera.pixel_ray(x, y);
        const detail::RayHit hit =
            scene.intersect(origin, {float(d[0]), float(d[1]), float(d[2])}, 0.0f, 1e30f);
        if (!hit.hit) continue;
        const auto& t = triangle_uvs[hit.triangle];
        const double w0 = 1.0 - hit.u - hit.v;
        const double u = w0 * mesh.uvs[t[0]][0] + hit.u * mesh.uvs[t[1]][0] + hit.v * mesh.uvs[t[2]][0];
        const double v = w0 * mesh.uvs[t[0]][1] + hit.u * mesh.uvs[t[1]][1] + hit.v * mesh.uvs[t[2]][1];
        const auto rgb = texture ? texture(u, v) : simulation_texture(u, v);
        for (int c = 0; c < 3; ++c)
          image.at(x, y, c) = rgb[c];
      }
    }
  });
  return image;
}

Session simulate_session(const fs::path& folder_in, const SessionSimulationOptions& options) {
  if (options.frames < 1 || options.cameras < 1 || options.image_width < 8 || options.image_height < 8 ||
      options.uv_size < 4) {
    throw Error(ErrorCode::kInvalidArgument,
                "simulate_session: frames and cameras must be >= 1, images >= 8 pixels, uv_size >= 4");
  }
  if (options.rig_format != "colmap" && options.rig_format != "opencv") {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("simulate_session: rig format \"{}\", expected colmap or opencv", options.rig_format));
  }
  if (fs::exists(folder_in) && !fs::is_empty(folder_in)) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("{}: exists and is not empty (a simulated session never overwrites files)",
                            folder_in.string()));
  }
  const fs::path folder = fs::absolute(folder_in).lexically_normal();
  fs::create_directories(folder / "meshes");
  Session session;
  session.folder = folder;
  session.manifest = folder / kSessionManifestName;
  session.subject = "synthetic";
  session.uv_width = session.uv_height = options.uv_size;
  session.cameras = simulation_cameras(options);
  session.rig_format = options.rig_format;
  if (options.rig_format == "colmap") {
    session.rig_path = folder / "rig";
    fs::create_directories(session.rig_path);
    write_colmap_cameras(session.cameras, session.rig_path);
  } else {
    session.rig_path = folder / "rig.yml";
    write_opencv_cameras(session.cameras, session.rig_path);
  }
  for (const Camera& camera : session.cameras)
    fs::create_directories(folder / "images" / camera.name);

  const geometry::Mesh neutral = simulation_mesh(options.mesh_segments);
  nlohmann::ordered_json truth;
  truth["description"] = "each frame's mesh is frame 0's mapped by X' = R X + t (R row-major)";
  truth["frames"] = nlohmann::ordered_json::array();
  for (int f = 0; f < options.frames; ++f) {
    const RigidTransform transform = simulation_frame_transform(f, options);
    geometry::Mesh mesh = neutral;
    for (auto& p : mesh.positions)
      p = transform.apply(p);
    SessionFrame frame;
    frame.id = f;
    frame.mesh = folder / "meshes" / fmt::format("{:04d}.obj", f);
    geometry::write_obj(mesh, frame.mesh);
    for (const Camera& camera : session.cameras) {
      const fs::path path = folder / "images" / camera.name / fmt::format("{:04d}.exr", f);
      image::WriteOptions write;
      write.pixel_type = image::PixelType::kHalf;
      image::write_map(render_textured_view(mesh, camera, options.nthreads), path, write);
      frame.images[camera.name] = path;
    }
    truth["frames"].push_back(
        {{"id", f}, {"rotation", transform.rotation}, {"translation", transform.translation}});
    session.frames.push_back(frame);
  }
  image::write_map(simulation_texture_map(options.uv_size, options.uv_size), folder / "texture.exr");
  const std::string text = truth.dump(2) + "\n";
  write_text_atomically(folder / "truth.json", text);
  write_session(session);
  return session;
}

}  // namespace perfuse::capture
