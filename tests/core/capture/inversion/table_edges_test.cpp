// The inversion at the table's own nodes and at its gamut's edges: a photo whose pixels are exactly the
// LUT's node colours (times a shading) must come back as those nodes' (melanin, haemoglobin, shading),
// interior, edge and corner nodes alike, through every normalisation × method, exact and through the
// dense grid; a colour just inside the gamut's edge is in gamut, one just outside is flagged.
// Independent expectation: the node itself, and a search of every triangle of the table mesh built here
// (two per cell, as docs/inversion.md's Method states) for how many distinct solutions a colour has.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "perfuse/capture/skin_inversion.h"
#include "perfuse/spectral/camera_response.h"
#include "perfuse/spectral/light_spectrum.h"
#include "perfuse/spectral/skin_lut.h"

namespace perfuse::capture {
namespace {

spectral::CameraResponse gaussian_camera_under_3200k() {
  const spectral::WavelengthGrid grid;
  spectral::CameraResponse camera;
  const double peaks[3] = {600, 540, 460}, widths[3] = {30, 30, 25};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    for (double nm : grid.wavelengths_nm())
      v.push_back(std::exp(-0.5 * std::pow((nm - peaks[c]) / widths[c], 2)));
    camera.curves[c] = spectral::Spectrum(grid, v);
  }
  camera.origin = "gaussian";
  return spectral::combined_with_light(camera, spectral::blackbody_spectrum(3200, grid));
}

// A Kubelka–Munk table: melanin 0.001 … melanin_last and haemoglobin 0.001 … haemoglobin_last (log
// axes). Up to 0.03 each it does not fold under this camera; the default ranges (0.5, 0.1) fold over half
// the table (high melanin, high haemoglobin).
struct TableSize {
  int melanin_count, haemoglobin_count;
  double melanin_last, haemoglobin_last;
};

image::Map km_lut(const TableSize& size) {
  spectral::SkinLutOptions options;
  options.melanin = {0.001, size.melanin_last, size.melanin_count, spectral::AxisSpacing::kLog};
  options.haemoglobin = {0.001, size.haemoglobin_last, size.haemoglobin_count, spectral::AxisSpacing::kLog};
  const auto table = spectral::skin_reflectance_table(spectral::SkinParameters::thesis(), options);
  return spectral::skin_lut(table, gaussian_camera_under_3200k(), "gaussian", "blackbody:3200");
}

constexpr double kFloatEpsilon = 1.0 / (1 << 23);  // 2⁻²³: one float's relative rounding step

// The table mesh written out here, independently of the library's search: two triangles per cell, and
// docs/inversion.md's rule for what lies in one: a colour within 8 float steps (2⁻²⁴ relative) of the
// table's largest normalised coordinate of a triangle (the float rounding of a photo's and the table's
// colours), or within barycentric 1e-9 of it.
struct ReferenceMesh {
  int M = 0, H = 0;
  std::vector<std::array<double, 2>> points;
  std::vector<std::array<int, 3>> triangles;
  double colour_tolerance = 0;
  double hole_area = 0;  // twice a triangle's area at or below which it is a hole (as the library's mesh)

  explicit ReferenceMesh(const NormalisedSkinTable& table)
      : M(table.melanin_count()), H(table.haemoglobin_count()), points(table.points()) {
    for (int h = 0; h + 1 < H; ++h)
      for (int m = 0; m + 1 < M; ++m) {
        const int a = h * M + m, b = a + 1, c = a + M + 1, d = a + M;
        triangles.push_back({a, b, c});
        triangles.push_back({a, c, d});
      }
    double largest = 1;
    for (const auto& q : points)
      largest = std::max({largest, std::abs(q[0]), std::abs(q[1])});
    colour_tolerance = 8 * largest / (1 << 24);
    double box[4] = {INFINITY, -INFINITY, INFINITY, -INFINITY};
    for (const auto& q : points)
      box[0] = std::min(box[0], q[0]), box[1] = std::max(box[1], q[0]), box[2] = std::min(box[2], q[1]),
      box[3] = std::max(box[3], q[1]);
    const double extent = std::max(box[1] - box[0], box[3] - box[2]);
    hole_area = 1e-20 * extent * extent;
  }

