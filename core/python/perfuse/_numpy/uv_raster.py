"""Per-vertex values baked to texels through the rest mesh's UVs, with numpy: core/src/geometry/
rasterize_uv.cpp and bake_vertex_values.cpp (the `perfuse geo divergence --per texel` mesh method).

Texel (x, y) of a W × H texture is centred at u = (x + 0.5) / W, v = 1 − (y + 0.5) / H. A texel whose
centre is inside a UV triangle (the fan of each polygon) maps to it with its barycentric coordinates; a
texel outside every triangle but within `padding` texels of one maps to the closest point of the nearest
(seam-aware padding, perfuse/geometry/rasterize_uv.h). Where several triangles claim a texel, the core
keeps the first with the best score — the smallest −(smallest barycentric) inside, else the distance,
as floats — in triangle order; here every (triangle, texel) candidate is scored at once and that same
owner is picked by sorting. Texels no triangle claims are NaN.
"""

import numpy

from .report import error
from .triangles import fan_triangles
from ..errors import InvalidArgumentError


def _corner_uvs(face_sizes, face_uvs):
    """(#T, 3) UV indices of the fan triangles, and whether each triangle's face has a UV at every corner."""
    offsets = numpy.concatenate([[0], numpy.cumsum(face_sizes)])
    face_has_uvs = numpy.minimum.reduceat(face_uvs, offsets[:-1]) >= 0
    return fan_triangles(face_sizes, face_uvs), numpy.repeat(face_has_uvs, face_sizes - 2)


