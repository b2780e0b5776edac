"""What both backends' Rig and Divergence share: the folder and graph accessors written in terms of the
manifest, and the checks of mesh and frame arrays. perfuse.rig is the native pair, perfuse._numpy the
numpy one; perfuse.Rig / perfuse.Divergence are the pair perfuse.backend() names. No C library here."""

import os

import numpy

from ._handle import OwnedHandle


class RigBase(OwnedHandle):
    """A loaded, validated appearance rig folder (NAME.perfuse/). Make one with Rig.load."""

    _what = "perfuse.Rig"

    def __init__(self, *args, **kwargs):
        raise TypeError("load a rig with perfuse.Rig.load(folder)")

    def _located(self, folder):
        self._folder = os.path.abspath(os.fspath(folder))
        return self

    @property
    def folder(self):
        """The rig folder's absolute path (graph ops name their files relative to it)."""
        return self._folder

    def file_path(self, name):
        """The absolute path of a file the manifest or graph names (e.g. an op's "file")."""
        return os.path.join(self._folder, name)

    @property
    def graph(self):
        """The host graph: {"ops": [...], "outputs": {name: index}, "output": index}; hosts build their
        shading nodes from it (docs/rig.md, "The host graph")."""
        return self.manifest["graph"]

    @property
    def outputs(self):
        """The graph's output names: haemoglobin, melanin, and albedo / geometric_* when the rig has them."""
        return sorted(self.graph["outputs"])


class DivergenceBase:
    """The surface divergence operator of a rest mesh, built once and applied per frame (fast)."""

    _map_class = None  # the backend's Map, for per_texel

    def _keep_topology(self, face_sizes, face_vertices):
        self._face_sizes, self._face_vertices = face_sizes.astype(numpy.int64), face_vertices.astype(numpy.int64)
        self._raster_key, self._raster = None, None

    def per_texel(self, positions, uvs, face_uvs, size, padding=2):
        """Per-texel divergence of a frame: per_vertex baked through the rest mesh's UVs into a size × size
        Map "divergence" (unit "1"), NaN where no chart reaches — `perfuse geo divergence --per texel`'s
        mesh method (texel centres, fan triangles, `padding` texels of seam-aware padding). uvs: (#UV, 2)
        (u right, v up); face_uvs: a UV index per corner, in face_vertices' order (-1: none). For the
        geometric graph outputs (Rig.evaluate_output's `divergence`). The UV raster is kept for the
        next frame with the same UVs. Computed with numpy on both backends (perfuse._numpy.uv_raster)."""
        from ._numpy import uv_raster

        uvs = numpy.ascontiguousarray(uvs, dtype=numpy.float64)
        face_uvs = numpy.ascontiguousarray(face_uvs, dtype=numpy.int64)
        key = (int(size), int(padding), uvs.shape, uvs.tobytes(), face_uvs.tobytes())
        if key != self._raster_key:
            self._raster = uv_raster.rasterize_uv(self._face_sizes, self._face_vertices, uvs, face_uvs, int(size),
                                                  int(size), int(padding))
            self._raster_key = key
        texels = uv_raster.bake_vertex_values(self._raster, self.per_vertex(positions), int(size), int(size))
        result = self._map_class.from_array(texels, ["divergence"])
        result.unit = "1"
        return result


def _contiguous(array, dtype, parameter, columns=None):
    result = numpy.ascontiguousarray(array, dtype=dtype)
    if columns is not None and (result.ndim != 2 or result.shape[1] != columns):
        raise ValueError(f"{parameter} must have shape (N, {columns}), got {numpy.shape(array)}")
    return result


def mesh_in(rest_positions, face_sizes, face_vertices):
    """Divergence's arguments as contiguous (V, 3) float32, (F,) and (corners,) C int arrays."""
    rest = _contiguous(rest_positions, numpy.float32, "rest_positions", 3)
    sizes = _contiguous(face_sizes, numpy.intc, "face_sizes")
    corners = _contiguous(face_vertices, numpy.intc, "face_vertices")
    if sizes.ndim != 1 or corners.ndim != 1 or int(sizes.sum()) != corners.size:
        raise ValueError(f"face_sizes must sum to the number of face_vertices ({int(sizes.sum())} != "
                         f"{corners.size})")
    return rest, sizes, corners


def frame_in(positions, out, vertex_count):
    """per_vertex's arguments: the frame as contiguous (V, 3) float32, and `out` checked (or made)."""
    frame = _contiguous(positions, numpy.float32, "positions", 3)
    if out is None:
        out = numpy.empty(vertex_count, dtype=numpy.float32)
    elif out.dtype != numpy.float32 or out.shape != (vertex_count,) or not out.flags.c_contiguous:
        raise ValueError(f"out must be a contiguous float32 array of shape ({vertex_count},)")
    return frame, out
