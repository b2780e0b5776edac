"""Surface divergence under the numpy backend: core/src/geometry/surface_divergence.cpp step for step.

Per fan triangle (corner 0, k, k + 1 of each polygon) of the rest mesh, the inverse metric G0⁻¹ (from
the edge Gram matrix [[a, b], [b, c]]); per frame, tr(U) − 2 = sqrt(tr(G0⁻¹ G1) + 2 sqrt(det G1 / det G0))
− 2 (perfuse/geometry/surface_divergence.h); a vertex's value is the rest-area-weighted mean of its
triangles' (areas rounded to float, as the core stores them). Degenerate rest triangles (area not above
1e-14 × the squared bounding-box diagonal) are skipped; a vertex without a usable triangle gets 0.
"""

import numpy

from . import uv_raster
from .map import Map
from .triangles import fan_triangles
from .report import error
from .._rig_base import DivergenceBase, frame_in, mesh_in
from ..errors import InternalError, InvalidArgumentError

__all__ = ["Divergence", "geometric_haemoglobin"]


def _squared_extent(positions):
    """The squared bounding-box diagonal (1 when it is 0 or not finite)."""
    low, high = positions.min(axis=0), positions.max(axis=0)
    d = float(numpy.dot(high - low, high - low))
    return d if numpy.isfinite(d) and d > 0 else 1.0


def _gram(positions, triangles):
    p0 = positions[triangles[:, 0]]
    e1, e2 = positions[triangles[:, 1]] - p0, positions[triangles[:, 2]] - p0
    return (numpy.einsum("ij,ij->i", e1, e1), numpy.einsum("ij,ij->i", e1, e2), numpy.einsum("ij,ij->i", e2, e2))


