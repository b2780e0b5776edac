// perfuse/capture/skin_inversion.h — chromophore inversion (docs/science.md §3, thesis §3.4): a calibrated,
// cross-polarised photo → per-pixel melanin, haemoglobin, shading d and a confidence map.
//
// Both the skin LUT (perfuse/spectral/skin_lut.h) and each pixel o = d · k are normalised to remove d:
//   spherical: k / |k|, a point on the unit sphere, given 2-D coordinates by orthographic projection onto
//              the plane tangent to the sphere at the table's mean direction (injective on that
//              hemisphere, and nearly isometric over the small cap skin covers);
//   cotton:    (G/R, B/R).
// The table's (melanin, haemoglobin) grid mapped into that plane is a 2-D mesh (two triangles per cell).
// Locating a colour in the mesh finds every (m, h) that gives it: more than one distinct solution is a
// fold (metamerism), none is out of gamut. The methods map a colour to continuous table indices:
//   mesh:     barycentric inverse in the triangle found (the dominant-orientation sheet at a fold);
//   natural:  Sibson natural neighbour interpolation over the Delaunay triangulation of the table points
//             (an answer more than one cell from the mesh inverse's also flags a fold: its natural
//             neighbours then come from another sheet of the table and blend metamers);
//   nearest:  the nearest table point (k-d tree, nanoflann);
//   bilinear: the inverse of the bilinear map of the table cell found (Cotton only: the thesis' bilinear
//             needs a table that stays monotonic, which the spherical one does not).
// Shading follows as d = |o| / |k(m, h)|, k bilinear in the table at the indices found.
//
// Speed: a dense inverse grid over the normalised plane holds each method's answer at its nodes; a pixel
// inside a grid cell whose four nodes are clean (one solution, in gamut, no fold or table boundary in the
// cell) is one bilinear lookup, every other pixel is solved exactly. Errors: perfuse::Error naming the
// file, channel or parameter.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/capture/delaunay_triangulation.h"
#include "perfuse/image/map.h"
#include "perfuse/spectral/skin_lut.h"

namespace perfuse {
class Progress;
}

namespace perfuse::capture {

enum class Normalisation { kSpherical, kCotton };
enum class InversionMethod { kMesh, kNatural, kNearest, kBilinear };
Normalisation parse_normalisation(std::string_view text);       // "spherical" or "cotton"
InversionMethod parse_inversion_method(std::string_view text);  // "mesh", "natural", "nearest", "bilinear"
const char* normalisation_name(Normalisation normalisation);
const char* inversion_method_name(InversionMethod method);

// Per-pixel flags, the bits of the confidence file's "flags" channel.
enum InversionFlag : std::uint8_t {
  kFlagFold = 1,        // more than one (m, h) gives this colour (metamerism)
  kFlagOutOfGamut = 2,  // no table colour matches: the value is the nearest table point's
  kFlagDark = 4,        // brightest channel below the dark level
  kFlagSaturated = 8,   // a channel at or above the saturation level
  kFlagMasked = 16,     // outside the skin mask
  kFlagInvalid = 32,    // a NaN or negative channel, or no normalised colour (R = 0 for Cotton)
  // With kFlagFold: which of the fold's solutions was chosen, and how (InversionOptions::resolve_folds,
  // InversionOptions::shading). A fold pixel with neither is unresolved (the dominant-orientation sheet).
  kFlagFoldByContinuity = 64,  // the solution closest to its decided neighbours (region growing)
  kFlagFoldByShading = 128,    // the solution whose |k| matches the known shading
};

// The skin LUT in normalised coordinates.
class NormalisedSkinTable {
 public:
  // `lut` as `perfuse lut build` writes it (R, G, B; axes in metadata); `source` names it in messages.
  NormalisedSkinTable(const image::Map& lut, Normalisation normalisation, std::string_view source);

  // 2-D normalised coordinates of an RGB; false when it has none (see kFlagInvalid).
  bool normalise(double r, double g, double b, double* x, double* y) const {
    if (normalisation_ == Normalisation::kCotton) {
      if (!(r > 0)) return false;
      *x = g / r, *y = b / r;
      return true;
    }
    const double length = std::sqrt(r * r + g * g + b * b);
    if (!(length > 0)) return false;
    const double u0 = r / length, u1 = g / length, u2 = b / length;
    if (u0 * centre_[0] + u1 * centre_[1] + u2 * centre_[2] <= 0) return false;  // the far hemisphere
    *x = u0 * axis_x_[0] + u1 * axis_x_[1] + u2 * axis_x_[2];
    *y = u0 * axis_y_[0] + u1 * axis_y_[1] + u2 * axis_y_[2];
    return true;
  }