def rasterize_uv(face_sizes, face_vertices, uvs, face_uvs, width, height, padding=2):
    """The UV raster: (texel triangle (#texels, -1 for none), texel barycentrics (#texels, 3) float32,
    triangle vertices (#T, 3)), texels row-major from the top row."""
    if width <= 0 or height <= 0 or width * height > (1 << 30):
        raise error(InvalidArgumentError, f"rasterize_uv: texture size {width} x {height} must be positive and at "
                    f"most 2^30 texels")
    if padding < 0:
        raise error(InvalidArgumentError, f"rasterize_uv: padding must be >= 0, got {padding}")
    uvs = numpy.asarray(uvs, dtype=numpy.float64)
    face_uvs = numpy.asarray(face_uvs, dtype=numpy.int64)
    if uvs.ndim != 2 or uvs.shape[1] != 2 or face_uvs.shape != face_vertices.shape:
        raise error(InvalidArgumentError, f"uvs must be (#UV, 2) and face_uvs one index per corner "
                    f"({face_vertices.size}), got {uvs.shape} and {face_uvs.shape}")
    if ((face_uvs < -1) | (face_uvs >= len(uvs))).any():
        corner = int(numpy.nonzero((face_uvs < -1) | (face_uvs >= len(uvs)))[0][0])
        raise error(InvalidArgumentError, f"mesh: corner {corner} names UV {face_uvs[corner]}, expected "
                    f"0..{len(uvs) - 1}")
    triangle_vertices = fan_triangles(face_sizes, face_vertices)
    triangle_uvs, usable = _corner_uvs(face_sizes, face_uvs)
    # Texel-centre coordinates of the corners.
    q = numpy.stack([uvs[triangle_uvs, 0] * width - 0.5, (1 - uvs[triangle_uvs, 1]) * height - 0.5], axis=-1)
    q = numpy.where(usable[:, None, None], q, 0.0)
    area2 = ((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1]) -
             (q[:, 2, 0] - q[:, 0, 0]) * (q[:, 1, 1] - q[:, 0, 1]))
    usable &= (numpy.abs(area2) > 1e-12) & numpy.isfinite(area2)
    texel_triangle = numpy.full(width * height, -1, dtype=numpy.int64)
    texel_barycentric = numpy.zeros((width * height, 3), dtype=numpy.float32)
    texel_score = numpy.full(width * height, numpy.inf, dtype=numpy.float32)
    triangles = numpy.nonzero(usable)[0]
    low = numpy.maximum(0, numpy.ceil(q[triangles].min(axis=1) - padding)).astype(numpy.int64)
    high = numpy.minimum([width - 1, height - 1], numpy.floor(q[triangles].max(axis=1) + padding)).astype(numpy.int64)
    spans = numpy.maximum(high - low + 1, 0)
    counts = spans[:, 0] * spans[:, 1]
    # Batches of triangles, in order, of about a million candidates each (memory); a later batch takes a
    # texel only with a strictly better score, as a later triangle does in the core.
    batch_ends = numpy.searchsorted(numpy.cumsum(counts), numpy.arange(1, 1 + counts.sum() // _BATCH) * _BATCH)
    for begin, end in zip(numpy.concatenate([[0], batch_ends]), numpy.concatenate([batch_ends, [triangles.size]])):
        if end > begin:
            texel, owner, score, weights = _candidates(q, area2, triangles[begin:end], low[begin:end],
                                                       spans[begin:end], counts[begin:end], width, padding)
            better = score < texel_score[texel]
            texel, owner, score, weights = texel[better], owner[better], score[better], weights[better]
            texel_score[texel], texel_triangle[texel] = score, owner
            texel_barycentric[texel] = weights.astype(numpy.float32)
    return texel_triangle, texel_barycentric, triangle_vertices


_BATCH = 1 << 20


def _sortable(score):
    """float32 scores as uint32 keys in the same order (sign flipped, negatives' bits inverted)."""
    bits = score.view(numpy.uint32)
    return numpy.where(bits >> 31, ~bits, bits | numpy.uint32(1 << 31))


def _candidates(q, area2, triangles, low, spans, counts, width, padding):
    """Every (triangle, texel) candidate of the triangles' padded boxes, scored; reduced to one winner per
    texel (the smallest float score, the first triangle on ties): (texel, triangle, score, weights)."""
    owner = numpy.repeat(triangles, counts)
    local = numpy.arange(owner.size) - numpy.repeat(numpy.cumsum(counts) - counts, counts)
    span_x = numpy.maximum(numpy.repeat(spans[:, 0], counts), 1)
    px = (numpy.repeat(low[:, 0], counts) + local % span_x).astype(numpy.float64)
    py = (numpy.repeat(low[:, 1], counts) + local // span_x).astype(numpy.float64)
    ax, ay, bx, by, cx, cy = (q[:, k, axis][owner] for k in range(3) for axis in range(2))
    twice = area2[owner]
    # rasterize_uv.cpp's barycentric(), term for term (the same rounding).
    w0 = ((bx - px) * (cy - py) - (cx - px) * (by - py)) / twice
    w1 = ((cx - px) * (ay - py) - (ax - px) * (cy - py)) / twice
    w2 = 1 - w0 - w1
    smallest = numpy.minimum(numpy.minimum(w0, w1), w2)
    inside = smallest >= 0
    score = numpy.where(inside, -smallest, numpy.inf)
    weights = numpy.stack([w0, w1, w2], axis=1)
    if padding > 0:
        outside = numpy.nonzero(~inside)[0]
        x, y = px[outside], py[outside]
        corners = [(ax[outside], ay[outside]), (bx[outside], by[outside]), (cx[outside], cy[outside])]
        best = numpy.full(outside.size, numpy.inf)
        closest = numpy.zeros((outside.size, 3))
        for e in range(3):  # the closest point on each edge; a strictly nearer later edge replaces it
            (sx, sy), (ex, ey) = corners[e], corners[(e + 1) % 3]
            dx, dy = ex - sx, ey - sy
            length2 = dx * dx + dy * dy
            with numpy.errstate(invalid="ignore", divide="ignore"):
                s = numpy.where(length2 > 0, numpy.clip(((x - sx) * dx + (y - sy) * dy) / length2, 0.0, 1.0), 0.0)
            on_x, on_y = sx + s * dx, sy + s * dy
            d2 = (on_x - x) * (on_x - x) + (on_y - y) * (on_y - y)
            nearer = d2 < best
            best = numpy.where(nearer, d2, best)
            closest[nearer] = 0.0
            closest[nearer, e] = 1 - s[nearer]
            closest[nearer, (e + 1) % 3] = s[nearer]
        distance = numpy.sqrt(best)
        near = distance <= padding
        score[outside[near]] = distance[near]
        weights[outside] = closest
    score = score.astype(numpy.float32)  # the core compares float scores
    keep = numpy.nonzero(numpy.isfinite(score))[0]
    texel = (py[keep] * width + px[keep]).astype(numpy.int64)
    # Sorted by (texel, score), stable: candidates are in triangle order, so ties keep the first triangle.
    key = (texel.astype(numpy.uint64) << numpy.uint64(32)) | _sortable(score[keep]).astype(numpy.uint64)
    order = numpy.argsort(key, kind="stable")
    sorted_texel = texel[order]
    first = numpy.concatenate([[True], sorted_texel[1:] != sorted_texel[:-1]]) if order.size else order.astype(bool)
    chosen = keep[order[first]]
    return sorted_texel[first], owner[chosen], score[chosen], weights[chosen]


def bake_vertex_values(raster, values, width, height):
    """bake_vertex_values.h for one channel: each texel the barycentric mix of its triangle's vertex
    values ((#V,) floats), NaN where no triangle maps to it. Returns (height, width) float32."""
    texel_triangle, texel_barycentric, triangle_vertices = raster
    values = numpy.asarray(values, dtype=numpy.float64)
    out = numpy.full(width * height, numpy.nan, dtype=numpy.float32)
    covered = texel_triangle >= 0
    corners = triangle_vertices[texel_triangle[covered]]
    weights = texel_barycentric[covered].astype(numpy.float64)
    out[covered] = (weights * values[corners]).sum(axis=1)
    return out.reshape(height, width)