class Divergence(DivergenceBase):
    __doc__ = DivergenceBase.__doc__

    def __init__(self, rest_positions, face_sizes, face_vertices):
        """rest_positions: (V, 3) floats; face_sizes: corners per face; face_vertices: the faces' vertex
        indices one after another (as Blender's polygon loop_total / loop vertices hold them)."""
        rest, sizes, corners = mesh_in(rest_positions, face_sizes, face_vertices)
        vertex_count = rest.shape[0]
        if vertex_count <= 0 or sizes.size <= 0:
            raise error(InvalidArgumentError, "vertex_count and face_count must be positive")
        if (sizes < 3).any():
            raise error(InvalidArgumentError, "every face needs at least 3 corners")
        bad = numpy.nonzero((corners < 0) | (corners >= vertex_count))[0]
        if bad.size:
            raise error(InvalidArgumentError, f"rest mesh: corner {bad[0]} names vertex {corners[bad[0]]}, expected "
                        f"0..{vertex_count - 1}")
        positions = rest.astype(numpy.float64)
        not_finite = numpy.nonzero(~numpy.isfinite(positions).all(axis=1))[0]
        if not_finite.size:
            v = not_finite[0]
            x, y, z = (float(value) for value in positions[v])
            raise error(InvalidArgumentError, f"rest mesh: vertex {v} has a NaN or infinite position ({x}, {y}, {z})")
        self.vertex_count = vertex_count
        self._keep_topology(sizes.astype(numpy.int64), corners.astype(numpy.int64))
        self._triangles = fan_triangles(sizes.astype(numpy.int64), corners.astype(numpy.int64))
        a, b, c = _gram(positions, self._triangles)
        det = a * c - b * b  # (2 · area)²
        area = 0.5 * numpy.sqrt(numpy.maximum(det, 0.0))
        usable = area > 1e-14 * _squared_extent(positions)
        with numpy.errstate(divide="ignore", invalid="ignore"):
            self._inverse_metric = numpy.where(usable, numpy.stack([c / det, -2 * b / det, a / det, 1 / det]), 0.0)
        # Vertex → its triangles' rest areas, as floats, and 1 / Σ of those floats (0 without any).
        area32 = numpy.where(usable, area, 0.0).astype(numpy.float32).astype(numpy.float64)
        self._corner_vertices = self._triangles.ravel()
        self._corner_areas = numpy.repeat(area32, 3)
        total = numpy.bincount(self._corner_vertices, weights=self._corner_areas, minlength=vertex_count)
        with numpy.errstate(divide="ignore"):
            self._inverse_area = numpy.where(total > 0, 1.0 / total, 0.0)
        self._degenerate_triangle_count = int((~usable).sum())

    def _per_triangle(self, frame):
        """tr(U) − 2 per fan triangle ((#T,) float64) of a frame ((V, 3) float32)."""
        if frame.shape[0] != self.vertex_count:
            raise error(InvalidArgumentError, f"surface divergence: the frame has {frame.shape[0]} vertices, the "
                        f"rest mesh {self.vertex_count}")
        a, b, c = _gram(frame.astype(numpy.float64), self._triangles)
        m0, m1, m2, m3 = self._inverse_metric
        trace = m0 * a + m1 * b + m2 * c
        det_ratio = numpy.maximum((a * c - b * b) * m3, 0.0)
        with numpy.errstate(invalid="ignore"):
            value = numpy.where(m3 == 0, 0.0, numpy.sqrt(numpy.maximum(trace + 2 * numpy.sqrt(det_ratio), 0.0)) - 2)
        if not numpy.isfinite(value).all():
            triangle = int(numpy.nonzero(~numpy.isfinite(value))[0][0])
            for vertex in self._triangles[triangle]:
                if not numpy.isfinite(frame[vertex]).all():
                    raise error(InvalidArgumentError, f"surface divergence: frame vertex {vertex} has a NaN or "
                                f"infinite position")
            raise error(InternalError, f"surface divergence: triangle {triangle} is not finite")
        return value

    def _per_vertex(self, frame):
        """Per-vertex divergence (#V,) float64 of a frame ((V, 3) float32)."""
        per_triangle = numpy.repeat(self._per_triangle(frame), 3)
        sums = numpy.bincount(self._corner_vertices, weights=self._corner_areas * per_triangle,
                              minlength=self.vertex_count)
        return sums * self._inverse_area

    def per_vertex(self, positions, out=None):
        """Per-vertex divergence of a frame ((V, 3) floats, the rest's topology) relative to the rest."""
        frame, out = frame_in(positions, out, self.vertex_count)
        out[:] = self._per_vertex(frame)
        return out

    def _set_uv_layout(self, uvs, face_uvs, width, height, padding):
        """perfuse_divergence_set_uv_layout's checks, then the raster (uv_raster.py)."""
        if uvs.shape[0] <= 0:
            raise error(InvalidArgumentError, "uv_count must be positive")
        if not (0 < width <= 16384 and 0 < height <= 16384):
            raise error(InvalidArgumentError, "width and height must be in 1..16384 texels")
        if padding < 0:
            raise error(InvalidArgumentError, "padding must be >= 0 texels")
        if face_uvs.size != self._face_vertices.size:
            raise error(InvalidArgumentError, f"corner_uvs holds {face_uvs.size} UV indices, the rest mesh has "
                        f"{self._face_vertices.size} face corners (one index per corner, -1: none)")
        bad = numpy.nonzero((face_uvs < -1) | (face_uvs >= uvs.shape[0]))[0]
        if bad.size:
            raise error(InvalidArgumentError, f"rest mesh: corner {bad[0]} names UV {face_uvs[bad[0]]}, expected "
                        f"0..{uvs.shape[0] - 1}")
        self._raster = uv_raster.rasterize_uv(self._face_sizes, self._face_vertices, uvs.astype(numpy.float64),
                                              face_uvs.astype(numpy.int64), width, height, padding)
        self._raster_size = (width, height)

    def _per_texel(self, frame):
        width, height = self._raster_size
        texels = uv_raster.bake_vertex_values(self._raster, self._per_vertex(frame), width, height)
        return Map._of(texels[numpy.newaxis], ["divergence"], "Raw", "1")


def geometric_haemoglobin(neutral, beta, divergence):
    """The geometric model per texel (docs/science.md §6): H = neutral + β · divergence where β and the divergence are
    finite, the neutral elsewhere (divergence_haemoglobin.h, in float as the core computes it). Three Maps
    of one size, one channel each; the result is "haemoglobin" with the neutral's tags."""
    if neutral.channels != 1:
        raise error(InvalidArgumentError, f"divergence haemoglobin: the neutral map must have one channel, got "
                    f"{neutral.channels}")
    for what, map_ in (("beta", beta), ("divergence", divergence)):
        if (map_.width, map_.height, map_.channels) != (neutral.width, neutral.height, 1):
            raise error(InvalidArgumentError, f"divergence haemoglobin: {what} is {map_.width} x {map_.height} x "
                        f"{map_.channels}, expected {neutral.width} x {neutral.height} x 1 (the neutral's size)")
    b, d = numpy.asarray(beta.array[0], numpy.float32), numpy.asarray(divergence.array[0], numpy.float32)
    pixels = numpy.array(neutral.array, dtype=numpy.float32)
    both = numpy.isfinite(b) & numpy.isfinite(d)
    pixels[0][both] += b[both] * d[both]
    return Map._of(pixels, ["haemoglobin"], neutral.color_space, neutral.unit)