  Normalisation normalisation() const { return normalisation_; }
  // The spherical projection's frame (the table's mean direction and the tangent plane's axes).
  const std::array<double, 3>& centre() const { return centre_; }
  const std::array<double, 3>& axis_x() const { return axis_x_; }
  const std::array<double, 3>& axis_y() const { return axis_y_; }
  const spectral::SkinLutAxes& axes() const { return axes_; }
  int melanin_count() const { return axes_.melanin.count; }
  int haemoglobin_count() const { return axes_.haemoglobin.count; }
  // Normalised coordinates of table point (m, h), stored at h · melanin_count + m.
  const std::vector<std::array<double, 2>>& points() const { return points_; }
  // |k| at continuous indices (bilinear in the table's RGB).
  double rgb_length(double melanin_index, double haemoglobin_index) const;
  // The table's RGB at continuous indices (bilinear).
  std::array<double, 3> rgb(double melanin_index, double haemoglobin_index) const;
  const std::string& camera() const { return camera_; }
  const std::string& light() const { return light_; }

 private:
  Normalisation normalisation_;
  spectral::SkinLutAxes axes_;
  std::vector<std::array<float, 3>> rgb_;
  std::vector<std::array<double, 2>> points_;
  std::array<double, 3> centre_{}, axis_x_{}, axis_y_{};
  std::string camera_, light_;
};

// One inverse: continuous table indices (NaN: none) and what the table mesh says about the colour.
struct InverseSample {
  double melanin_index = NAN, haemoglobin_index = NAN;
  int solutions = 0;       // distinct table-mesh solutions; 0: out of gamut
  std::uint8_t flags = 0;  // kFlagFold, kFlagOutOfGamut
};

struct InverseOptions {
  InversionMethod method = InversionMethod::kMesh;
  // Dense inverse grid nodes per side (0: solve every pixel exactly). docs/inversion.md measures the
  // error against the exact inverse per resolution.
  int grid_resolution = 1024;
  int nthreads = 0;
  Progress* progress = nullptr;  // advanced once per grid row while the grid is built
};

// The inverse of one table for one method: table mesh, k-d tree, Delaunay triangulation (natural), dense
// grid. Build once, invert many photos; const methods are thread-safe.
class SkinInverse {
 public:
  // Throws Error(kInvalidArgument) for bilinear with spherical normalisation, or a table whose mesh has
  // no area.
  SkinInverse(NormalisedSkinTable table, const InverseOptions& options);
  ~SkinInverse();
  SkinInverse(SkinInverse&&) noexcept;

  const NormalisedSkinTable& table() const { return table_; }
  InversionMethod method() const { return method_; }
  int grid_resolution() const { return grid_resolution_; }

  // Scratch space for solve / lookup (one per thread).
  struct Workspace {
    struct Hit {
      int triangle;
      double melanin_index, haemoglobin_index;
    };
    std::vector<Hit> hits, solutions;
    std::vector<std::pair<int, double>> sibson;
    DelaunayTriangulation::Workspace delaunay;
  };
  std::unique_ptr<Workspace> workspace() const;

  // The method's exact answer at normalised coordinates (x, y).
  InverseSample solve(double x, double y, Workspace& workspace) const;
  // Through the dense grid where its cell is clean, else solve(); `exact` (optional) tells which.
  InverseSample lookup(double x, double y, Workspace& workspace, bool* exact = nullptr) const;
  // Nearest only: where grid_values() failed because the four nodes have different nearest table points
  // but the cell is otherwise clean, the k-d tree's answer without the mesh search (false: solve()).
  bool clean_cell_nearest(double x, double y, float* melanin, float* haemoglobin, float* rgb_length) const;
  // Every distinct table-mesh solution at (x, y), as continuous indices (for tests and figures).
  std::vector<std::array<double, 2>> mesh_solutions(double x, double y) const;
  // The same into `out` (cleared first) through `workspace`: the candidates a fold resolution picks from,
  // dominant-orientation sheet first; solutions closer than `distinct_cells` are one (the fold flag's rule
  // is 1 cell; the fold choice keeps both sheets near a crease, where they differ in slope, not value).
  void mesh_solutions(double x, double y, Workspace& workspace, std::vector<std::array<double, 2>>* out,
                      double distinct_cells = 1.0) const;

