// The axis-aligned head and its cylindrical UV map (docs/science.md §5, thesis §8.2.1).
#include "perfuse/capture/cylindrical_uv.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

RigidTransform head_axes(const geometry::Mesh& neutral, const std::vector<Camera>& cameras) {
  if (neutral.vertex_count() < 4 || cameras.empty()) {
    throw Error(ErrorCode::kInvalidArgument, "head_axes: need a mesh of at least 4 vertices and a camera");
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : neutral.positions)
    centroid += Eigen::Vector3d(p.data());
  centroid /= neutral.vertex_count();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : neutral.positions) {
    const Eigen::Vector3d d = Eigen::Vector3d(p.data()) - centroid;
    covariance += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  Eigen::Vector3d up = solver.eigenvectors().col(2);  // largest eigenvalue last
  Eigen::Vector3d camera_up = Eigen::Vector3d::Zero(), facing = Eigen::Vector3d::Zero();
  for (const Camera& camera : cameras) {
    camera_up -= Eigen::Vector3d(camera.rotation[3], camera.rotation[4], camera.rotation[5]);  // −(image y)
    const Vec3d c = camera.centre();
    facing += (Eigen::Vector3d(c.data()) - centroid).normalized();
  }
  if (up.dot(camera_up) < 0) up = -up;
  facing -= facing.dot(up) * up;
  if (!(facing.norm() > 1e-6)) {
    throw Error(
        ErrorCode::kInvalidArgument,
        "head_axes: the cameras' mean direction is along the head's axis (or they surround it evenly): "
        "no face direction");
  }
  facing.normalize();
  const Eigen::Vector3d x = up.cross(facing);
  Eigen::Matrix3d r;
  r.row(0) = x, r.row(1) = up, r.row(2) = facing;
  const Eigen::Vector3d t = -r * centroid;
  RigidTransform transform;
  for (int i = 0; i < 9; ++i)
    transform.rotation[i] = r(i / 3, i % 3);
  transform.translation = {t[0], t[1], t[2]};
  return transform;
}

CylindricalRange cylindrical_range(const std::vector<geometry::Vec3>& positions,
                                   const RigidTransform& to_axes, double margin) {
  CylindricalRange range{1e300, -1e300};
  for (const auto& p : positions) {
    const double y = to_axes.apply(p)[1];
    range.y_min = std::min(range.y_min, y), range.y_max = std::max(range.y_max, y);
  }
  const double length = range.y_max - range.y_min;
  if (!(length > 0)) throw Error(ErrorCode::kInvalidArgument, "cylindrical_range: the mesh has no height");
  range.y_min -= margin * length, range.y_max += margin * length;
  return range;
}

geometry::Mesh cylindrical_uv_mesh(const geometry::Mesh& mesh, const RigidTransform& to_axes,
                                   const CylindricalRange& range) {
  geometry::Mesh out;
  out.positions = mesh.positions;
  out.vertex_fields = mesh.vertex_fields;
  for (int f = 0; f < mesh.face_count(); ++f) {
    std::vector<int> vertices;
    std::vector<geometry::Vec2> uvs;
    double low = 2, high = -1;
    for (int k = 0; k < mesh.face_size(f); ++k) {
      const int vertex = mesh.vertex(f, k);
      const Vec3d p = to_axes.apply(mesh.positions[vertex]);
      const double u = (p[1] - range.y_min) / (range.y_max - range.y_min);
      const double v = std::atan2(p[0], p[2]) / (2 * kPi) + 0.5;
      vertices.push_back(vertex);
      uvs.push_back({u, v});
      low = std::min(low, v), high = std::max(high, v);
    }
    // A face across the seam (its v values spread over more than half the map) is written on both sides.
    std::vector<std::vector<geometry::Vec2>> copies{uvs};
    if (high - low > 0.5) {
      std::vector<geometry::Vec2> right = uvs, left = uvs;
      for (auto& uv : right) {
        if (uv[1] < 0.5) uv[1] += 1.0;
      }
      for (auto& uv : left) {
        if (uv[1] >= 0.5) uv[1] -= 1.0;
      }
      copies = {right, left};
    }
    for (const auto& copy : copies) {
      std::vector<int> indices;
      for (const auto& uv : copy) {
        indices.push_back(static_cast<int>(out.uvs.size()));
        out.uvs.push_back(uv);
      }
      out.add_face(vertices, indices);
    }
  }
  return out;
}

}  // namespace perfuse::capture
