// Gaussian and mean curvature on meshes (docs/science.md §5): angle defect and cotangent Laplacian with the
// mixed Voronoi areas of Meyer, Desbrun, Schröder & Barr (2003), over the fan triangles of every polygon.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/geometry/boundary_vertices.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/principal_curvatures.h"
#include "perfuse/geometry/vertex_normals.h"
#include "triangles.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

namespace perfuse::geometry {

using namespace detail;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Per vertex: mixed area, sum of angles, and Σ cot (x_i − x_j) over the triangles around it.
struct CurvatureSums {
  std::vector<double> area, angle;
  std::vector<Vec3> laplacian;
};

// with_angles: the angle sums (Gaussian curvature); with_laplacian: the cotangent sums (mean curvature).
// Accumulates the faces [face_begin, face_end) into `sums`.
void accumulate_curvature_sums(const Mesh& mesh, int face_begin, int face_end, bool with_angles,
                               bool with_laplacian, CurvatureSums& sums) {
  const auto& p = mesh.positions;
  for (int f = face_begin; f < face_end; ++f) {
    const int n = mesh.face_size(f);
    for (int k = 1; k + 1 < n; ++k) {
      const int v[3] = {mesh.vertex(f, 0), mesh.vertex(f, k), mesh.vertex(f, k + 1)};
      const Vec3 x[3] = {p[v[0]], p[v[1]], p[v[2]]};
      // Edge e[i] is opposite corner i.
      const Vec3 e[3] = {x[2] - x[1], x[0] - x[2], x[1] - x[0]};
      const double twice_area = norm(cross(e[2], e[1]));
      if (!(twice_area > 0) || !std::isfinite(twice_area)) continue;
      const double area = 0.5 * twice_area;
      double cosine[3], cot[3], length2[3];
      for (int i = 0; i < 3; ++i) {
        // The angle at corner i is between −e[(i+2)%3] and e[(i+1)%3]; |a × b| is twice the area.
        cosine[i] = -dot(e[(i + 1) % 3], e[(i + 2) % 3]);
        cot[i] = cosine[i] / twice_area;
        length2[i] = dot(e[i], e[i]);
      }
      const bool obtuse = cosine[0] < 0 || cosine[1] < 0 || cosine[2] < 0;
      if (with_angles) {
        // Two angles by atan2, the third from the angle sum π.
        const double a0 = std::atan2(twice_area, cosine[0]), a1 = std::atan2(twice_area, cosine[1]);
        sums.angle[v[0]] += a0;
        sums.angle[v[1]] += a1;
        sums.angle[v[2]] += kPi - a0 - a1;
      }
      for (int i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3, l = (i + 2) % 3;
        // Mixed area: Voronoi where the triangle is not obtuse, else area/2 at the obtuse corner, area/4.
        // Voronoi: (|x_i − x_l|² cot_j + |x_i − x_j|² cot_l) / 8; x_i − x_l is edge j, x_i − x_j edge l.
        const double mixed =
            obtuse ? (cosine[i] < 0 ? area / 2 : area / 4) : (length2[j] * cot[j] + length2[l] * cot[l]) / 8;
        sums.area[v[i]] += mixed;
        if (with_laplacian) {
          // Edge (i, j) is opposite corner l, edge (i, l) opposite corner j.
          Vec3& sum = sums.laplacian[v[i]];
          sum = sum + cot[l] * (x[i] - x[j]) + cot[j] * (x[i] - x[l]);
        }
      }
    }
  }
}

CurvatureSums make_sums(int vertex_count, bool with_angles, bool with_laplacian) {
  CurvatureSums sums;
  sums.area.assign(vertex_count, 0.0);
  if (with_angles) sums.angle.assign(vertex_count, 0.0);
  if (with_laplacian) sums.laplacian.assign(vertex_count, Vec3{0, 0, 0});
  return sums;
}

// Threads accumulate blocks of faces into their own per-vertex sums, added up at the end.
CurvatureSums curvature_sums(const Mesh& mesh, bool with_angles, bool with_laplacian) {
  check_mesh(mesh, "mesh");
  const int vertex_count = mesh.vertex_count(), face_count = mesh.face_count();
  constexpr int kGrain = 16384;
  if (face_count <= kGrain) {
    CurvatureSums sums = make_sums(vertex_count, with_angles, with_laplacian);
    accumulate_curvature_sums(mesh, 0, face_count, with_angles, with_laplacian, sums);
    return sums;
  }
  tbb::enumerable_thread_specific<CurvatureSums> partial(
      [&] { return make_sums(vertex_count, with_angles, with_laplacian); });
  tbb::parallel_for(tbb::blocked_range<int>(0, face_count, kGrain),
                    [&](const tbb::blocked_range<int>& range) {
                      accumulate_curvature_sums(mesh, range.begin(), range.end(), with_angles, with_laplacian,
                                                partial.local());
                    });
  auto first = partial.begin();
  CurvatureSums sums = std::move(*first);
  for (auto it = std::next(first); it != partial.end(); ++it) {
    const CurvatureSums& other = *it;
    detail::parallel_ranges(vertex_count, 0, 8192, [&](int begin, int end) {
      for (int v = begin; v < end; ++v) {
        sums.area[v] += other.area[v];
        if (with_angles) sums.angle[v] += other.angle[v];
        if (with_laplacian) sums.laplacian[v] = sums.laplacian[v] + other.laplacian[v];
      }
    });
  }
  return sums;
}

}  // namespace

