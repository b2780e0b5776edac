"""What both backends' Rig and Divergence share: the folder and graph accessors written in terms of the
manifest, and the checks of mesh and frame arrays. perfuse.rig is the native pair, perfuse._numpy the
numpy one; perfuse.Rig / perfuse.Divergence are the pair perfuse.backend() names. No C library here."""

import operator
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

    def _keep_topology(self, face_sizes, face_vertices):
        self._face_sizes, self._face_vertices = face_sizes, face_vertices
        self._layout_key = None

    def per_texel(self, positions, uvs, face_uvs, size, padding=2):
        """Per-texel divergence of a frame: per_vertex interpolated over the rest mesh's UV layout, as
        `perfuse geo divergence --per texel` (mesh method) bakes it — a Map "divergence" (unit "1") of
        size texels (an int for a square, or (width, height)), NaN outside the charts and their `padding`
        texels of seam-aware gutter. uvs: (#UV, 2), u right, v up; face_uvs: a UV index per corner, in
        face_vertices' order (-1: none). The layout is rasterised once and kept while uvs, face_uvs, size
        and padding stay the same (perfuse_divergence_set_uv_layout). For the geometric graph outputs
        (Rig.evaluate_output's `divergence`) and geometric_haemoglobin."""
        layout = uv_layout_in(uvs, face_uvs, size, padding)
        if layout[-1] != self._layout_key:
            self._layout_key = None
            self._set_uv_layout(*layout[:-1])
            self._layout_key = layout[-1]
        frame, _ = frame_in(positions, None, self.vertex_count)
        return self._per_texel(frame)


def uv_layout_in(uvs, face_uvs, size, padding):
    """per_texel's layout arguments: uvs (#UV, 2) float32 (what the C ABI takes), face_uvs C ints, width,
    height, padding, and a key that tells one layout from another."""
    uvs = _contiguous(uvs, numpy.float32, "uvs", 2)
    face_uvs = _contiguous(face_uvs, numpy.intc, "face_uvs")
    if face_uvs.ndim != 1:
        raise ValueError(f"face_uvs must be one UV index per face corner, got shape {face_uvs.shape}")
    if numpy.ndim(size) == 0:
        width = height = operator.index(size)
    else:
        width, height = (operator.index(side) for side in size)
    padding = operator.index(padding)
    return uvs, face_uvs, width, height, padding, (width, height, padding, uvs.shape, uvs.tobytes(),
                                                  face_uvs.tobytes())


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
