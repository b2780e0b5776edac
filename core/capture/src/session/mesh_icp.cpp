// Point-to-plane ICP of a frame's mesh to the neutral frame, closest points by Embree (docs/science.md §5,
// thesis §8.2.1).
#include "perfuse/capture/mesh_icp.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

#include "embree_scene.h"
#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"

namespace perfuse::capture {

namespace {

Eigen::Matrix3d to_eigen(const Mat3d& r) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 9; ++i)
    m(i / 3, i % 3) = r[i];
  return m;
}

Mat3d from_eigen(const Eigen::Matrix3d& m) {
  Mat3d r;
  for (int i = 0; i < 9; ++i)
    r[i] = m(i / 3, i % 3);
  return r;
}

struct Pair {
  Eigen::Vector3d point, closest, normal;
  double distance;
};

}  // namespace

RigidTransform inverse(const RigidTransform& transform) {
  const Eigen::Matrix3d r = to_eigen(transform.rotation);
  const Eigen::Vector3d t(transform.translation[0], transform.translation[1], transform.translation[2]);
  const Eigen::Vector3d back = -r.transpose() * t;
  return {from_eigen(r.transpose()), {back[0], back[1], back[2]}};
}

IcpResult rigid_icp(const std::vector<geometry::Vec3>& source, const geometry::Mesh& target,
                    const IcpOptions& options) {
  if (source.size() < 6) throw Error(ErrorCode::kInvalidArgument, "rigid_icp: need at least 6 source points");
  const auto triangles = detail::fan_triangles(target);
  if (triangles.empty()) throw Error(ErrorCode::kInvalidArgument, "rigid_icp: the target mesh has no faces");
  const detail::EmbreeScene scene(target.positions, triangles);
  std::vector<Eigen::Vector3d> normals;
  for (const auto& t : triangles) {
    const Eigen::Vector3d a(target.positions[t[0]].data()), b(target.positions[t[1]].data()),
        c(target.positions[t[2]].data());
    const Eigen::Vector3d n = (b - a).cross(c - a);
    normals.push_back(n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero());
  }

  Eigen::Matrix3d rotation = to_eigen(options.initial.rotation);
  Eigen::Vector3d translation(options.initial.translation[0], options.initial.translation[1],
                              options.initial.translation[2]);
  IcpResult result;
  std::vector<Pair> pairs(source.size());
  const double infinity = std::numeric_limits<float>::max();
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    // Closest points on the target.
    parallel_chunks(static_cast<int>(source.size()), 256, 0, [&](int begin, int end) {
      for (int i = begin; i < end; ++i) {
        const Eigen::Vector3d p = rotation * Eigen::Vector3d(source[i].data()) + translation;
        const detail::ClosestPoint q = scene.closest_point({p[0], p[1], p[2]}, infinity);
        pairs[i] = {p, Eigen::Vector3d(q.point.data()),
                    q.triangle >= 0 ? normals[q.triangle] : Eigen::Vector3d::Zero(),
                    q.triangle >= 0 ? q.distance : infinity};
      }
    });
    std::vector<double> distances;
    for (const Pair& pair : pairs)
      distances.push_back(pair.distance);
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    const double limit = std::max(options.reject_factor * distances[distances.size() / 2], 1e-12);
    // Normal equations of the linearised point-to-plane step.
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    double sum_squares = 0;
    int kept = 0;
    for (const Pair& pair : pairs) {
      if (!(pair.distance <= limit) || pair.normal.isZero()) continue;
      Eigen::Matrix<double, 6, 1> row;
      row.head<3>() = pair.point.cross(pair.normal);
      row.tail<3>() = pair.normal;
      const double residual = (pair.closest - pair.point).dot(pair.normal);
      a += row * row.transpose();
      b += row * residual;
      sum_squares += pair.distance * pair.distance;
      ++kept;
    }
    if (kept < 6)
      throw Error(ErrorCode::kInvalidArgument,
                  "rigid_icp: fewer than 6 point pairs (do the meshes overlap?)");
    const Eigen::Matrix<double, 6, 1> step = a.ldlt().solve(b);
    const Eigen::Vector3d omega = step.head<3>();
    const double angle = omega.norm();
    const Eigen::Matrix3d delta =
        angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    rotation = delta * rotation;
    translation = delta * translation + step.tail<3>();
    result.iterations = iteration + 1;
    result.pairs = kept;
    result.rms_distance = std::sqrt(sum_squares / kept);
    if (angle < options.tolerance && step.tail<3>().norm() < options.tolerance) {
      result.converged = true;
      break;
    }
  }
  result.transform.rotation = from_eigen(rotation);
  result.transform.translation = {translation[0], translation[1], translation[2]};
  return result;
}

}  // namespace perfuse::capture
