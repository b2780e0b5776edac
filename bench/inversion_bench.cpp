// Chromophore inversion (SPEC §3): the per-pixel lookup of a 24-megapixel photo through the dense inverse
// grid, against a nanoflann nearest query per pixel on the same table and pixels (image order), and
// Sibson coordinates against CGAL's (speed, and agreement on the table's interior).
//
//   build/bin/inversion_bench                          Google Benchmark (BM_*/perfuse, BM_*/peer_*)
//   build/bin/inversion_bench --write-photo=DIR        lut.exr and a 16-bit photo.tif (bench/invert_verb.py)
//   build/bin/inversion_bench --dump=DIR               writes the table and pixels for
//   bench/inversion_peers.py build/bin/inversion_bench --agreement              CGAL vs Perfuse Sibson
//   interpolation, max |difference|
//
// The table: Kubelka–Munk, 256² cells (SPEC defaults), Nikon D850 × CIE A (see table_lut). The
// photo: 6000 × 4000 pixels whose (melanin, haemoglobin) vary smoothly over the image (like a face) and a
// shading, rendered by bilinear lookup in the table.
#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "perfuse/capture/delaunay_triangulation.h"
#include "perfuse/capture/skin_inversion.h"
#include "perfuse/image/io.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"
#include "perfuse/spectral/skin_presets.h"

#ifdef PERFUSE_HAVE_CGAL
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/natural_neighbor_coordinates_2.h>
#endif