  // Local conditioning of the table map at continuous indices: the smallest singular value of the
  // Jacobian of the colour's direction k / |k| (unit sphere, radians) with respect to the relative
  // chromophore changes (d ln m, d ln h), bilinear between the table's nodes (central differences there).
  // A colour-direction error ε gives a relative chromophore error of at most ε / conditioning. Zero on a
  // fold's crease and where every haemoglobin gives one colour.
  double conditioning(double melanin_index, double haemoglobin_index) const;
  // The graded confidence of a clean solution: min(1, conditioning / kReferenceConditioning), i.e. 1 where
  // a colour-direction error of kReferenceColourError costs at most kReferenceRelativeError (docs/
  // inversion.md), falling to 0 at a crease.
  double conditioning_confidence(double melanin_index, double haemoglobin_index) const;
  static constexpr double kReferenceColourError = 2e-5, kReferenceRelativeError = 0.01;
  static constexpr double kReferenceConditioning = kReferenceColourError / kReferenceRelativeError;
  // Triangles of the table mesh (index triples into table().points()) and whether each is folded over
  // (orientation opposite to the table's dominant one).
  const std::vector<std::array<int, 3>>& mesh_triangles() const;
  const std::vector<bool>& folded_triangles() const;

  // The dense grid's values at (x, y) where its cell is clean (four clean nodes; for nearest, four nodes
  // with one nearest table point): melanin, haemoglobin and |k| blended bilinearly. False otherwise (then
  // solve()). The per-pixel hot path.
  // The dense grid as the vectorised per-pixel pass reads it (invert_photo): nodes of four floats
  // (melanin, haemoglobin, |k|, conditioning confidence) row by row, and per cell 1 where grid_values()
  // blends the four nodes (stored with three bytes of padding, so a 32-bit gather may read any cell). Empty
  // (nodes = nullptr) without a grid and for nearest, whose grid answers are not blends.
  struct GridView {
    const float* nodes = nullptr;
    const std::uint8_t* blend_cells = nullptr;
    int resolution = 0;
    double x0 = 0, y0 = 0, scale_x = 1, scale_y = 1;
  };
  GridView grid_view() const;

  bool grid_values(double x, double y, float* melanin, float* haemoglobin, float* rgb_length,
                   float* confidence = nullptr) const {
    if (grid_resolution_ < 2) return false;
    const double fx = (x - grid_x0_) * grid_scale_x_, fy = (y - grid_y0_) * grid_scale_y_;
    if (!(fx >= 0 && fy >= 0 && fx < grid_resolution_ - 1 && fy < grid_resolution_ - 1)) return false;
    const int i = static_cast<int>(fx), j = static_cast<int>(fy);
    const std::size_t cell = std::size_t(j) * (grid_resolution_ - 1) + i;
    const GridNode* n00 = &grid_[std::size_t(j) * grid_resolution_ + i];
    const GridNode *n10 = n00 + 1, *n01 = n00 + grid_resolution_, *n11 = n01 + 1;
    if (method_ == InversionMethod::kNearest) {
      const std::int32_t* k00 = &grid_key_[std::size_t(j) * grid_resolution_ + i];
      const std::int32_t* k01 = k00 + grid_resolution_;
      if (grid_exact_cell_[cell] || k00[0] < 0 || k00[0] != k00[1] || k00[0] != k01[0] || k00[0] != k01[1])
        return false;
      *melanin = n00->melanin, *haemoglobin = n00->haemoglobin, *rgb_length = n00->rgb_length;
      if (confidence) *confidence = n00->confidence;
      return true;
    }
    if (!grid_blend_cell_[cell]) return false;  // the one definition of a cell the grid blends
    const float s = static_cast<float>(fx - i), t = static_cast<float>(fy - j);
    const float w00 = (1 - s) * (1 - t), w10 = s * (1 - t), w01 = (1 - s) * t, w11 = s * t;
    *melanin = w00 * n00->melanin + w10 * n10->melanin + w01 * n01->melanin + w11 * n11->melanin;
    *haemoglobin =
        w00 * n00->haemoglobin + w10 * n10->haemoglobin + w01 * n01->haemoglobin + w11 * n11->haemoglobin;
    *rgb_length =
        w00 * n00->rgb_length + w10 * n10->rgb_length + w01 * n01->rgb_length + w11 * n11->rgb_length;
    if (confidence) {  // as nested lerps, so four nodes of confidence 1 blend to 1 exactly
      const float bottom = n00->confidence + s * (n10->confidence - n00->confidence);
      const float top = n01->confidence + s * (n11->confidence - n01->confidence);
      *confidence = bottom + t * (top - bottom);
    }
    return true;
  }

