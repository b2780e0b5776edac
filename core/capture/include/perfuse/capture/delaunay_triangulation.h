// perfuse/capture/delaunay_triangulation.h — the Delaunay triangulation of 2-D points and Sibson's
// natural neighbour coordinates over it (docs/science.md §3: natural neighbour interpolation of the
// normalised skin table; thesis §3.4.1, [Sib81]). Implemented here: CGAL's is GPL and serves only as a bench
// peer.
//
// Robustness: the points are snapped to an integer lattice of 2^22 steps over their bounding box and every
// predicate (orientation, in-circle) is evaluated exactly in 64/128-bit integers, so the Bowyer–Watson
// insertion never sees an inconsistent answer. Points that snap to one lattice point are merged (the first
// one is kept; `vertex_of` maps every input point to its kept vertex). A super-triangle far outside the
// box (2^28 lattice steps) closes the hull; queries whose natural neighbours reach it are outside the
// points' convex hull (or within a sliver of it) and get no coordinates.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace perfuse::capture {

class DelaunayTriangulation {
 public:
  using Point = std::array<double, 2>;
  struct Triangle {
    std::array<int, 3> vertex;     // counter-clockwise; >= point count: a super-triangle vertex
    std::array<int, 3> neighbour;  // neighbour[k] is across the edge opposite vertex[k]; -1: none
  };
  // Scratch space for queries (one per thread).
  struct Workspace {
    std::vector<int> cavity, stack, boundary;
    std::vector<std::uint32_t> mark;
    std::uint32_t stamp = 0;
    int hint = -1;  // the triangle the last query ended in: the next walk starts there
  };

  // Throws Error(kInvalidArgument) for fewer than 3 points, a non-finite coordinate, or all points on one
  // line or one lattice point.
  explicit DelaunayTriangulation(const std::vector<Point>& points);

  // Sibson coordinates of q: (input point index, weight) with weights > 0 summing to 1, the point indices
  // being kept vertices. Returns false (and clears `out`) when q is outside the convex hull. A query on a
  // vertex gets that vertex with weight 1.
  bool sibson_coordinates(const Point& q, std::vector<std::pair<int, double>>* out,
                          Workspace& workspace) const;

  // The lattice position of a point (what the predicates see), in input units: for peers that must see
  // the same coordinates.
  Point snapped(const Point& p) const;
  int vertex_of(int point) const { return vertex_of_[point]; }
  // Triangles with all three vertices real (none of the super-triangle's).
  std::vector<std::array<int, 3>> triangles() const;

  // A point on the integer lattice the predicates run on.
  struct Lattice {
    std::int64_t x, y;
  };

 private:
  Lattice to_lattice(const Point& p) const;
  int locate(const Lattice& p, int start) const;
  // Triangles whose circumcircle holds p strictly, connected to `start`.
  void cavity(const Lattice& p, int start, Workspace& workspace) const;
  void insert(int vertex, Workspace& workspace);

  double origin_x_ = 0, origin_y_ = 0, scale_ = 1;  // lattice = (p − origin) · scale
  int point_count_ = 0;
  std::vector<Lattice> lattice_;  // per vertex (input points, then 3 super-triangle vertices)
  std::vector<int> vertex_of_;
  std::vector<Triangle> triangles_;
};

}  // namespace perfuse::capture
