// skin_inverse.cpp — the table-mesh inverse with fold detection, nearest (nanoflann), natural neighbour
// (Sibson), bilinear, and the dense inverse grid (docs/science.md §3); the contract is in
// perfuse/capture/skin_inversion.h.
#include <fmt/format.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/base/progress.h"
#include "perfuse/capture/delaunay_triangulation.h"
#include "perfuse/capture/skin_inversion.h"

namespace perfuse::capture {

namespace {

// nanoflann's view of the table points.
struct PointCloud {
  const std::vector<std::array<double, 2>>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return (*points)[i][d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud>, PointCloud, 2>;

double cross(double ax, double ay, double bx, double by) {
  return ax * by - ay * bx;
}

// Two mesh solutions closer than this (in table cells) are one (the same sheet seen from two triangles).
constexpr double kDistinctCells = 1.0;
constexpr double kBarycentricTolerance = 1e-9;
// A colour is known to float rounding only (the photo's float RGB, and the table's own float RGB behind its
// points): a colour this many float steps (2⁻²⁴ relative per channel) of the table's largest normalised
// coordinate from a triangle counts as in it. Without it a table node's own colour times a shading, rounded
// to float, can fall just outside its own sheet where the table's boundary (first / last row or column) lies
// over another sheet, and come back as that sheet's point with no fold flag (docs/inversion.md, Method).
constexpr double kColourRoundingSteps = 8;
// A natural neighbour answer further than this (in cells, on either axis) from the mesh inverse's is
// flagged as a fold.
constexpr double kNaturalNeighbourCells = 1.0;

}  // namespace

struct SkinInverse::Impl {
  const NormalisedSkinTable* table = nullptr;
  int M = 0, H = 0;
  std::vector<std::array<int, 3>> triangles;
  std::vector<bool> folded;
  std::vector<bool> degenerate;
  // Per triangle and vertex: the barycentric slack of the edge opposite it, max(kBarycentricTolerance,
  // colour_tolerance / the vertex's height over that edge), i.e. colour_tolerance in the normalised plane
  // from that edge's line (a necessary condition for lying within colour_tolerance of the triangle).
  std::vector<std::array<double, 3>> slack;
  double colour_tolerance = 0;
  // Uniform buckets over the table's bounding box, each listing the triangles whose box overlaps it.
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0, bucket_scale_x = 1, bucket_scale_y = 1;
  int buckets_x = 1, buckets_y = 1;
  std::vector<int> bucket_start, bucket_items;
  // A bucket holding more than kSplitBucket triangles (where the table's colours crowd: folds, the gamut's
  // high-melanin end) is split again into its own sub_side² grid: sub_first[b] is its first cell in
  // sub_start (-1: not split), each cell listing, in the bucket's order, the bucket's triangles whose box
  // (widened by the barycentric tolerance) overlaps it. locate() then sees the same hits in the same order.
  std::vector<int> sub_first, sub_side, sub_start, sub_items;
  PointCloud cloud;
  std::unique_ptr<KdTree> kdtree;
  std::unique_ptr<DelaunayTriangulation> delaunay;
  // Per axis index and per table point, for the nearest method's hot path.
  std::vector<float> point_melanin, point_haemoglobin, point_length;

  void index_of(int point, double* m, double* h) const {
    *m = point % M;
    *h = point / M;
  }

  // Orientation: the dominant sign of the signed areas (returned per triangle); degenerate triangles (no
  // area) are holes.
  std::vector<double> orient_triangles(double extent) {
    const auto& p = table->points();
    std::vector<double> area(triangles.size());
    double total = 0;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      const auto& a = p[triangles[t][0]];
      const auto& b = p[triangles[t][1]];
      const auto& c = p[triangles[t][2]];
      area[t] = cross(b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]);
      total += area[t];
    }
    const double tiny = 1e-20 * extent * extent;
    folded.resize(triangles.size());
    degenerate.resize(triangles.size());
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      degenerate[t] = std::abs(area[t]) <= tiny;
      folded[t] = !degenerate[t] && (area[t] > 0) != (total > 0);
    }
    return area;
  }

