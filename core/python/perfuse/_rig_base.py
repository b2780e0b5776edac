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