namespace {

using namespace perfuse;

constexpr int kWidth = 6000, kHeight = 4000;

// The Nikon D850 under CIE A when ../shared/data is there (a real camera: folds only at high melanin),
// else Gaussian curves × a 3200 K blackbody (which fold over much of the table).
image::Map table_lut() {
  const spectral::WavelengthGrid grid;
  const std::filesystem::path nikon =
      std::filesystem::path(PERFUSE_SHARED_DATA_DIR) / "cameras/ampas/Nikon_D850_380_780_5.csv";
  spectral::CameraResponse filters;
  std::string camera_name, light_name;
  if (std::filesystem::exists(nikon)) {
    filters = spectral::combined_with_light(spectral::read_camera_response(nikon, grid),
                                            spectral::light_spectrum("A", grid));
    camera_name = nikon.string(), light_name = "A";
  } else {
    spectral::CameraResponse camera;
    const double peaks[3] = {600, 540, 460}, widths[3] = {30, 30, 25};
    for (int c = 0; c < 3; ++c) {
      std::vector<double> v;
      for (double nm : grid.wavelengths_nm())
        v.push_back(std::exp(-0.5 * std::pow((nm - peaks[c]) / widths[c], 2)));
      camera.curves[c] = spectral::Spectrum(grid, v);
    }
    filters = spectral::combined_with_light(camera, spectral::blackbody_spectrum(3200, grid));
    camera_name = "gaussian", light_name = "blackbody:3200";
  }
  std::fprintf(stderr, "inversion_bench: table under %s x %s\n", camera_name.c_str(), light_name.c_str());
  spectral::SkinLutOptions options;  // 256², SPEC ranges, log spacing; the skin of `perfuse lut build`
  const auto table = spectral::skin_reflectance_table(
      spectral::skin_parameters_from(spectral::kVerbDefaultSkinParameters), options);
  return spectral::skin_lut(table, filters, camera_name, light_name);
}

struct Fixture {
  image::Map lut = table_lut();
  capture::NormalisedSkinTable table{lut, capture::Normalisation::kSpherical, "bench LUT"};
  image::Map photo;
  Fixture() {
    photo = image::Map(kWidth, kHeight, {"R", "G", "B"});
    const capture::NormalisedSkinTable& t = table;
    tbb::parallel_for(0, kHeight, [&](int y) {
      for (int x = 0; x < kWidth; ++x) {
        const double u = double(x) / kWidth, v = double(y) / kHeight;
        // Melanin indices 20–140, haemoglobin 30–220 of 255, smooth; shading 0.4–1.
        const double m = 80 + 60 * std::sin(5.1 * u + 1.3 * v),
                     h = 125 + 95 * std::sin(3.7 * v - 2.2 * u + 0.4);
        const double d = 0.7 + 0.3 * std::cos(4.3 * u * v + 2 * u);
        const auto k = t.rgb(m, h);
        for (int c = 0; c < 3; ++c)
          photo.at(x, y, c) = static_cast<float>(d * k[c]);
      }
    });
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_invert_lookup(benchmark::State& state, capture::InversionMethod method, int grid) {
  Fixture& f = fixture();
  const int threads = static_cast<int>(state.range(0));
  capture::InverseOptions options{method, grid, threads};
  const capture::SkinInverse inverse(capture::NormalisedSkinTable(f.table), options);
  capture::InversionOptions invert;
  invert.nthreads = threads;
  std::int64_t exact = 0;
  capture::InversionMaps maps;  // allocated by the first call, reused after (as a sequence does)
  capture::invert_photo(maps, f.photo, inverse, nullptr, invert);
  for (auto _ : state) {
    capture::invert_photo(maps, f.photo, inverse, nullptr, invert);
    exact = maps.counts.exact;
    benchmark::DoNotOptimize(maps.melanin.data());
  }
  state.counters["exact_fraction"] = double(exact) / f.photo.pixel_count();
  state.counters["megapixels"] = f.photo.pixel_count() / 1e6;
}

// Fold-heavy input: 6 MP whose melanin sweeps indices 100–250 of 255 (0.03–0.4, through the fold) and
// haemoglobin 30–220, smooth; the fold choice off (each fold pixel keeps the dominant sheet) and on
// (continuity), side by side.
const image::Map& fold_photo() {
  static const image::Map photo = [] {
    const int W = 3000, H = 2000;
    image::Map out(W, H, {"R", "G", "B"});
    const capture::NormalisedSkinTable& t = fixture().table;
    tbb::parallel_for(0, H, [&](int y) {
      for (int x = 0; x < W; ++x) {
        const double u = double(x) / W, v = double(y) / H;
        const double m = 100 + 150 * u + 3 * std::sin(7.0 * v),
                     h = 125 + 95 * std::sin(3.7 * v - 2.2 * u + 0.4);
        const double d = 0.7 + 0.3 * std::cos(4.3 * u * v + 2 * u);
        const auto k = t.rgb(m, h);
        for (int c = 0; c < 3; ++c)
          out.at(x, y, c) = static_cast<float>(d * k[c]);
      }
    });
    return out;
  }();
  return photo;
}

void BM_invert_folds(benchmark::State& state, bool continuity) {
  const image::Map& photo = fold_photo();
  const int threads = static_cast<int>(state.range(0));
  const capture::SkinInverse inverse(capture::NormalisedSkinTable(fixture().table),
                                     capture::InverseOptions{capture::InversionMethod::kMesh, 1024, threads});
  capture::InversionOptions invert;
  invert.nthreads = threads;
  invert.resolve_folds = continuity;
  capture::InversionMaps maps;
  capture::invert_photo(maps, photo, inverse, nullptr, invert);
  for (auto _ : state) {
    capture::invert_photo(maps, photo, inverse, nullptr, invert);
    benchmark::DoNotOptimize(maps.melanin.data());
  }
  state.counters["fold_fraction"] = double(maps.counts.fold) / photo.pixel_count();
  state.counters["unresolved_fraction"] = double(maps.counts.fold_unresolved) / photo.pixel_count();
  state.counters["megapixels"] = photo.pixel_count() / 1e6;
}

// The lookup's cost per pixel by the kind of cell a pixel falls in (issue 25 item 5: folds and gamut
// edges at no more than 2x the clean-cell cost). The fold photo's pixels are sorted by what the lookup did
// with them: "clean" went through the dense grid (a clean cell), "fold" carries kFlagFold (solved
// exactly, several table solutions), "edge" was solved exactly without a fold (a cell touching the
// gamut's edge or a fold's border, out-of-gamut pixels included). Each class is then a photo of the
// same kPixelClassCount pixels (its pixels in image order, repeated), inverted with the fold choice off
// (the dominant sheet: the cost of the lookup itself) or on (continuity). Same pixel count, same run:
// the ratio of the times is the ratio of the per-pixel costs.
constexpr int kPixelClassWidth = 1000, kPixelClassHeight = 1000;
enum PixelClass { kClean = 0, kFold = 1, kEdge = 2 };

const image::Map& pixel_class_photo(PixelClass wanted) {
  static const std::array<image::Map, 3> photos = [] {
    const image::Map& photo = fold_photo();
    const capture::SkinInverse inverse(capture::NormalisedSkinTable(fixture().table),
                                       capture::InverseOptions{capture::InversionMethod::kMesh, 1024, 2});
    capture::InversionOptions invert;
    invert.resolve_folds = false;
    const capture::InversionMaps maps = capture::invert_photo(photo, inverse, nullptr, invert);
    const int flags_channel = maps.confidence.channel("flags");
    const auto workspace = inverse.workspace();
    std::array<std::vector<std::size_t>, 3> members;
    for (std::size_t i = 0; i < photo.pixel_count(); ++i) {
      const int flags = static_cast<int>(maps.confidence.plane(flags_channel)[i]);
      double x = 0, y = 0;
      if (!fixture().table.normalise(photo.plane(0)[i], photo.plane(1)[i], photo.plane(2)[i], &x, &y))
        continue;
      bool exact = false;
      inverse.lookup(x, y, *workspace, &exact);
      members[(flags & capture::kFlagFold) ? kFold : exact ? kEdge : kClean].push_back(i);
    }
    std::array<image::Map, 3> out;
    for (int c = 0; c < 3; ++c) {
      out[c] = image::Map(kPixelClassWidth, kPixelClassHeight, {"R", "G", "B"});
      const std::vector<std::size_t>& from = members[c];
      std::fprintf(stderr, "inversion_bench: pixel class %d: %zu of %zu fold-photo pixels\n", c, from.size(),
                   photo.pixel_count());
      for (std::size_t i = 0; i < out[c].pixel_count() && !from.empty(); ++i)
        for (int k = 0; k < 3; ++k)
          out[c].plane(k)[i] = photo.plane(k)[from[i % from.size()]];
    }
    return out;
  }();
  return photos[wanted];
}

void BM_invert_pixel_class(benchmark::State& state, PixelClass pixel_class, bool continuity) {
  const image::Map& photo = pixel_class_photo(pixel_class);
  const int threads = static_cast<int>(state.range(0));
  const capture::SkinInverse inverse(capture::NormalisedSkinTable(fixture().table),
                                     capture::InverseOptions{capture::InversionMethod::kMesh, 1024, threads});
  capture::InversionOptions invert;
  invert.nthreads = threads;
  invert.resolve_folds = continuity;
  capture::InversionMaps maps;
  capture::invert_photo(maps, photo, inverse, nullptr, invert);
  for (auto _ : state) {
    capture::invert_photo(maps, photo, inverse, nullptr, invert);
    benchmark::DoNotOptimize(maps.melanin.data());
  }
  state.counters["exact_fraction"] = double(maps.counts.exact) / photo.pixel_count();
  state.counters["fold_fraction"] = double(maps.counts.fold) / photo.pixel_count();
  state.counters["ns_per_pixel"] =
      benchmark::Counter(double(photo.pixel_count()) * state.iterations(),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_invert_grid_build(benchmark::State& state, capture::InversionMethod method) {
  Fixture& f = fixture();
  for (auto _ : state) {
    capture::InverseOptions options{method, 1024, 2};
    const capture::SkinInverse inverse(capture::NormalisedSkinTable(f.table), options);
    benchmark::DoNotOptimize(&inverse);
  }
}

struct Cloud {
  const std::vector<std::array<double, 2>>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return (*points)[i][d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

// The same normalisation, then one nanoflann nearest query per pixel; melanin and haemoglobin from the
// table point found (as the nearest method does without the grid).
void BM_nearest_lookup_peer_nanoflann(benchmark::State& state) {
  Fixture& f = fixture();
  const int threads = static_cast<int>(state.range(0));
  Cloud cloud{&f.table.points()};
  nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 2> tree(
      2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const int M = f.table.melanin_count();
  std::vector<float> melanin(f.photo.pixel_count()), haemoglobin(f.photo.pixel_count());
  const auto& axes = f.table.axes();
  std::vector<float> m_values(M), h_values(f.table.haemoglobin_count());
  for (int i = 0; i < M; ++i)
    m_values[i] = static_cast<float>(axes.melanin.value(i));
  for (int j = 0; j < f.table.haemoglobin_count(); ++j)
    h_values[j] = static_cast<float>(axes.haemoglobin.value(j));
  for (auto _ : state) {
    tbb::task_arena(threads).execute([&] {
      tbb::parallel_for(0, kHeight, [&](int y) {
        for (std::size_t p = std::size_t(y) * kWidth, end = p + kWidth; p < end; ++p) {
          double q[2];
          if (!f.table.normalise(f.photo.plane(0)[p], f.photo.plane(1)[p], f.photo.plane(2)[p], &q[0], &q[1]))
            continue;
          unsigned int index;
          double distance;
          tree.knnSearch(q, 1, &index, &distance);
          melanin[p] = m_values[index % M], haemoglobin[p] = h_values[index / M];
        }
      });
    });
    benchmark::DoNotOptimize(melanin.data());
  }
}

// Sibson coordinates of 200 000 query points in the table's interior (normalised photo colours).
std::vector<std::array<double, 2>> interior_queries(const capture::DelaunayTriangulation& dt) {
  Fixture& f = fixture();
  std::vector<std::array<double, 2>> queries;
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::size_t> pixel(0, f.photo.pixel_count() - 1);
  while (queries.size() < 200000) {
    const std::size_t p = pixel(rng);
    double x, y;
    if (f.table.normalise(f.photo.plane(0)[p], f.photo.plane(1)[p], f.photo.plane(2)[p], &x, &y))
      queries.push_back(dt.snapped({x, y}));
  }
  return queries;
}

void BM_sibson_perfuse(benchmark::State& state) {
  Fixture& f = fixture();
  const capture::DelaunayTriangulation dt(f.table.points());
  const auto queries = interior_queries(dt);
  capture::DelaunayTriangulation::Workspace workspace;
  std::vector<std::pair<int, double>> weights;
  for (auto _ : state) {
    double sum = 0;
    for (const auto& q : queries)
      if (dt.sibson_coordinates(q, &weights, workspace)) sum += weights[0].second;
    benchmark::DoNotOptimize(sum);
  }
  state.counters["queries"] = static_cast<double>(queries.size());
}

#ifdef PERFUSE_HAVE_CGAL
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb>;
using CgalDt = CGAL::Delaunay_triangulation_2<K, Tds>;

CgalDt cgal_triangulation(const capture::DelaunayTriangulation& dt) {
  Fixture& f = fixture();
  std::vector<std::pair<K::Point_2, int>> points;
  for (std::size_t i = 0; i < f.table.points().size(); ++i) {
    if (dt.vertex_of(static_cast<int>(i)) != static_cast<int>(i)) continue;  // merged duplicates
    const auto p = dt.snapped(f.table.points()[i]);
    points.push_back({K::Point_2(p[0], p[1]), static_cast<int>(i)});
  }
  return CgalDt(points.begin(), points.end());
}

void BM_sibson_peer_cgal(benchmark::State& state) {
  Fixture& f = fixture();
  const capture::DelaunayTriangulation dt(f.table.points());
  const auto queries = interior_queries(dt);
  const CgalDt cgal = cgal_triangulation(dt);
  std::vector<std::pair<CgalDt::Vertex_handle, K::FT>> coords;
  for (auto _ : state) {
    double sum = 0;
    CgalDt::Face_handle hint;
    for (const auto& q : queries) {
      coords.clear();
      const auto result = CGAL::natural_neighbor_coordinates_2(
          cgal, K::Point_2(q[0], q[1]), std::back_inserter(coords),
          CGAL::Identity<std::pair<CgalDt::Vertex_handle, K::FT>>(), hint);
      if (result.third && !coords.empty()) sum += coords[0].second / result.second;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["queries"] = static_cast<double>(queries.size());
  (void)f;
}

// Interpolated table indices through both, on queries whose natural neighbours are all interior table
// points (not on the table's boundary rows / columns).
int agreement() {
  Fixture& f = fixture();
  const capture::DelaunayTriangulation dt(f.table.points());
  const auto queries = interior_queries(dt);
  const CgalDt cgal = cgal_triangulation(dt);
  const int M = f.table.melanin_count(), H = f.table.haemoglobin_count();
  capture::DelaunayTriangulation::Workspace workspace;
  std::vector<std::pair<int, double>> ours;
  std::vector<std::pair<CgalDt::Vertex_handle, K::FT>> theirs;
  double worst_weight = 0, worst_index = 0;
  std::size_t compared = 0, ours_failed = 0;
  for (const auto& q : queries) {
    theirs.clear();
    const auto result =
        CGAL::natural_neighbor_coordinates_2(cgal, K::Point_2(q[0], q[1]), std::back_inserter(theirs),
                                             CGAL::Identity<std::pair<CgalDt::Vertex_handle, K::FT>>());
    if (!result.third) continue;
    bool interior = true;
    for (const auto& [v, w] : theirs) {
      const int i = v->info() % M, j = v->info() / M;
      if (i == 0 || j == 0 || i == M - 1 || j == H - 1) interior = false;
    }
    if (!interior) continue;
    if (!dt.sibson_coordinates(q, &ours, workspace)) {
      ++ours_failed;
      continue;
    }
    std::map<int, double> a, b;
    for (const auto& [i, w] : ours)
      a[i] += w;
    for (const auto& [v, w] : theirs)
      b[v->info()] += w / result.second;
    double mi_a = 0, hi_a = 0, mi_b = 0, hi_b = 0;
    for (const auto& [i, w] : a)
      worst_weight = std::max(worst_weight, std::abs(w - (b.count(i) ? b[i] : 0.0))), mi_a += w * (i % M),
      hi_a += w * (i / M);
    for (const auto& [i, w] : b)
      worst_weight = std::max(worst_weight, std::abs(w - (a.count(i) ? a[i] : 0.0))), mi_b += w * (i % M),
      hi_b += w * (i / M);
    worst_index = std::max({worst_index, std::abs(mi_a - mi_b), std::abs(hi_a - hi_b)});
    ++compared;
  }
  std::printf(
      "Sibson coordinates, Perfuse vs CGAL %d.%d on %zu interior queries (same snapped points): "
      "max |weight difference| %.3g, max |interpolated index difference| %.3g cells; Perfuse found "
      "none for %zu\n",
      CGAL_VERSION_NR / 10000000 % 100, CGAL_VERSION_NR / 100000 % 100, compared, worst_weight, worst_index,
      ours_failed);
  return worst_weight < 1e-6 && ours_failed == 0 ? 0 : 1;
}
#endif

// The table's normalised points with their indices, and every pixel's normalised coordinates, as raw
// little-endian float64 (table) and float32 (pixels), for the scipy peers.
int dump(const std::string& folder) {
  Fixture& f = fixture();
  std::filesystem::create_directories(folder);
  {
    std::ofstream table(folder + "/table.f64", std::ios::binary);
    for (const auto& p : f.table.points())
      table.write(reinterpret_cast<const char*>(p.data()), sizeof(double) * 2);
  }
  std::vector<float> pixels(f.photo.pixel_count() * 2, NAN);
  for (std::size_t p = 0; p < f.photo.pixel_count(); ++p) {
    double x, y;
    if (f.table.normalise(f.photo.plane(0)[p], f.photo.plane(1)[p], f.photo.plane(2)[p], &x, &y))
      pixels[2 * p] = static_cast<float>(x), pixels[2 * p + 1] = static_cast<float>(y);
  }
  std::ofstream out(folder + "/pixels.f32", std::ios::binary);
  out.write(reinterpret_cast<const char*>(pixels.data()), pixels.size() * sizeof(float));
  std::printf(
      "{\"table\": \"%s/table.f64\", \"pixels\": \"%s/pixels.f32\", \"melanin_count\": %d, "
      "\"haemoglobin_count\": %d, \"width\": %d, \"height\": %d}\n",
      folder.c_str(), folder.c_str(), f.table.melanin_count(), f.table.haemoglobin_count(), kWidth, kHeight);
  return 0;
}

// The same table and photo as files, for timing the whole verb (bench/invert_verb.py): lut.exr as
// `perfuse lut build` writes it, photo.tif 16-bit linear (the photo scaled by 1 / its brightest value).
int write_photo(const std::string& folder) {
  Fixture& f = fixture();
  std::filesystem::create_directories(folder);
  image::write_map(f.lut, folder + "/lut.exr");
  image::Map photo = f.photo;
  const std::size_t values = photo.pixel_count() * photo.channels();
  const float brightest = *std::max_element(photo.data(), photo.data() + values);
  for (std::size_t i = 0; i < values; ++i)
    photo.data()[i] /= brightest;
  photo.set_color_space("Raw");
  image::WriteOptions tiff;
  tiff.pixel_type = image::PixelType::kUInt16;
  image::write_map(photo, folder + "/photo.tif", tiff);
  std::printf("{\"lut\": \"%s/lut.exr\", \"photo\": \"%s/photo.tif\", \"width\": %d, \"height\": %d}\n",
              folder.c_str(), folder.c_str(), kWidth, kHeight);
  return 0;
}

}  // namespace

BENCHMARK_CAPTURE(BM_invert_lookup, mesh_grid1024 / perfuse, perfuse::capture::InversionMethod::kMesh, 1024)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
// The grid's resolution: docs/inversion.md's grid table gives the same accuracy from 512 up for mesh.
BENCHMARK_CAPTURE(BM_invert_lookup, mesh_grid512 / perfuse, perfuse::capture::InversionMethod::kMesh, 512)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_invert_folds, dominant_sheet / perfuse, false)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_invert_folds, continuity / perfuse, true)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_invert_pixel_class, clean / perfuse, kClean, false)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_invert_pixel_class, edge / perfuse, kEdge, false)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_invert_pixel_class, fold / perfuse, kFold, false)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_invert_pixel_class, fold_continuity / perfuse, kFold, true)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);
BENCHMARK_CAPTURE(BM_invert_lookup, natural_grid1024 / perfuse, perfuse::capture::InversionMethod::kNatural,
                  1024)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_invert_lookup, nearest_grid1024 / perfuse, perfuse::capture::InversionMethod::kNearest,
                  1024)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK(BM_nearest_lookup_peer_nanoflann)
    ->Name("BM_invert_lookup/nearest_grid1024/peer_nanoflann")
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);
BENCHMARK_CAPTURE(BM_invert_grid_build, mesh / perfuse, perfuse::capture::InversionMethod::kMesh)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_invert_grid_build, natural / perfuse, perfuse::capture::InversionMethod::kNatural)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK(BM_sibson_perfuse)->Name("BM_sibson/perfuse")->Unit(benchmark::kMillisecond)->Iterations(3);
#ifdef PERFUSE_HAVE_CGAL
BENCHMARK(BM_sibson_peer_cgal)->Name("BM_sibson/peer_cgal")->Unit(benchmark::kMillisecond)->Iterations(3);
#endif

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--dump=", 7) == 0) return dump(argv[i] + 7);
    if (std::strncmp(argv[i], "--write-photo=", 14) == 0) return write_photo(argv[i] + 14);
#ifdef PERFUSE_HAVE_CGAL
    if (std::strcmp(argv[i], "--agreement") == 0) return agreement();
#endif
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