  // The colour tolerance and, per triangle and vertex, the barycentric slack it gives (see `slack`).
  void set_colour_slack(const std::vector<double>& area) {
    const auto& p = table->points();
    double largest = 1;
    for (const auto& q : p)
      largest = std::max({largest, std::abs(q[0]), std::abs(q[1])});
    colour_tolerance = kColourRoundingSteps * std::ldexp(largest, -24);
    slack.resize(triangles.size());
    for (std::size_t t = 0; t < triangles.size(); ++t)
      for (int c = 0; c < 3; ++c) {
        // The height of vertex c over the opposite edge: twice the area over that edge's length.
        const auto& u = p[triangles[t][(c + 1) % 3]];
        const auto& v = p[triangles[t][(c + 2) % 3]];
        const double edge = std::hypot(v[0] - u[0], v[1] - u[1]);
        const double height = edge > 0 ? std::abs(area[t]) / edge : 0;
        slack[t][c] =
            height > 0 ? std::max(kBarycentricTolerance, colour_tolerance / height) : kBarycentricTolerance;
      }
  }

  void build_mesh() {
    const auto& p = table->points();
    triangles.reserve(std::size_t(M - 1) * (H - 1) * 2);
    for (int h = 0; h + 1 < H; ++h)
      for (int m = 0; m + 1 < M; ++m) {
        const int a = h * M + m, b = a + 1, c = a + M + 1, d = a + M;
        triangles.push_back({a, b, c});
        triangles.push_back({a, c, d});
      }
    min_x = min_y = INFINITY, max_x = max_y = -INFINITY;
    for (const auto& q : p) {
      min_x = std::min(min_x, q[0]), max_x = std::max(max_x, q[0]);
      min_y = std::min(min_y, q[1]), max_y = std::max(max_y, q[1]);
    }
    const double extent = std::max(max_x - min_x, max_y - min_y);
    if (!(extent > 0))
      throw Error(ErrorCode::kInvalidArgument, "skin LUT: every cell has one normalised colour");
    const std::vector<double> area = orient_triangles(extent);
    set_colour_slack(area);
    // Buckets: about two triangles per bucket.
    const int side = std::clamp(static_cast<int>(std::sqrt(triangles.size() / 2.0)), 1, 2048);
    buckets_x = buckets_y = side;
    bucket_scale_x = side / std::max(max_x - min_x, 1e-300);
    bucket_scale_y = side / std::max(max_y - min_y, 1e-300);
    std::vector<int> count(std::size_t(side) * side + 1, 0);
    const auto range = [&](std::size_t t, int* x0, int* x1, int* y0, int* y1) {
      double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
      for (int v : triangles[t]) {
        lx = std::min(lx, p[v][0]), hx = std::max(hx, p[v][0]);
        ly = std::min(ly, p[v][1]), hy = std::max(hy, p[v][1]);
      }
      // Widened by the colour tolerance: a hit may lie that far outside the triangle.
      lx -= colour_tolerance, hx += colour_tolerance, ly -= colour_tolerance, hy += colour_tolerance;
      *x0 = std::clamp(static_cast<int>(std::floor((lx - min_x) * bucket_scale_x)), 0, side - 1);
      *x1 = std::clamp(static_cast<int>(std::floor((hx - min_x) * bucket_scale_x)), 0, side - 1);
      *y0 = std::clamp(static_cast<int>(std::floor((ly - min_y) * bucket_scale_y)), 0, side - 1);
      *y1 = std::clamp(static_cast<int>(std::floor((hy - min_y) * bucket_scale_y)), 0, side - 1);
    };
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        bucket_start.assign(count.size(), 0);
        for (std::size_t k = 1; k < count.size(); ++k)
          bucket_start[k] = bucket_start[k - 1] + count[k - 1];
        bucket_items.resize(bucket_start.back());
        std::fill(count.begin(), count.end(), 0);
      }
      for (std::size_t t = 0; t < triangles.size(); ++t) {
        if (degenerate[t]) continue;
        int x0, x1, y0, y1;
        range(t, &x0, &x1, &y0, &y1);
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const std::size_t b = std::size_t(y) * side + x;
            if (pass == 1) bucket_items[bucket_start[b] + count[b]] = static_cast<int>(t);
            ++count[b];
          }
      }
    }
    split_crowded_buckets();
  }

  // The cell of (x, y) in bucket (bx, by)'s sub-grid of `n` per side (clamped, so the bucket's own
  // clamped edge rows and columns are covered). Monotone in x and y: a box's corners bound its points.
  void sub_cell(double x, double y, int bx, int by, int n, int* sx, int* sy) const {
    *sx = std::clamp(static_cast<int>(((x - min_x) * bucket_scale_x - bx) * n), 0, n - 1);
    *sy = std::clamp(static_cast<int>(((y - min_y) * bucket_scale_y - by) * n), 0, n - 1);
  }

  void split_crowded_buckets() {
    constexpr int kSplitBucket = 24, kMaxSubSide = 64;
    const auto& p = table->points();
    sub_first.assign(std::size_t(buckets_x) * buckets_y, -1);
    sub_side.assign(sub_first.size(), 0);
    sub_start.assign(1, 0);
    sub_items.clear();
    std::vector<std::vector<int>> cells;
    for (std::size_t b = 0; b < sub_first.size(); ++b) {
      const int items = bucket_start[b + 1] - bucket_start[b];
      if (items <= kSplitBucket) continue;
      const int n = std::clamp(static_cast<int>(std::ceil(std::sqrt(items / 2.0))), 2, kMaxSubSide);
      const int bx = static_cast<int>(b % buckets_x), by = static_cast<int>(b / buckets_x);
      cells.assign(std::size_t(n) * n, {});
      for (int k = bucket_start[b]; k < bucket_start[b + 1]; ++k) {
        const int t = bucket_items[k];
        double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
        for (int v : triangles[t]) {
          lx = std::min(lx, p[v][0]), hx = std::max(hx, p[v][0]);
          ly = std::min(ly, p[v][1]), hy = std::max(hy, p[v][1]);
        }
        // A hit may lie outside the triangle by the barycentric tolerance times its size.
        const double margin = 10 * kBarycentricTolerance * std::max(hx - lx, hy - ly) + 2 * colour_tolerance;
        int x0, y0, x1, y1;
        sub_cell(lx - margin, ly - margin, bx, by, n, &x0, &y0);
        sub_cell(hx + margin, hy + margin, bx, by, n, &x1, &y1);
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x)
            cells[std::size_t(y) * n + x].push_back(t);
      }
      sub_first[b] = static_cast<int>(sub_start.size()) - 1;
      sub_side[b] = n;
      for (const std::vector<int>& cell : cells) {
        sub_items.insert(sub_items.end(), cell.begin(), cell.end());
        sub_start.push_back(static_cast<int>(sub_items.size()));
      }
    }
  }

  // Every triangle holding (x, y), with its barycentric inverse: first those that hold it within the
  // barycentric tolerance (the answers as before the colour tolerance), then those within the colour
  // tolerance only (answering the triangle's nearest point), each in bucket order; distinct() keeps the first
  // of each solution, so a strict hit stands for its solution wherever there is one.
  void locate(double x, double y, std::vector<Workspace::Hit>* hits) const {
    hits->clear();
    if (!(x >= min_x - colour_tolerance && x <= max_x + colour_tolerance && y >= min_y - colour_tolerance &&
          y <= max_y + colour_tolerance))
      return;
    const int bx = std::clamp(static_cast<int>(std::floor((x - min_x) * bucket_scale_x)), 0, buckets_x - 1);
    const int by = std::clamp(static_cast<int>(std::floor((y - min_y) * bucket_scale_y)), 0, buckets_y - 1);
    const std::size_t b = std::size_t(by) * buckets_x + bx;
    const auto& p = table->points();
    const int* items = bucket_items.data() + bucket_start[b];
    const int* items_end = bucket_items.data() + bucket_start[b + 1];
    if (sub_first[b] >= 0) {  // a crowded bucket: only its sub-cell's triangles
      int sx, sy;
      sub_cell(x, y, bx, by, sub_side[b], &sx, &sy);
      const int cell = sub_first[b] + sy * sub_side[b] + sx;
      items = sub_items.data() + sub_start[cell];
      items_end = sub_items.data() + sub_start[cell + 1];
    }
    thread_local std::vector<Workspace::Hit> slack_hits;  // the near misses, appended after the loop
    slack_hits.clear();
    for (const int* item = items; item != items_end; ++item) {
      const int t = *item;
      const auto& a = p[triangles[t][0]];
      const auto& u = p[triangles[t][1]];
      const auto& v = p[triangles[t][2]];
      const double det = cross(u[0] - a[0], u[1] - a[1], v[0] - a[0], v[1] - a[1]);
      const double l1 = cross(x - a[0], y - a[1], v[0] - a[0], v[1] - a[1]) / det;
      const double l2 = cross(u[0] - a[0], u[1] - a[1], x - a[0], y - a[1]) / det;
      const double l0 = 1 - l1 - l2;
      const auto& e = slack[t];
      if (l0 < -e[0] || l1 < -e[1] || l2 < -e[2]) continue;
      double m = 0, h = 0;
      double weights[3] = {l0, l1, l2};
      const bool strict =
          l0 >= -kBarycentricTolerance && l1 >= -kBarycentricTolerance && l2 >= -kBarycentricTolerance;
      // Outside but within the slack of each edge's line: a hit only if the triangle's nearest point
      // (on one of its edges) is within the colour tolerance, and then that point is the answer.
      if (!strict && !nearest_on_triangle(t, x, y, weights)) continue;
      for (int c = 0; c < 3; ++c) {
        double mc, hc;
        index_of(triangles[t][c], &mc, &hc);
        m += weights[c] * mc, h += weights[c] * hc;
      }
      (strict ? *hits : slack_hits).push_back({t, m, h});
    }
    hits->insert(hits->end(), slack_hits.begin(), slack_hits.end());
  }

  // Whether (x, y), outside triangle t, lies within colour_tolerance of it; if so `weights` are the
  // barycentric coordinates of the triangle's nearest point (on an edge).
  bool nearest_on_triangle(int t, double x, double y, double weights[3]) const {
    const auto& p = table->points();
    double best = INFINITY;
    for (int c = 0; c < 3; ++c) {
      const int i = (c + 1) % 3, j = (c + 2) % 3;  // the edge opposite vertex c
      const auto& a = p[triangles[t][i]];
      const auto& b = p[triangles[t][j]];
      const double ex = b[0] - a[0], ey = b[1] - a[1], length2 = ex * ex + ey * ey;
      const double along =
          length2 > 0 ? std::clamp(((x - a[0]) * ex + (y - a[1]) * ey) / length2, 0.0, 1.0) : 0.0;
      const double dx = a[0] + along * ex - x, dy = a[1] + along * ey - y;
      const double distance2 = dx * dx + dy * dy;
      if (distance2 < best) {
        best = distance2;
        weights[c] = 0, weights[i] = 1 - along, weights[j] = along;
      }
    }
    return best <= colour_tolerance * colour_tolerance;
  }

  // Distinct solutions among the hits; the first is the chosen one (dominant orientation preferred).
  void distinct(const std::vector<Workspace::Hit>& hits, std::vector<Workspace::Hit>* solutions,
                double cells = kDistinctCells) const {
    solutions->clear();
    for (int pass = 0; pass < 2; ++pass)
      for (const auto& hit : hits) {
        if (folded[hit.triangle] != (pass == 1)) continue;
        bool known = false;
        for (const auto& s : *solutions)
          if (std::hypot(s.melanin_index - hit.melanin_index, s.haemoglobin_index - hit.haemoglobin_index) <
              cells)
            known = true;
        if (!known) solutions->push_back(hit);
      }
  }

  int nearest(double x, double y) const {
    const double query[2] = {x, y};
    unsigned int index = 0;  // nanoflann's default index type
    double distance = 0;
    kdtree->knnSearch(query, 1, &index, &distance);
    return static_cast<int>(index);
  }

  // Inverse of the bilinear map of cell (i, j) at (x, y): the root (s, t) nearest (near_s, near_t), the
  // mesh inverse's answer in the cell, clamped to [0, 1]²; returns its distance from there (in cells),
  // infinity when none. Where the cell's bilinear map is not one-to-one (a non-convex cell: the table's
  // compressed corners can be) both roots may lie in the cell, and the colour of a node rounded to float
  // can put the node's own root just outside it; the nearer root is the mesh's sheet either way.
  double inverse_bilinear(int i, int j, double x, double y, double near_s, double near_t, double* s,
                          double* t) const {
    const auto& p = table->points();
    const auto& a = p[j * M + i];
    const auto& b = p[j * M + i + 1];
    const auto& c = p[(j + 1) * M + i + 1];
    const auto& d = p[(j + 1) * M + i];
    // p(s, t) = a + e s + f t + g s t
    const double ex = b[0] - a[0], ey = b[1] - a[1], fx = d[0] - a[0], fy = d[1] - a[1];
    const double gx = a[0] - b[0] + c[0] - d[0], gy = a[1] - b[1] + c[1] - d[1];
    const double hx = x - a[0], hy = y - a[1];
    const double k2 = cross(gx, gy, fx, fy), k1 = cross(ex, ey, fx, fy) + cross(hx, hy, gx, gy),
                 k0 = cross(hx, hy, ex, ey);
    double roots[2];
    int count = 0;
    const double scale = std::abs(k1) + std::abs(k0) + 1e-300;
    if (std::abs(k2) < 1e-12 * scale) {
      if (k1 == 0) return INFINITY;
      roots[count++] = -k0 / k1;
    } else {
      const double w = k1 * k1 - 4 * k0 * k2;
      if (w < 0) return INFINITY;
      const double root = std::sqrt(w);
      // The numerically stable pair.
      const double q = -0.5 * (k1 + std::copysign(root, k1));
      roots[count++] = q / k2;
      if (q != 0) roots[count++] = k0 / q;
    }
    double best = INFINITY;
    for (int r = 0; r < count; ++r) {
      const double v = roots[r];
      const double dx = ex + gx * v, dy = ey + gy * v;
      const double u = std::abs(dx) > std::abs(dy) ? (hx - fx * v) / dx : (hy - fy * v) / dy;
      if (!std::isfinite(u) || !std::isfinite(v)) continue;
      const double cu = std::clamp(u, 0.0, 1.0), cv = std::clamp(v, 0.0, 1.0);
      const double distance = std::hypot(u - near_s, v - near_t);
      if (distance < best) best = distance, *s = cu, *t = cv;
    }
    return best;
  }
};

