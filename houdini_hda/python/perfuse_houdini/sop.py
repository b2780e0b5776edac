"""The cook of the Perfuse Divergence SOP (otls/perfuse_divergence.hda, section PythonCook).

Reads the points and polygons of input 1 (the geometry the SOP modifies, hou.pwd().geometry()) and of
the rest geometry on input 2, computes the core's per-vertex surface divergence (perfuse.Divergence,
thesis §8) and writes it to a float point attribute. Every problem (no rest input, a topology mismatch,
non-polygon primitives, a rig folder or β map that does not load, a bad attribute name) raises
hou.NodeError naming it, before anything is written, so the node shows the error and no partial
attribute exists.
"""

import hashlib
import re

import numpy

import hou
import perfuse

_ATTRIBUTE_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_operators = {}  # node path -> (rest key, perfuse.Divergence)
_rigs = {}       # rig folder -> perfuse.Rig


def geometry_arrays(geometry, what):
    """(points (P, 3) float32, polygon sizes, polygon point numbers) of a hou.Geometry."""
    points = numpy.asarray(geometry.pointFloatAttribValues("P"), dtype=numpy.float32).reshape(-1, 3)
    sizes, corners = [], []
    for prim in geometry.prims():
        if prim.type() != hou.primType.Polygon:
            raise hou.NodeError(f"{what}: primitive {prim.number()} is a {prim.type().name()}, not a polygon; "
                                f"convert it first (Convert SOP)")
        numbers = [point.number() for point in prim.points()]
        sizes.append(len(numbers))
        corners.extend(numbers)
    return points, numpy.asarray(sizes, dtype=numpy.intc), numpy.asarray(corners, dtype=numpy.intc)


def divergence_operator(node_path, rest):
    points, sizes, corners = rest
    key = hashlib.sha1(points.tobytes() + sizes.tobytes() + corners.tobytes()).hexdigest()
    cached = _operators.get(node_path)
    if cached is None or cached[0] != key:
        cached = _operators[node_path] = (key, perfuse.Divergence(points, sizes, corners))
    return cached[1]


def per_point_divergence(node_path, rest, frame):
    rest_points, rest_sizes, rest_corners = rest
    points, sizes, corners = frame
    if (len(points) != len(rest_points) or not numpy.array_equal(sizes, rest_sizes)
            or not numpy.array_equal(corners, rest_corners)):
        raise hou.NodeError(f"the input has {len(points)} points and {len(sizes)} polygons, the rest geometry "
                            f"{len(rest_points)} points and {len(rest_sizes)} polygons (or other polygon point "
                            f"lists): their topology must match")
    return divergence_operator(node_path, rest).per_vertex(points)


def load_rig(folder):
    if folder not in _rigs:
        try:
            _rigs[folder] = perfuse.Rig.load(folder)
        except (perfuse.PerfuseError, OSError) as error:
            raise hou.NodeError(f"Rig Folder: cannot load {folder}: {error}") from None
    return _rigs[folder]


def check_beta(path):
    try:
        perfuse.load(path)
    except (perfuse.PerfuseError, OSError) as error:
        raise hou.NodeError(f"Beta Map: cannot read {path}: {error}") from None


def cook(node):
    geometry = node.geometry()
    rest_node = node.input(1)
    if rest_node is None:
        raise hou.NodeError("connect the rest geometry (same points and polygons) to the second input")
    attribute = node.evalParm("attribute").strip()
    if not _ATTRIBUTE_NAME.match(attribute):
        raise hou.NodeError(f"Output Attribute: {attribute!r} is not a valid attribute name")
    rig_folder = node.evalParm("rig").strip()
    if rig_folder:
        load_rig(rig_folder)
    beta = node.evalParm("beta").strip()
    if beta:
        check_beta(beta)
    rest = geometry_arrays(rest_node.geometry(), "rest geometry (input 2)")
    frame = geometry_arrays(geometry, "input 1")
    try:
        values = per_point_divergence(node.path(), rest, frame)
    except perfuse.PerfuseError as error:
        raise hou.NodeError(f"divergence: {error}") from None
    existing = geometry.findPointAttrib(attribute)
    if existing is None:
        geometry.addAttrib(hou.attribType.Point, attribute, 0.0)
    elif existing.dataType() != hou.attribData.Float or existing.size() != 1:
        raise hou.NodeError(f"Output Attribute: the input already has a point attribute {attribute} that is "
                            f"not a single float")
    geometry.setPointFloatAttribValues(attribute, tuple(float(v) for v in values))