 private:
  struct Impl;
  struct GridNode {
    float melanin, haemoglobin, rgb_length;
    float confidence;  // conditioning_confidence() at the node's solution
  };
  void build_grid(const InverseOptions& options);
  void build_conditioning();

  NormalisedSkinTable table_;
  InversionMethod method_;
  int grid_resolution_;
  std::unique_ptr<Impl> impl_;
  std::vector<GridNode> grid_;
  std::vector<std::int32_t>
      grid_key_;  // per node: < 0 flagged (fold, out of gamut); nearest: the table point
  std::vector<float> node_conditioning_;       // conditioning() at the table's nodes
  std::vector<std::uint8_t> grid_exact_cell_;  // (resolution − 1)² cells: 1 = solve every pixel
  std::vector<std::uint8_t> grid_blend_cell_;  // (resolution − 1)² + 3: 1 = four clean nodes (not nearest)
  double grid_x0_ = 0, grid_y0_ = 0, grid_scale_x_ = 1, grid_scale_y_ = 1, grid_step_x_ = 1, grid_step_y_ = 1;
};

struct InversionOptions {
  // Folds: choose each fold pixel's solution among the table mesh's candidates so the maps stay continuous
  // with their decided neighbours (region growing from the unambiguous pixels, clearest choice first;
  // neighbours across a colour edge count little, so marks keep their own solutions). Off: every fold
  // pixel keeps the dominant-orientation sheet's answer, as before.
  bool resolve_folds = true;
  // Optional known shading d (one channel, the photo's size; any global scale: it is matched to the
  // clean pixels' shading first). At a fold, the candidate whose |k| · d matches |o| best is taken where
  // that choice is clear (kFlagFoldByShading); the rest go to the continuity pass.
  const image::Map* shading = nullptr;
  std::string shading_source = "shading";  // names it in messages
  double dark_level = 0.002;               // brightest channel below this (full scale = 1): kFlagDark
  // A channel at or above this: kFlagSaturated. Unset: 0.998 for integer photos, none for float ones.
  std::optional<double> saturation_level;
  int nthreads = 0;
  Progress* progress = nullptr;  // advanced once per row
};

struct InversionCounts {
  std::int64_t pixels = 0, masked = 0, invalid = 0, dark = 0, saturated = 0, fold = 0, out_of_gamut = 0,
               exact = 0;  // exact: pixels solved exactly rather than through the dense grid
  // Of the fold pixels: chosen by continuity, by the known shading, and left unresolved.
  std::int64_t fold_by_continuity = 0, fold_by_shading = 0, fold_unresolved = 0;
};

// melanin, haemoglobin (volume fractions), shading (d, in the photo's units over the table's) and
// confidence (channels "confidence" in [0, 1], "flags" (InversionFlag bits), "solutions"). Confidence:
// 0 where masked, invalid, dark, saturated or out of gamut; else c = conditioning_confidence() at the
// solution, times 0.9 (1 − r) at a fold resolved by continuity or shading (r: the chosen candidate's cost
// over the runner-up's, 0 for a clear choice, 1 for a tie), and c / max(2, solutions) at an unresolved fold.
// Masked and invalid pixels are NaN in the three value maps.
struct InversionMaps {
  image::Map melanin, haemoglobin, shading, confidence;
  InversionCounts counts;
};

// Inverts `photo` (linear camera RGB: channels R, G, B by name, else its first three) through `inverse`.
// `mask` (optional): one channel of the photo's size, skin where > 0.5. Throws Error(kInvalidArgument)
// naming `photo_source` / `mask_source` for fewer than 3 channels or a mask of another size.
InversionMaps invert_photo(const image::Map& photo, const SkinInverse& inverse, const image::Map* mask,
                           const InversionOptions& options, std::string_view photo_source = "photo",
                           std::string_view mask_source = "mask");
// The same into `out`, whose maps are reused when they have the photo's size (a sequence allocates once).
void invert_photo(InversionMaps& out, const image::Map& photo, const SkinInverse& inverse,
                  const image::Map* mask, const InversionOptions& options,
                  std::string_view photo_source = "photo", std::string_view mask_source = "mask");

}  // namespace perfuse::capture