SkinInverse::SkinInverse(NormalisedSkinTable table, const InverseOptions& options)
    : table_(std::move(table)),
      method_(options.method),
      grid_resolution_(options.grid_resolution),
      impl_(std::make_unique<Impl>()) {
  if (method_ == InversionMethod::kBilinear && table_.normalisation() != Normalisation::kCotton) {
    throw Error(ErrorCode::kInvalidArgument,
                "--method bilinear needs --normalise cotton: the spherical table is not monotonic "
                "(thesis §3.4.2)");
  }
  if (grid_resolution_ != 0 && grid_resolution_ < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("grid resolution must be 0 (exact) or >= 2, got {}", grid_resolution_));
  }
  impl_->table = &table_;
  impl_->M = table_.melanin_count();
  impl_->H = table_.haemoglobin_count();
  impl_->build_mesh();
  for (int m = 0; m < impl_->M; ++m)
    impl_->point_melanin.push_back(static_cast<float>(table_.axes().melanin.value(m)));
  for (int h = 0; h < impl_->H; ++h)
    impl_->point_haemoglobin.push_back(static_cast<float>(table_.axes().haemoglobin.value(h)));
  for (int p = 0; p < impl_->M * impl_->H; ++p)
    impl_->point_length.push_back(static_cast<float>(table_.rgb_length(p % impl_->M, p / impl_->M)));
  impl_->cloud.points = &table_.points();
  impl_->kdtree = std::make_unique<KdTree>(2, impl_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl_->kdtree->buildIndex();
  build_conditioning();
  if (method_ == InversionMethod::kNatural)
    impl_->delaunay = std::make_unique<DelaunayTriangulation>(table_.points());
  if (grid_resolution_ >= 2) build_grid(options);
}

