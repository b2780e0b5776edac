// Geometric model hot paths (issue 7): per-frame divergence per vertex and per texel, curvature, and the
// one-time precomputations. The peer for curvature is VTK's vtkCurvatures, in Python: see
// bench/geometry_peers.py, which runs this binary's curvature benchmarks beside it on the same mesh.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "perfuse/geometry/bake_vertex_values.h"
#include "perfuse/geometry/gaussian_curvature.h"
#include "perfuse/geometry/geometry_image.h"
#include "perfuse/geometry/geometry_image_divergence.h"
#include "perfuse/geometry/mean_curvature.h"
#include "perfuse/geometry/rasterize_uv.h"
#include "perfuse/geometry/read_mesh.h"
#include "perfuse/geometry/surface_divergence.h"

namespace {

namespace geo = perfuse::geometry;

// The wavy height field every geometry benchmark (and geometry_peers.py) uses: (n+1)² vertices over
// [0, 1]², z = 0.1 sin(6u) cos(4v); quads split into two triangles along (i, j)–(i+1, j+1).
geo::Mesh wavy_grid(int n) {
  geo::Mesh mesh;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double u = double(i) / n, v = double(j) / n;
      mesh.positions.push_back({u, v, 0.1 * std::sin(6 * u) * std::cos(4 * v)});
      mesh.uvs.push_back({u, v});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      mesh.add_face({a, b, c}, {a, b, c});
      mesh.add_face({a, c, d}, {a, c, d});
    }
  return mesh;
}

constexpr int kGrid = 316;  // 317² = 100 489 vertices, 199 712 triangles

const geo::Mesh& grid_mesh() {
  static const geo::Mesh mesh = wavy_grid(kGrid);
  return mesh;
}

// A frame: the grid stretched and bulged smoothly.
const std::vector<geo::Vec3>& grid_frame() {
  static const std::vector<geo::Vec3> frame = [] {
    std::vector<geo::Vec3> p = grid_mesh().positions;
    for (auto& q : p) {
      q[0] += 0.01 * std::sin(3 * q[1]);
      q[2] += 0.02 * std::cos(2 * q[0]);
    }
    return p;
  }();
  return frame;
}

void vertex_divergence_perfuse(benchmark::State& state) {
  const geo::DivergenceOperator divergence(grid_mesh());
  geo::DivergenceFrame out;
  for (auto _ : state) {
    divergence.apply(grid_frame(), out, true, int(state.range(0)));
    benchmark::DoNotOptimize(out.vertex.data());
  }
  state.SetItemsProcessed(state.iterations() * grid_mesh().vertex_count());
}

void divergence_operator_build(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(geo::DivergenceOperator(grid_mesh()));
}

void texel_divergence_perfuse(benchmark::State& state) {
  // Per frame: per-vertex divergence, then baked into the 2048² texture through the precomputed raster.
  static const geo::UvRaster raster = geo::rasterize_uv(grid_mesh(), 2048, 2048);
  const geo::DivergenceOperator divergence(grid_mesh());
  geo::DivergenceFrame out;
  perfuse::image::Map map;
  for (auto _ : state) {
    divergence.apply(grid_frame(), out, true, int(state.range(0)));
    geo::bake_vertex_values(map, raster, {out.vertex}, {"divergence"}, int(state.range(0)));
    benchmark::DoNotOptimize(map.data());
  }
  state.SetItemsProcessed(state.iterations() * 2048 * 2048);
}

void rasterize_uv_perfuse(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(geo::rasterize_uv(grid_mesh(), 2048, 2048));
}

void geometry_image_divergence_perfuse(benchmark::State& state) {
  // The thesis' method at 2048² (geometry images of rest and frame made once).
  static const geo::UvRaster raster = geo::rasterize_uv(grid_mesh(), 2048, 2048, {0});
  static const perfuse::image::Map rest = geo::geometry_image(raster, grid_mesh().positions);
  static const perfuse::image::Map frame = geo::geometry_image(raster, grid_frame());
  for (auto _ : state)
    benchmark::DoNotOptimize(geo::geometry_image_divergence(rest, frame, {1.0}, int(state.range(0))));
  state.SetItemsProcessed(state.iterations() * 2048 * 2048);
}

void gaussian_curvature_perfuse(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(geo::gaussian_curvature(grid_mesh()));
  state.SetItemsProcessed(state.iterations() * grid_mesh().vertex_count());
}

void mean_curvature_perfuse(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(geo::mean_curvature(grid_mesh()));
  state.SetItemsProcessed(state.iterations() * grid_mesh().vertex_count());
}

// The real ICT face (11 248 vertices), when ../shared/data is there.
const std::filesystem::path kFace = std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "faces/ict-facekit";

void ict_vertex_divergence_perfuse(benchmark::State& state) {
  if (!std::filesystem::exists(kFace / "neutral.obj")) {
    state.SkipWithError("ICT FaceKit not found under ../shared/data: skipped");
    return;
  }
  static const geo::Mesh neutral = geo::read_obj(kFace / "neutral.obj");
  static const geo::Mesh smile = geo::read_obj(kFace / "mouthSmile_L.obj");
  const geo::DivergenceOperator divergence(neutral);
  geo::DivergenceFrame out;
  for (auto _ : state) {
    divergence.apply(smile.positions, out, true, int(state.range(0)));
    benchmark::DoNotOptimize(out.vertex.data());
  }
}

void ict_curvature_perfuse(benchmark::State& state) {
  if (!std::filesystem::exists(kFace / "neutral.obj")) {
    state.SkipWithError("ICT FaceKit not found under ../shared/data: skipped");
    return;
  }
  static const geo::Mesh neutral = geo::read_obj(kFace / "neutral.obj");
  for (auto _ : state) {
    benchmark::DoNotOptimize(geo::gaussian_curvature(neutral));
    benchmark::DoNotOptimize(geo::mean_curvature(neutral));
  }
}

}  // namespace

// Argument: threads (1, or 0 = every core).
BENCHMARK(vertex_divergence_perfuse)
    ->Name("BM_vertex_divergence_100k/perfuse")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(texel_divergence_perfuse)
    ->Name("BM_texel_divergence_2048/perfuse")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(geometry_image_divergence_perfuse)
    ->Name("BM_geometry_image_divergence_2048/perfuse")
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(divergence_operator_build)
    ->Name("BM_divergence_operator_build_100k/perfuse")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(rasterize_uv_perfuse)->Name("BM_rasterize_uv_2048/perfuse")->Unit(benchmark::kMillisecond);
BENCHMARK(gaussian_curvature_perfuse)
    ->Name("BM_gaussian_curvature_100k/perfuse")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(mean_curvature_perfuse)->Name("BM_mean_curvature_100k/perfuse")->Unit(benchmark::kMillisecond);
BENCHMARK(ict_vertex_divergence_perfuse)
    ->Name("BM_ict_vertex_divergence/perfuse")
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(ict_curvature_perfuse)
    ->Name("BM_ict_gaussian_and_mean_curvature/perfuse")
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
