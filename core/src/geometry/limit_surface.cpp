#include "perfuse/geometry/limit_surface.h"

#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/patchTable.h>
#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/ptexIndices.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "triangles.h"

namespace perfuse::geometry {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

namespace {

// A point OpenSubdiv's PrimvarRefiner and local-point stencils can combine.
struct Point {
  double p[3];
  void Clear(void* = nullptr) { p[0] = p[1] = p[2] = 0; }
  void AddWithWeight(const Point& src, double weight) {
    p[0] += weight * src.p[0];
    p[1] += weight * src.p[1];
    p[2] += weight * src.p[2];
  }
};

}  // namespace

struct LimitSurface::Impl {
  std::unique_ptr<Far::TopologyRefiner> refiner;
  std::unique_ptr<Far::PatchTable> patches;
  std::unique_ptr<Far::PatchMap> patch_map;
  std::unique_ptr<Far::PtexIndices> ptex;
  std::vector<int> face_sizes;
  std::vector<Point> points;  // refined vertices of every level, then local points
  int vertex_count = 0;

  void refine_points(const std::vector<Vec3>& positions) {
    const int total = refiner->GetNumVerticesTotal();
    points.resize(total + patches->GetNumLocalPoints());
    for (int v = 0; v < vertex_count; ++v)
      points[v] = {{positions[v][0], positions[v][1], positions[v][2]}};
    Far::PrimvarRefinerReal<double> primvar(*refiner);
    Point* src = points.data();
    for (int level = 1; level <= refiner->GetMaxLevel(); ++level) {
      Point* dst = src + refiner->GetLevel(level - 1).GetNumVertices();
      primvar.Interpolate(level, src, dst);
      src = dst;
    }
    // The local points' stencils are double, as the patches (SetPatchPrecision<double>): through
    // their own table, not PatchTable::ComputeLocalPointValues, which reads them as float (UBSan's vptr
    // check found that: a StencilTableReal<double> called as StencilTableReal<float>).
    if (patches->GetNumLocalPoints() > 0)
      patches->GetLocalPointStencilTable<double>()->UpdateValues(points.data(), points.data() + total);
  }
};

LimitSurface::LimitSurface(const Mesh& cage, const LimitSurfaceOptions& options)
    : impl_(std::make_unique<Impl>()) {
  check_mesh(cage, "subdivision cage");
  if (options.isolation_level < 1 || options.isolation_level > 10) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("limit surface: isolation_level must be 1..10, got {}", options.isolation_level));
  }
  if (cage.face_count() == 0)
    throw Error(ErrorCode::kInvalidArgument, "limit surface: the cage has no faces");
  for (int v = 0; v < cage.vertex_count(); ++v) {
    if (!detail::finite(cage.positions[v])) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("limit surface: cage vertex {} has a NaN or infinite position", v));
    }
  }
  Impl& d = *impl_;
  d.vertex_count = cage.vertex_count();
  d.face_sizes.resize(cage.face_count());
  for (int f = 0; f < cage.face_count(); ++f)
    d.face_sizes[f] = cage.face_size(f);

  Far::TopologyDescriptor descriptor;
  descriptor.numVertices = cage.vertex_count();
  descriptor.numFaces = cage.face_count();
  descriptor.numVertsPerFace = d.face_sizes.data();
  descriptor.vertIndicesPerFace = cage.face_vertices.data();
  Sdc::Options sdc;
  sdc.SetVtxBoundaryInterpolation(options.interpolate_boundary ? Sdc::Options::VTX_BOUNDARY_EDGE_ONLY
                                                               : Sdc::Options::VTX_BOUNDARY_NONE);
  using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  d.refiner.reset(Factory::Create(descriptor, Factory::Options(Sdc::SCHEME_CATMARK, sdc)));
  if (!d.refiner) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("limit surface: OpenSubdiv rejected the cage ({} vertices, {} faces): non-manifold or "
                    "degenerate topology",
                    cage.vertex_count(), cage.face_count()));
  }
  Far::PatchTableFactory::Options patch_options(options.isolation_level);
  patch_options.SetPatchPrecision<double>();
  patch_options.endCapType = Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS;
  d.refiner->RefineAdaptive(patch_options.GetRefineAdaptiveOptions());
  d.patches.reset(Far::PatchTableFactory::Create(*d.refiner, patch_options));
  d.patch_map = std::make_unique<Far::PatchMap>(*d.patches);
  d.ptex = std::make_unique<Far::PtexIndices>(*d.refiner);
  d.refine_points(cage.positions);
}

LimitSurface::~LimitSurface() = default;
LimitSurface::LimitSurface(LimitSurface&&) noexcept = default;
LimitSurface& LimitSurface::operator=(LimitSurface&&) noexcept = default;

int LimitSurface::face_count() const {
  return static_cast<int>(impl_->face_sizes.size());
}

void LimitSurface::set_positions(const std::vector<Vec3>& positions) {
  if (static_cast<int>(positions.size()) != impl_->vertex_count) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("limit surface: {} positions for a cage of {} vertices", positions.size(),
                            impl_->vertex_count));
  }
  impl_->refine_points(positions);
}

LimitPoint LimitSurface::evaluate(int face, double u, double v, int sub_face) const {
  const Impl& d = *impl_;
  if (face < 0 || face >= face_count()) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("limit surface: face {} is out of range (the cage has {} faces)", face, face_count()));
  }
  const int n = d.face_sizes[face];
  const int sub_faces = n == 4 ? 1 : n;
  if (sub_face < 0 || sub_face >= sub_faces) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("limit surface: face {} has {} corners, so sub_face must be 0..{}, got {}", face,
                            n, sub_faces - 1, sub_face));
  }
  if (!(u >= 0 && u <= 1 && v >= 0 && v <= 1)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("limit surface: (u, v) = ({}, {}) is outside [0, 1]²", u, v));
  }
  const int ptex_face = d.ptex->GetFaceId(face) + sub_face;
  const Far::PatchTable::PatchHandle* handle = d.patch_map->FindPatch(ptex_face, u, v);
  if (handle == nullptr) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("limit surface: face {} has no limit patch (a boundary face without boundary "
                            "interpolation?)",
                            face));
  }
  double wp[20], wu[20], wv[20];
  d.patches->EvaluateBasis(*handle, u, v, wp, wu, wv);
  const Far::ConstIndexArray cvs = d.patches->GetPatchVertices(*handle);
  // OpenSubdiv 3.5 scales the derivatives on a sub-face of a non-quad face by 2^depth where the sub-face's
  // own parameter needs 2^(depth − 1) (checked against finite differences in the tests).
  const double scale = d.patches->GetPatchParam(*handle).NonQuadRoot() ? 0.5 : 1.0;
  LimitPoint point{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < cvs.size(); ++i) {
    const Point& cv = d.points[cvs[i]];
    for (int k = 0; k < 3; ++k) {
      point.position[k] += wp[i] * cv.p[k];
      point.du[k] += scale * wu[i] * cv.p[k];
      point.dv[k] += scale * wv[i] * cv.p[k];
    }
  }
  return point;
}

}  // namespace perfuse::geometry