SkinInverse::~SkinInverse() = default;
SkinInverse::SkinInverse(SkinInverse&& other) noexcept
    : table_(std::move(other.table_)),
      method_(other.method_),
      grid_resolution_(other.grid_resolution_),
      impl_(std::move(other.impl_)),
      grid_(std::move(other.grid_)),
      grid_key_(std::move(other.grid_key_)),
      node_conditioning_(std::move(other.node_conditioning_)),
      grid_exact_cell_(std::move(other.grid_exact_cell_)),
      grid_blend_cell_(std::move(other.grid_blend_cell_)),
      grid_x0_(other.grid_x0_),
      grid_y0_(other.grid_y0_),
      grid_scale_x_(other.grid_scale_x_),
      grid_scale_y_(other.grid_scale_y_),
      grid_step_x_(other.grid_step_x_),
      grid_step_y_(other.grid_step_y_) {
  impl_->table = &table_;
  impl_->cloud.points = &table_.points();
  impl_->kdtree = std::make_unique<KdTree>(2, impl_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl_->kdtree->buildIndex();
}

std::unique_ptr<SkinInverse::Workspace> SkinInverse::workspace() const {
  return std::make_unique<Workspace>();
}

const std::vector<std::array<int, 3>>& SkinInverse::mesh_triangles() const {
  return impl_->triangles;
}

const std::vector<bool>& SkinInverse::folded_triangles() const {
  return impl_->folded;
}

std::vector<std::array<double, 2>> SkinInverse::mesh_solutions(double x, double y) const {
  Workspace w;
  std::vector<std::array<double, 2>> out;
  mesh_solutions(x, y, w, &out);
  return out;
}

void SkinInverse::mesh_solutions(double x, double y, Workspace& w, std::vector<std::array<double, 2>>* out,
                                 double distinct_cells) const {
  out->clear();
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  impl_->locate(x, y, &w.hits);
  impl_->distinct(w.hits, &w.solutions, distinct_cells);
  for (const auto& s : w.solutions)
    out->push_back({s.melanin_index, s.haemoglobin_index});
}

void SkinInverse::build_conditioning() {
  const int M = table_.melanin_count(), H = table_.haemoglobin_count();
  const auto& axes = table_.axes();
  // Unit colour directions at the nodes.
  std::vector<std::array<double, 3>> direction(std::size_t(M) * H);
  for (int h = 0; h < H; ++h)
    for (int m = 0; m < M; ++m) {
      const auto k = table_.rgb(m, h);
      const double length = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
      for (int c = 0; c < 3; ++c)
        direction[std::size_t(h) * M + m][c] = length > 0 ? k[c] / length : 0.0;
    }
  // d(index) / d(ln value) of an axis at index i: the value over its derivative (a floor of one step for a
  // linear axis that starts at 0).
  const auto per_log = [](const spectral::LutAxis& axis, int i) {
    const double step =
        (axis.value_at(std::min(i + 0.5, axis.count - 1.0)) - axis.value_at(std::max(i - 0.5, 0.0))) /
        (std::min(i + 0.5, axis.count - 1.0) - std::max(i - 0.5, 0.0));
    const double value = std::max(axis.value(i), std::abs(step));
    return step != 0 ? value / step : 0.0;
  };
  node_conditioning_.assign(std::size_t(M) * H, 0.0f);
  for (int h = 0; h < H; ++h)
    for (int m = 0; m < M; ++m) {
      const int m0 = std::max(m - 1, 0), m1 = std::min(m + 1, M - 1);
      const int h0 = std::max(h - 1, 0), h1 = std::min(h + 1, H - 1);
      double a[3], b[3];  // ∂n/∂ln m, ∂n/∂ln h
      const double sm = per_log(axes.melanin, m) / (m1 - m0), sh = per_log(axes.haemoglobin, h) / (h1 - h0);
      for (int c = 0; c < 3; ++c) {
        a[c] = (direction[std::size_t(h) * M + m1][c] - direction[std::size_t(h) * M + m0][c]) * sm;
        b[c] = (direction[std::size_t(h1) * M + m][c] - direction[std::size_t(h0) * M + m][c]) * sh;
      }
      // The smaller singular value of [a b]: the smaller eigenvalue of its 2 × 2 Gram matrix.
      const double p = a[0] * a[0] + a[1] * a[1] + a[2] * a[2], r = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
      const double q = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
      const double det = std::max(p * r - q * q, 0.0), half = 0.5 * (p + r);
      const double lambda = det / (half + std::sqrt(std::max(half * half - det, 0.0)) + 1e-300);
      node_conditioning_[std::size_t(h) * M + m] = static_cast<float>(std::sqrt(lambda));
    }
}

double SkinInverse::conditioning(double melanin_index, double haemoglobin_index) const {
  const int M = table_.melanin_count(), H = table_.haemoglobin_count();
  if (!std::isfinite(melanin_index) || !std::isfinite(haemoglobin_index)) return 0;
  const double fm = std::clamp(melanin_index, 0.0, M - 1.0), fh = std::clamp(haemoglobin_index, 0.0, H - 1.0);
  const int i = std::min(static_cast<int>(fm), M - 2), j = std::min(static_cast<int>(fh), H - 2);
  const double s = fm - i, t = fh - j;
  const float* n = &node_conditioning_[std::size_t(j) * M + i];
  return (1 - s) * (1 - t) * n[0] + s * (1 - t) * n[1] + (1 - s) * t * n[M] + s * t * n[M + 1];
}

double SkinInverse::conditioning_confidence(double melanin_index, double haemoglobin_index) const {
  return std::min(1.0, conditioning(melanin_index, haemoglobin_index) / kReferenceConditioning);
}

InverseSample SkinInverse::solve(double x, double y, Workspace& w) const {
  InverseSample sample;
  if (!std::isfinite(x) || !std::isfinite(y)) return sample;
  impl_->locate(x, y, &w.hits);
  impl_->distinct(w.hits, &w.solutions);
  sample.solutions = static_cast<int>(w.solutions.size());
  if (sample.solutions > 1) sample.flags |= kFlagFold;
  const auto nearest = [&] {
    double m, h;
    impl_->index_of(impl_->nearest(x, y), &m, &h);
    sample.melanin_index = m, sample.haemoglobin_index = h;
  };
  if (sample.solutions == 0) {
    sample.flags |= kFlagOutOfGamut;
    nearest();
    return sample;
  }
  const auto& chosen = w.solutions.front();
  sample.melanin_index = chosen.melanin_index, sample.haemoglobin_index = chosen.haemoglobin_index;
  switch (method_) {
    case InversionMethod::kMesh:
      break;
    case InversionMethod::kNearest:
      nearest();
      break;
    case InversionMethod::kBilinear: {
      const int cell = chosen.triangle / 2;
      const int i = cell % (impl_->M - 1), j = cell / (impl_->M - 1);
      double s = 0, t = 0;
      // A root further than this from the mesh inverse's answer is another sheet of the cell (or none).
      constexpr double kBilinearSheetCells = 0.5;
      if (impl_->inverse_bilinear(i, j, x, y, chosen.melanin_index - i, chosen.haemoglobin_index - j, &s,
                                  &t) <= kBilinearSheetCells)
        sample.melanin_index = i + s, sample.haemoglobin_index = j + t;
      break;
    }
    case InversionMethod::kNatural: {
      if (impl_->delaunay->sibson_coordinates({x, y}, &w.sibson, w.delaunay)) {
        double m = 0, h = 0;
        for (const auto& [point, weight] : w.sibson) {
          double mp, hp;
          impl_->index_of(point, &mp, &hp);
          m += weight * mp, h += weight * hp;
        }
        // Natural neighbours from another sheet of the table blend metamers: the answer then leaves the
        // mesh inverse's cell neighbourhood.
        if (std::abs(m - sample.melanin_index) > kNaturalNeighbourCells ||
            std::abs(h - sample.haemoglobin_index) > kNaturalNeighbourCells)
          sample.flags |= kFlagFold;
        sample.melanin_index = m, sample.haemoglobin_index = h;
      }
      break;
    }
  }
  return sample;
}

bool SkinInverse::clean_cell_nearest(double x, double y, float* melanin, float* haemoglobin,
                                     float* rgb_length) const {
  if (method_ != InversionMethod::kNearest || grid_resolution_ < 2) return false;
  const double fx = (x - grid_x0_) * grid_scale_x_, fy = (y - grid_y0_) * grid_scale_y_;
  if (!(fx >= 0 && fy >= 0 && fx < grid_resolution_ - 1 && fy < grid_resolution_ - 1)) return false;
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  if (grid_exact_cell_[std::size_t(j) * (grid_resolution_ - 1) + i]) return false;
  const std::int32_t* k00 = &grid_key_[std::size_t(j) * grid_resolution_ + i];
  if ((k00[0] | k00[1] | k00[grid_resolution_] | k00[grid_resolution_ + 1]) < 0) return false;
  const int point = impl_->nearest(x, y);
  *melanin = impl_->point_melanin[point % impl_->M];
  *haemoglobin = impl_->point_haemoglobin[point / impl_->M];
  *rgb_length = impl_->point_length[point];
  return true;
}

InverseSample SkinInverse::lookup(double x, double y, Workspace& workspace, bool* exact) const {
  float m, h, k;
  if (grid_values(x, y, &m, &h, &k)) {
    if (exact) *exact = false;
    InverseSample sample;
    sample.solutions = 1;
    sample.melanin_index = table_.axes().melanin.position(m);
    sample.haemoglobin_index = table_.axes().haemoglobin.position(h);
    return sample;
  }
  if (exact) *exact = true;
  return solve(x, y, workspace);
}

void SkinInverse::build_grid(const InverseOptions& options) {
  const int G = grid_resolution_;
  const Impl& im = *impl_;
  // The table's box with half a percent of margin, so its boundary lies inside the grid.
  const double margin_x = 0.005 * (im.max_x - im.min_x), margin_y = 0.005 * (im.max_y - im.min_y);
  grid_x0_ = im.min_x - margin_x, grid_y0_ = im.min_y - margin_y;
  grid_step_x_ = (im.max_x - im.min_x + 2 * margin_x) / (G - 1);
  grid_step_y_ = (im.max_y - im.min_y + 2 * margin_y) / (G - 1);
  grid_scale_x_ = 1 / grid_step_x_, grid_scale_y_ = 1 / grid_step_y_;
  grid_.assign(std::size_t(G) * G, GridNode{0, 0, 0, 0});
  grid_key_.assign(std::size_t(G) * G, -1);
  const auto& axes = table_.axes();
  parallel_chunks(G, 4, options.nthreads, [&](int begin, int end) {
    Workspace w;
    for (int j = begin; j < end; ++j) {
      for (int i = 0; i < G; ++i) {
        const InverseSample s = solve(grid_x0_ + i * grid_step_x_, grid_y0_ + j * grid_step_y_, w);
        GridNode& node = grid_[std::size_t(j) * G + i];
        node.melanin = static_cast<float>(axes.melanin.value_at(s.melanin_index));
        node.haemoglobin = static_cast<float>(axes.haemoglobin.value_at(s.haemoglobin_index));
        node.rgb_length = static_cast<float>(table_.rgb_length(s.melanin_index, s.haemoglobin_index));
        node.confidence = static_cast<float>(conditioning_confidence(s.melanin_index, s.haemoglobin_index));
        std::int32_t& key = grid_key_[std::size_t(j) * G + i];
        if (s.flags != 0 || s.solutions != 1 || !std::isfinite(s.melanin_index)) {
          key = -1;
        } else if (method_ == InversionMethod::kNearest) {
          key = static_cast<std::int32_t>(std::lround(s.haemoglobin_index) * im.M +
                                          std::lround(s.melanin_index));
        } else {
          key = 0;
        }
      }
      if (options.progress) options.progress->advance();
    }
  });
  // Cells a folded or degenerate triangle or a table boundary edge touches are solved exactly, so a fold or
  // the gamut's edge between four clean nodes is never blended over.
  grid_exact_cell_.assign(std::size_t(G - 1) * (G - 1), 0);
  const auto& p = table_.points();
  const auto mark_box = [&](double lx, double hx, double ly, double hy) {
    const int x0 = std::clamp(static_cast<int>((lx - grid_x0_) * grid_scale_x_) - 1, 0, G - 2);
    const int x1 = std::clamp(static_cast<int>((hx - grid_x0_) * grid_scale_x_) + 1, 0, G - 2);
    const int y0 = std::clamp(static_cast<int>((ly - grid_y0_) * grid_scale_y_) - 1, 0, G - 2);
    const int y1 = std::clamp(static_cast<int>((hy - grid_y0_) * grid_scale_y_) + 1, 0, G - 2);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        grid_exact_cell_[std::size_t(y) * (G - 1) + x] = 1;
  };
  const auto mark_points = [&](std::initializer_list<int> points) {
    double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
    for (int v : points) {
      lx = std::min(lx, p[v][0]), hx = std::max(hx, p[v][0]);
      ly = std::min(ly, p[v][1]), hy = std::max(hy, p[v][1]);
    }
    mark_box(lx, hx, ly, hy);
  };
  for (std::size_t t = 0; t < im.triangles.size(); ++t)
    if (im.folded[t] || im.degenerate[t])
      mark_points({im.triangles[t][0], im.triangles[t][1], im.triangles[t][2]});
  const int M = im.M, H = im.H;
  for (int m = 0; m + 1 < M; ++m) {
    mark_points({m, m + 1});
    mark_points({(H - 1) * M + m, (H - 1) * M + m + 1});
  }
  for (int h = 0; h + 1 < H; ++h) {
    mark_points({h * M, (h + 1) * M});
    mark_points({h * M + M - 1, (h + 1) * M + M - 1});
  }
  // The cells grid_values() blends, for the vectorised pass (the same test, precomputed).
  grid_blend_cell_.assign(std::size_t(G - 1) * (G - 1) + 3, 0);
  if (method_ != InversionMethod::kNearest) {
    for (int j = 0; j + 1 < G; ++j)
      for (int i = 0; i + 1 < G; ++i) {
        const std::int32_t* k00 = &grid_key_[std::size_t(j) * G + i];
        grid_blend_cell_[std::size_t(j) * (G - 1) + i] =
            !grid_exact_cell_[std::size_t(j) * (G - 1) + i] && (k00[0] | k00[1] | k00[G] | k00[G + 1]) >= 0;
      }
  }
}

SkinInverse::GridView SkinInverse::grid_view() const {
  GridView view;
  if (grid_resolution_ < 2 || method_ == InversionMethod::kNearest) return view;
  static_assert(sizeof(GridNode) == 4 * sizeof(float), "GridView reads nodes as four floats");
  view.nodes = reinterpret_cast<const float*>(grid_.data());
  view.blend_cells = grid_blend_cell_.data();
  view.resolution = grid_resolution_;
  view.x0 = grid_x0_, view.y0 = grid_y0_, view.scale_x = grid_scale_x_, view.scale_y = grid_scale_y_;
  return view;
}

}  // namespace perfuse::capture