  // Every distinct (melanin, haemoglobin) index pair whose triangle holds (x, y) (a search of every
  // triangle; solutions closer than one cell are one, as the fold flag's rule).
  std::vector<std::array<double, 2>> solutions(double x, double y) const {
    std::vector<std::array<double, 2>> out;
    for (const auto& t : triangles) {
      const auto &a = points[t[0]], &u = points[t[1]], &v = points[t[2]];
      const double det = (u[0] - a[0]) * (v[1] - a[1]) - (u[1] - a[1]) * (v[0] - a[0]);
      if (!(std::abs(det) > hole_area)) continue;
      const double l1 = ((x - a[0]) * (v[1] - a[1]) - (y - a[1]) * (v[0] - a[0])) / det;
      const double l2 = ((u[0] - a[0]) * (y - a[1]) - (u[1] - a[1]) * (x - a[0])) / det;
      double l[3] = {1 - l1 - l2, l1, l2};
      if (l[0] < -1e-9 || l[1] < -1e-9 || l[2] < -1e-9) {
        // Outside: a solution when the triangle's nearest point (on an edge) is within the colour
        // tolerance, and then that point.
        double best = INFINITY;
        for (int c = 0; c < 3; ++c) {
          const int i = (c + 1) % 3, j = (c + 2) % 3;
          const auto &p = points[t[i]], &q = points[t[j]];
          const double ex = q[0] - p[0], ey = q[1] - p[1];
          const double along =
              std::clamp(((x - p[0]) * ex + (y - p[1]) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
          const double distance = std::hypot(p[0] + along * ex - x, p[1] + along * ey - y);
          if (distance < best) best = distance, l[c] = 0, l[i] = 1 - along, l[j] = along;
        }
        if (best > colour_tolerance) continue;
      }
      std::array<double, 2> mh{0, 0};
      for (int c = 0; c < 3; ++c)
        mh[0] += l[c] * (t[c] % M), mh[1] += l[c] * (t[c] / M);
      bool known = false;
      for (const auto& s : out)
        known = known || std::hypot(s[0] - mh[0], s[1] - mh[1]) < 1.0;
      if (!known) out.push_back(mh);
    }
    return out;
  }

  // The largest |∂(table index)/∂(normalised coordinate)| (max row sum of the inverse affine map) over
  // the triangles around node (m, h): how far, in cells, the mesh inverse moves per unit of colour there.
  double inverse_lipschitz(int m, int h) const {
    double worst = 0;
    for (const auto& t : triangles) {
      if (t[0] != h * M + m && t[1] != h * M + m && t[2] != h * M + m) continue;
      const auto &a = points[t[0]], &u = points[t[1]], &v = points[t[2]];
      // Columns: the index steps of u − a and v − a; rows of J: the colour steps.
      const double du[2] = {double(t[1] % M - t[0] % M), double(t[1] / M - t[0] / M)};
      const double dv[2] = {double(t[2] % M - t[0] % M), double(t[2] / M - t[0] / M)};
      const double j00 = u[0] - a[0], j01 = v[0] - a[0], j10 = u[1] - a[1], j11 = v[1] - a[1];
      const double det = j00 * j11 - j01 * j10;
      if (!(std::abs(det) > 0)) continue;
      // index = D · J⁻¹ · (colour − a), D = [du dv].
      const double i00 = j11 / det, i01 = -j01 / det, i10 = -j10 / det, i11 = j00 / det;
      for (int r = 0; r < 2; ++r) {
        const double k0 = du[r] * i00 + dv[r] * i10, k1 = du[r] * i01 + dv[r] * i11;
        worst = std::max(worst, std::abs(k0) + std::abs(k1));
      }
    }
    return worst;
  }

  // The same for the bilinear map of each cell around node (m, h) at that corner (its Jacobian there is
  // the two cell edges leaving the node, which a non-convex cell makes nearly parallel).
  double bilinear_inverse_lipschitz(int m, int h) const {
    double worst = inverse_lipschitz(m, h);
    for (int dm : {-1, 1})
      for (int dh : {-1, 1}) {
        if (m + dm < 0 || m + dm >= M || h + dh < 0 || h + dh >= H) continue;
        const auto& o = points[h * M + m];
        const auto& u = points[h * M + m + dm];    // along melanin: index step (dm, 0)
        const auto& v = points[(h + dh) * M + m];  // along haemoglobin: (0, dh)
        const double j00 = u[0] - o[0], j01 = v[0] - o[0], j10 = u[1] - o[1], j11 = v[1] - o[1];
        const double det = j00 * j11 - j01 * j10;
        if (!(std::abs(det) > 0)) continue;
        // index = diag(dm, dh) · J⁻¹ · (colour − o): row sums of |J⁻¹|.
        worst = std::max({worst, (std::abs(j11) + std::abs(j01)) / std::abs(det),
                          (std::abs(j10) + std::abs(j00)) / std::abs(det)});
      }
    return worst;
  }
};

// |d value / d index| of an axis at continuous index i (the step between i ± 1/2).
double axis_slope(const spectral::LutAxis& axis, double i) {
  const double lo = std::max(i - 0.5, 0.0), hi = std::min(i + 0.5, axis.count - 1.0);
  return std::abs(axis.value_at(hi) - axis.value_at(lo)) / (hi - lo);
}

// The RGB (length `length`) whose normalised coordinates are (x, y): the inverse of normalise().
std::array<double, 3> colour_at(const NormalisedSkinTable& table, double x, double y, double length) {
  std::array<double, 3> k;
  if (table.normalisation() == Normalisation::kCotton) {
    k = {1, x, y};
  } else {
    const double z = std::sqrt(std::max(0.0, 1 - x * x - y * y));
    for (int c = 0; c < 3; ++c)
      k[c] = z * table.centre()[c] + x * table.axis_x()[c] + y * table.axis_y()[c];
  }
  const double scale = length / std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
  return {k[0] * scale, k[1] * scale, k[2] * scale};
}

struct Case {
  Normalisation normalisation;
  InversionMethod method;
  int grid;
};

std::vector<Case> every_case() {
  std::vector<Case> cases;
  for (int grid : {0, 1024})
    for (Normalisation normalisation : {Normalisation::kSpherical, Normalisation::kCotton})
      for (InversionMethod method : {InversionMethod::kMesh, InversionMethod::kNatural,
                                     InversionMethod::kNearest, InversionMethod::kBilinear})
        if (method != InversionMethod::kBilinear || normalisation == Normalisation::kCotton)
          cases.push_back({normalisation, method, grid});
  return cases;
}

std::string case_name(const Case& c) {
  return std::string(normalisation_name(c.normalisation)) + " " + inversion_method_name(c.method) + " grid " +
         std::to_string(c.grid);
}

// Every node's colour times each shading, laid out as the table (pixel (m + copy M, h) = node (m, h)), so
// the nodes reach both the 8-lane pass and the scalar path, and the fold choice sees a continuous map.
constexpr double kShadings[3] = {1.0, 0.37, 2.5};

image::Map node_photo(const image::Map& lut) {
  const int M = lut.width(), H = lut.height();
  image::Map photo(3 * M, H, {"R", "G", "B"});
  for (int copy = 0; copy < 3; ++copy)
    for (int h = 0; h < H; ++h)
      for (int m = 0; m < M; ++m)
        for (int c = 0; c < 3; ++c)
          photo.at(copy * M + m, h, c) = static_cast<float>(kShadings[copy] * lut.at(m, h, c));
  return photo;
}

class SkinInversionTableEdges : public ::testing::TestWithParam<TableSize> {};

// Each node's pixel, at shadings 1, 0.37 and 2.5 (the last two round the colour to float), with and
// without the fold choice: when the reference search finds one solution, clean (no fold, in gamut, one
// solution) and its own (m, h) and shading, within the float rounding of the photo and the maps and the
// search's colour tolerance, carried through the mesh inverse's slope there (plus, through the dense
// grid, one grid cell of that slope); when it finds several (the default ranges' high-melanin fold),
// flagged a fold with confidence < 1 and one of the fold's solutions or the node itself; none, out of
// gamut with confidence 0 and the nearest node, i.e. itself. The unfolded tables must have no folds at
// their nodes. Before the colour tolerance, 12 of the 23 last-row / last-column nodes of the folded
// 12 x 12 table at shading 0.37 came back as another sheet's point, unflagged, confidence 1.
TEST_P(SkinInversionTableEdges, EveryNodeComesBackAsItself) {
  const image::Map lut = km_lut(GetParam());
  const int melanin_count = GetParam().melanin_count, haemoglobin_count = GetParam().haemoglobin_count;
  const image::Map photo = node_photo(lut);
  const int M = melanin_count, H = haemoglobin_count;
  int folds = 0, edge_nodes_checked = 0;
  for (const Case& c : every_case()) {
    const SkinInverse inverse(NormalisedSkinTable(lut, c.normalisation, "LUT"),
                              InverseOptions{c.method, c.grid});
    const NormalisedSkinTable& table = inverse.table();
    const ReferenceMesh mesh(table);
    const auto& axes = table.axes();
    double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
    for (const auto& q : table.points())
      lx = std::min(lx, q[0]), hx = std::max(hx, q[0]), ly = std::min(ly, q[1]), hy = std::max(hy, q[1]);
    // The dense grid's cell (docs/inversion.md: the table's box plus 0.5 % each side, G nodes per side).
    const double grid_cell = c.grid >= 2 ? 1.01 * std::max(hx - lx, hy - ly) / (c.grid - 1) : 0.0;
    for (bool resolve_folds : {false, true}) {
      InversionOptions options;
      options.dark_level = 0;  // the table's darkest nodes times 0.37 are valid colours here
      options.resolve_folds = resolve_folds;
      const InversionMaps maps = invert_photo(photo, inverse, nullptr, options);
      for (int copy = 0; copy < 3; ++copy)
        for (int h = 0; h < H; ++h)
          for (int m = 0; m < M; ++m) {
            const int px = copy * M + m;
            const std::string where = case_name(c) + (resolve_folds ? " folds resolved" : "") + " shading " +
                                      std::to_string(kShadings[copy]) + " node (" + std::to_string(m) + ", " +
                                      std::to_string(h) + ")";
            double x, y;
            ASSERT_TRUE(table.normalise(photo.at(px, h, 0), photo.at(px, h, 1), photo.at(px, h, 2), &x, &y));
            const auto& node = table.points()[std::size_t(h) * M + m];
            const auto expected = mesh.solutions(x, y);
            const int flags = static_cast<int>(maps.confidence.at(px, h, 1));
            const float confidence = maps.confidence.at(px, h, 0);
            // The answer as continuous indices (the maps are axis values).
            const double melanin = maps.melanin.at(px, h, 0), haemoglobin = maps.haemoglobin.at(px, h, 0);
            const double mi = axes.melanin.position(melanin), hi = axes.haemoglobin.position(haemoglobin);
            // Index tolerance: the colour's offset from the node (the photo's float rounding), the colour
            // tolerance of the mesh search and the grid's cell, times the mesh inverse's slope (bilinear:
            // also its cells' corner slopes); natural neighbour's slope is not the mesh's (Sibson's is
            // within a few times it inside the hull), so four times the bound, and on the hull, where
            // Sibson's gradient grows without bound, 1e-3 cells; then the maps' float rounding (2⁻²³ of
            // the value over the axis' slope).
            const double offset =
                std::hypot(x - node[0], y - node[1]) + mesh.colour_tolerance + grid_cell * std::sqrt(2.0);
            const double slope_factor = c.method == InversionMethod::kNatural ? 4.0 : 1.0;
            const double slope = c.method == InversionMethod::kBilinear
                                     ? mesh.bilinear_inverse_lipschitz(m, h)
                                     : mesh.inverse_lipschitz(m, h);
            const bool edge = m == 0 || h == 0 || m == M - 1 || h == H - 1;
            const double carried = std::max(slope_factor * slope * offset + 1e-8,
                                            c.method == InversionMethod::kNatural && edge ? 1e-3 : 0.0);
            const double melanin_tolerance =
                carried + 2 * kFloatEpsilon * melanin / axis_slope(axes.melanin, m);
            const double haemoglobin_tolerance =
                carried + 2 * kFloatEpsilon * haemoglobin / axis_slope(axes.haemoglobin, h);
            if (expected.size() > 1) {  // a fold: flagged, one of its solutions
              ++folds;
              EXPECT_TRUE(flags & kFlagFold)
                  << where << ": " << expected.size() << " solutions, flags " << flags;
              EXPECT_LT(confidence, 1.0f) << where;
              bool one_of_them = std::abs(mi - m) <= 1.0 && std::abs(hi - h) <= 1.0;  // or the node itself
              for (const auto& s : expected)
                one_of_them = one_of_them || (std::abs(mi - s[0]) <= 1.0 && std::abs(hi - s[1]) <= 1.0);
              EXPECT_TRUE(one_of_them)
                  << where << ": (" << mi << ", " << hi << ") is none of the fold's solutions";
              continue;
            }
            if (expected.empty()) {  // a hull node rounded outwards: out of gamut, the nearest node
              EXPECT_TRUE(flags & kFlagOutOfGamut) << where << ": flags " << flags;
              EXPECT_EQ(confidence, 0.0f) << where;
            } else {
              // The inversion says it is clean: no fold, in gamut, one solution ...
              EXPECT_EQ(flags & (kFlagFold | kFlagOutOfGamut), 0) << where << ": flags " << flags;
              EXPECT_EQ(maps.confidence.at(px, h, 2), 1.0f) << where << ": solutions";
              EXPECT_GT(confidence, 0.0f) << where;
              // ... and the one solution is the node itself (a check of the reference search).
              EXPECT_NEAR(expected[0][0], m, carried) << where;
              EXPECT_NEAR(expected[0][1], h, carried) << where;
            }
            EXPECT_NEAR(mi, m, melanin_tolerance)
                << where << " (confidence " << confidence << ", flags " << flags << ")";
            EXPECT_NEAR(hi, h, haemoglobin_tolerance) << where << " (confidence " << confidence << ")";
            // Shading: |o| / |k| at the indices found; |k| moves by its slope along the index error.
            const double k_node = table.rgb_length(m, h);
            double k_slope = 0;
            for (const auto& [dm, dh] : {std::array<int, 2>{1, 0}, {-1, 0}, {0, 1}, {0, -1}})
              if (m + dm >= 0 && m + dm < M && h + dh >= 0 && h + dh < H)
                k_slope = std::max(k_slope, std::abs(table.rgb_length(m + dm, h + dh) - k_node) / k_node);
            const double shading_tolerance =
                k_slope * std::max(melanin_tolerance, haemoglobin_tolerance) + 8 * kFloatEpsilon;
            EXPECT_NEAR(maps.shading.at(px, h, 0) / kShadings[copy], 1.0, shading_tolerance) << where;
            edge_nodes_checked += edge;
          }
    }
  }
  std::printf("%d x %d: %d fold node pixels, %d edge node pixels checked\n", M, H, folds, edge_nodes_checked);
  EXPECT_GT(edge_nodes_checked, 0);
  if (GetParam().melanin_last <= 0.03) EXPECT_EQ(folds, 0) << "the unfolded table folds";
}

// Just inside and just outside each boundary edge of the table (its midpoint moved a thousandth of the
// edge's length along the edge's normal, away from and towards the cell it bounds): out of gamut exactly
// where the reference search finds no triangle, with confidence 0; in gamut with the reference search's
// solution count elsewhere, and a unique solution within a hundredth of a cell of the reference's.
TEST_P(SkinInversionTableEdges, JustInsideIsInAndJustOutsideIsFlagged) {
  const image::Map lut = km_lut(GetParam());
  const int melanin_count = GetParam().melanin_count, haemoglobin_count = GetParam().haemoglobin_count;
  const int M = melanin_count, H = haemoglobin_count;
  // Boundary edges (p, q) and the third node r of the triangle they bound.
  std::vector<std::array<int, 3>> edges;
  for (int m = 0; m + 1 < M; ++m) {
    edges.push_back({m, m + 1, M + m + 1});                                    // first row: a b c
    edges.push_back({(H - 1) * M + m, (H - 1) * M + m + 1, (H - 2) * M + m});  // last row: d c a
  }
  for (int h = 0; h + 1 < H; ++h) {
    edges.push_back({h * M, (h + 1) * M, (h + 1) * M + 1});                // first column: a d c
    edges.push_back({h * M + M - 1, (h + 1) * M + M - 1, h * M + M - 2});  // last column: b c a
  }
  int outside_checked = 0, inside_checked = 0;
  for (const Case& c : every_case()) {
    const SkinInverse inverse(NormalisedSkinTable(lut, c.normalisation, "LUT"),
                              InverseOptions{c.method, c.grid});
    const NormalisedSkinTable& table = inverse.table();
    const ReferenceMesh mesh(table);
    const auto& p = table.points();
    image::Map photo(static_cast<int>(edges.size()), 2, {"R", "G", "B"});
    std::vector<std::array<double, 2>> at[2];
    for (std::size_t e = 0; e < edges.size(); ++e) {
      const auto &a = p[edges[e][0]], &b = p[edges[e][1]], &r = p[edges[e][2]];
      double nx = -(b[1] - a[1]), ny = b[0] - a[0];  // a normal of the edge, its length the edge's
      const double mx = 0.5 * (a[0] + b[0]), my = 0.5 * (a[1] + b[1]);
      if (nx * (r[0] - mx) + ny * (r[1] - my) > 0) nx = -nx, ny = -ny;  // outwards: away from r
      for (int side = 0; side < 2; ++side) {                            // 0 inside, 1 outside
        const double sign = side == 0 ? -1e-3 : 1e-3;
        const auto rgb = colour_at(table, mx + sign * nx, my + sign * ny, 0.4);
        for (int k = 0; k < 3; ++k)
          photo.at(static_cast<int>(e), side, k) = static_cast<float>(rgb[k]);
        double x, y;
        ASSERT_TRUE(table.normalise(photo.at(int(e), side, 0), photo.at(int(e), side, 1),
                                    photo.at(int(e), side, 2), &x, &y));
        at[side].push_back({x, y});
      }
    }
    InversionOptions options;
    options.dark_level = 0;
    options.resolve_folds = false;
    const InversionMaps maps = invert_photo(photo, inverse, nullptr, options);
    const auto& axes = table.axes();
    for (std::size_t e = 0; e < edges.size(); ++e)
      for (int side = 0; side < 2; ++side) {
        const std::string where = case_name(c) + (side ? " outside" : " inside") + " edge " +
                                  std::to_string(edges[e][0]) + "-" + std::to_string(edges[e][1]);
        const auto expected = mesh.solutions(at[side][e][0], at[side][e][1]);
        const int flags = static_cast<int>(maps.confidence.at(int(e), side, 1));
        const float confidence = maps.confidence.at(int(e), side, 0);
        if (expected.empty()) {
          ++outside_checked;
          EXPECT_TRUE(flags & kFlagOutOfGamut) << where << ": flags " << flags;
          EXPECT_EQ(confidence, 0.0f) << where;
          continue;
        }
        EXPECT_FALSE(flags & kFlagOutOfGamut) << where;
        // Solution counts past one depend on the order a fold's candidates are merged in; one or more is the
        // rule.
        if (expected.size() > 1) {
          EXPECT_GT(maps.confidence.at(int(e), side, 2), 1.0f) << where;
          EXPECT_TRUE(flags & kFlagFold) << where;
          EXPECT_LT(confidence, 1.0f) << where;
          continue;
        }
        inside_checked += side == 0;
        EXPECT_EQ(maps.confidence.at(int(e), side, 2), 1.0f) << where;
        // Nearest answers the nearest node (half a cell away); natural neighbour blends points across the
        // convex hull's slivers near the boundary, not the mesh's cell: only their flags are checked.
        if (c.method == InversionMethod::kNearest || c.method == InversionMethod::kNatural) continue;
        EXPECT_EQ(flags & kFlagFold, 0) << where;
        // Bilinear is another interpolant of the cell (a non-convex cell's differs by a tenth of a cell);
        // it keeps to the mesh's sheet, within half a cell.
        const double within = c.method == InversionMethod::kBilinear ? 0.5 : 1e-2;
        EXPECT_NEAR(axes.melanin.position(maps.melanin.at(int(e), side, 0)), expected[0][0], within) << where;
        EXPECT_NEAR(axes.haemoglobin.position(maps.haemoglobin.at(int(e), side, 0)), expected[0][1], within)
            << where;
      }
  }
  std::printf("%d x %d: %d outside, %d inside checked\n", M, H, outside_checked, inside_checked);
  EXPECT_GT(outside_checked, 0);
  EXPECT_GT(inside_checked, 0);
}

INSTANTIATE_TEST_SUITE_P(Tables, SkinInversionTableEdges,
                         ::testing::Values(TableSize{12, 12, 0.03, 0.03}, TableSize{7, 9, 0.03, 0.03},
                                           TableSize{12, 12, 0.5, 0.1}),
                         [](const auto& info) {
                           return std::to_string(info.param.melanin_count) + "x" +
                                  std::to_string(info.param.haemoglobin_count) +
                                  (info.param.melanin_last > 0.1 ? "Folded" : "");
                         });

}  // namespace
}  // namespace perfuse::capture