std::vector<char> boundary_vertices(const Mesh& mesh) {
  check_mesh(mesh, "mesh");
  // Undirected edges bucketed by their lower vertex (CSR); an edge seen once is a boundary edge.
  const int vertex_count = mesh.vertex_count();
  std::vector<int> offsets(vertex_count + 1, 0);
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int n = mesh.face_size(f);
    for (int k = 0; k < n; ++k)
      ++offsets[std::min(mesh.vertex(f, k), mesh.vertex(f, (k + 1) % n)) + 1];
  }
  for (int v = 0; v < vertex_count; ++v)
    offsets[v + 1] += offsets[v];
  std::vector<int> upper(offsets.back()), fill(offsets.begin(), offsets.end() - 1);
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int n = mesh.face_size(f);
    for (int k = 0; k < n; ++k) {
      const int a = mesh.vertex(f, k), b = mesh.vertex(f, (k + 1) % n);
      upper[fill[std::min(a, b)]++] = std::max(a, b);
    }
  }
  // Each bucket sorted on its own (threaded); a boundary edge marks its lower vertex here and its upper
  // vertex in a second pass, so no two threads write one flag.
  std::vector<char> boundary(vertex_count, 0), upper_is_boundary(upper.size(), 0);
  detail::parallel_ranges(vertex_count, 0, 4096, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      const auto begin = upper.begin() + offsets[v], end = upper.begin() + offsets[v + 1];
      std::sort(begin, end);
      for (auto it = begin; it != end;) {
        auto next = it + 1;
        while (next != end && *next == *it)
          ++next;
        if (next - it == 1) {
          boundary[v] = 1;
          upper_is_boundary[it - upper.begin()] = 1;
        }
        it = next;
      }
    }
  });
  for (std::size_t i = 0; i < upper.size(); ++i)
    if (upper_is_boundary[i]) boundary[upper[i]] = 1;
  return boundary;
}

std::vector<double> gaussian_curvature(const Mesh& mesh) {
  const CurvatureSums sums = curvature_sums(mesh, true, false);
  const std::vector<char> boundary = boundary_vertices(mesh);
  std::vector<double> curvature(mesh.vertex_count());
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const double full = boundary[v] ? kPi : 2 * kPi;
    curvature[v] =
        sums.area[v] > 0 ? (full - sums.angle[v]) / sums.area[v] : std::numeric_limits<double>::quiet_NaN();
  }
  return curvature;
}

std::vector<double> mean_curvature(const Mesh& mesh) {
  const CurvatureSums sums = curvature_sums(mesh, false, true);
  const std::vector<Vec3> normals = vertex_normals(mesh);
  std::vector<double> curvature(mesh.vertex_count());
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    // Σ cot (x_i − x_j) / (2 A) = 2 H n (Meyer et al. Eq 8).
    curvature[v] = sums.area[v] > 0 ? dot(sums.laplacian[v], normals[v]) / (4 * sums.area[v])
                                    : std::numeric_limits<double>::quiet_NaN();
  }
  return curvature;
}

std::vector<std::array<double, 2>> principal_curvatures(const std::vector<double>& gaussian,
                                                        const std::vector<double>& mean) {
  if (gaussian.size() != mean.size()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("principal_curvatures: {} Gaussian and {} mean values", gaussian.size(), mean.size()));
  }
  std::vector<std::array<double, 2>> k(gaussian.size());
  for (std::size_t i = 0; i < k.size(); ++i) {
    const double root = std::sqrt(std::max(mean[i] * mean[i] - gaussian[i], 0.0));
    k[i] = {mean[i] + root, mean[i] - root};
  }
  return k;
}

}  // namespace perfuse::geometry
