// The real ICT FaceKit face (../shared/data/faces/ict-facekit, read at test time, skipped when absent).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/mesh_report.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/surface_divergence.h"

namespace fs = std::filesystem;
using perfuse::geometry::Mesh;

namespace {

const fs::path kFaceFolder = fs::path(PERFUSE_SHARED_DATA_DIR) / "faces" / "ict-facekit";

// Mean per-vertex divergence over the front of a cheek: the box x ∈ ±[2.5, 5.5] cm (subject's left is
// +x: the face looks down +z), y ∈ [−2.5, 0.5] cm, z > 6 cm — chosen from the anatomy, not the result.
struct CheekStats {
  double mean = 0, rms = 0;
  int count = 0;
};
CheekStats cheek(const Mesh& neutral, const std::vector<double>& divergence, double side) {
  CheekStats stats;
  for (int v = 0; v < neutral.vertex_count(); ++v) {
    const auto& p = neutral.positions[v];
    const double x = side * p[0];
    if (x < 2.5 || x > 5.5 || p[1] < -2.5 || p[1] > 0.5 || p[2] < 6) continue;
    stats.mean += divergence[v];
    stats.rms += divergence[v] * divergence[v];
    ++stats.count;
  }
  stats.mean /= std::max(stats.count, 1);
  stats.rms = std::sqrt(stats.rms / std::max(stats.count, 1));
  return stats;
}

TEST(IctFace, LeftSmileCompressesTheLeftCheekAndLeavesTheRightAlone) {
  if (!fs::exists(kFaceFolder / "neutral.obj")) {
    GTEST_SKIP() << "ICT FaceKit not found at " << kFaceFolder << ": the real-face test is skipped";
  }
  const Mesh neutral = perfuse::geometry::read_obj(kFaceFolder / "neutral.obj");
  const Mesh smile = perfuse::geometry::read_obj(kFaceFolder / "mouthSmile_L.obj");
  EXPECT_EQ(neutral.vertex_count(), 11248);
  EXPECT_EQ(neutral.face_count(), 11144);
  const auto report = perfuse::geometry::mesh_report(neutral);
  EXPECT_TRUE(report.non_finite_vertices.empty());
  EXPECT_TRUE(report.faces_without_uvs.empty());

  const auto divergence = perfuse::geometry::surface_divergence(neutral, smile);
  const CheekStats left = cheek(neutral, divergence, +1), right = cheek(neutral, divergence, -1);
  ASSERT_GT(left.count, 50);
  ASSERT_GT(right.count, 50);
  EXPECT_LT(left.mean, -0.02) << "left cheek mean divergence " << left.mean;
  EXPECT_LT(right.rms, 0.1 * left.rms) << "right " << right.rms << " left " << left.rms;
}

TEST(IctFace, NeutralFaceCurvatureIsPlausible) {
  if (!fs::exists(kFaceFolder / "neutral.obj")) {
    GTEST_SKIP() << "ICT FaceKit not found at " << kFaceFolder << ": the real-face test is skipped";
  }
  const Mesh neutral = perfuse::geometry::read_obj(kFaceFolder / "neutral.obj");
  // Gauss–Bonnet on a surface patch is not closed-form here; instead: the forehead (a sphere-like
  // region of radius ~8–12 cm) has positive K of the order of 1/R².
  const auto k = perfuse::geometry::gaussian_curvature(neutral);
  double sum = 0;
  int count = 0;
  for (int v = 0; v < neutral.vertex_count(); ++v) {
    const auto& p = neutral.positions[v];
    if (std::abs(p[0]) < 3 && p[1] > 6 && p[1] < 9 && p[2] > 8) {
      sum += k[v];
      ++count;
    }
  }
  ASSERT_GT(count, 20);
  const double mean = sum / count;
  EXPECT_GT(mean, 1 / (20.0 * 20.0));
  EXPECT_LT(mean, 1 / (4.0 * 4.0));
}

}  // namespace
