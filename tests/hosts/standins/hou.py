"""A recorded stand-in for Houdini's `hou` module: exactly the calls the Perfuse SOP and its bake make,
with the signatures and exceptions of the Houdini 20 HOM reference (hou.pwd, hou.Node.input / evalParm /
path / geometry / geometryAtFrame, hou.Geometry.pointFloatAttribValues / prims / findPointAttrib /
findVertexAttrib / addAttrib / setPointFloatAttribValues, hou.Prim.type / points / number, hou.Point.number,
hou.attribType, hou.attribData, hou.primType, hou.NodeError, hou.OperationFailed,
hou.GeometryPermissionError, hou.InvalidSize, hou.hipFile.load, hou.node).

Test helpers (not hou API, prefixed standin_): StandInSop (a node with inputs and parameter values),
standin_geometry(points, polygons), standin_cook(node, cook) (runs a cook the way Houdini does: the
node's geometry starts as a copy of input 1's; a hou.NodeError puts the node in error and leaves no
output geometry).
"""

import numbers


class Error(Exception):
    def instanceMessage(self):
        return str(self)


class NodeError(Error):
    pass


class NodeWarning(Error):
    pass


class OperationFailed(Error):
    pass


class GeometryPermissionError(Error):
    pass


class InvalidSize(Error):
    pass


class EnumValue:
    def __init__(self, kind, name):
        self._kind, self._name = kind, name

    def name(self):
        return self._name

    def __repr__(self):
        return f"hou.{self._kind}.{self._name}"


class _Enum:
    def __init__(self, kind, *names):
        for name in names:
            setattr(self, name, EnumValue(kind, name))


attribType = _Enum("attribType", "Point", "Prim", "Vertex", "Global")
attribData = _Enum("attribData", "Float", "Int", "String", "Dict")
primType = _Enum("primType", "Polygon", "NURBSSurface", "BezierCurve", "Volume", "PackedPrim")


class Attrib:
    def __init__(self, name, data_type, size):
        self._name, self._type, self._size = name, data_type, size

    def name(self):
        return self._name

    def dataType(self):
        return self._type

    def size(self):
        return self._size


class Point:
    def __init__(self, number):
        self._number = number

    def number(self):
        return self._number


class Prim:
    def __init__(self, number, prim_type, point_numbers):
        self._number, self._type, self._points = number, prim_type, list(point_numbers)

    def number(self):
        return self._number

    def type(self):
        return self._type

    def points(self):
        return tuple(Point(n) for n in self._points)


class Geometry:
    def __init__(self, points=(), prims=(), read_only=False):
        self._points = [tuple(map(float, p)) for p in points]
        self._prims = [(t, list(ns)) for t, ns in prims]
        self._attribs = {}  # name -> (Attrib, values list)
        self.read_only = read_only
        self.calls = []
        self.standin_uv = None  # per-point (u, v): the point attribute "uv" (Houdini's is 3 floats: u, v, 0)

    def copy(self, read_only=False):
        other = Geometry(self._points, self._prims, read_only)
        other._attribs = {n: (a, list(v)) for n, (a, v) in self._attribs.items()}
        other.standin_uv = self.standin_uv
        return other

    def _writable(self):
        if self.read_only:
            raise GeometryPermissionError("Geometry is read-only.")

    def pointFloatAttribValues(self, name):
        self.calls.append(("pointFloatAttribValues", name))
        if not isinstance(name, str):
            raise TypeError("pointFloatAttribValues(name: str)")
        if name == "P":
            return tuple(c for p in self._points for c in p)
        if name == "uv" and self.standin_uv is not None:
            return tuple(c for u, v in self.standin_uv for c in (float(u), float(v), 0.0))
        if name not in self._attribs or self._attribs[name][0].dataType() is not attribData.Float:
            raise OperationFailed(f"Invalid attribute name: {name}")
        return tuple(self._attribs[name][1])

    def prims(self):
        return tuple(Prim(i, t, ns) for i, (t, ns) in enumerate(self._prims))

    def findPointAttrib(self, name):
        if not isinstance(name, str):
            raise TypeError("findPointAttrib(name: str)")
        if name == "uv" and self.standin_uv is not None:
            return Attrib("uv", attribData.Float, 3)
        entry = self._attribs.get(name)
        return None if entry is None else entry[0]

    def findVertexAttrib(self, name):
        if not isinstance(name, str):
            raise TypeError("findVertexAttrib(name: str)")
        return None  # the stand-in models point attributes only

    def addAttrib(self, attrib_type, name, default_value, transform_as_normal=False, create_local_variable=True):
        self.calls.append(("addAttrib", attrib_type, name, default_value))
        self._writable()
        if not isinstance(attrib_type, EnumValue) or attrib_type._kind != "attribType":
            raise TypeError("addAttrib: the first argument is a hou.attribType value")
        if attrib_type is not attribType.Point:
            raise OperationFailed("the stand-in models point attributes only")
        if not isinstance(name, str) or not name:
            raise TypeError("addAttrib: the name is a non-empty str")
        if name in self._attribs:
            raise OperationFailed(f"Attribute {name} already exists")
        if isinstance(default_value, bool) or not isinstance(default_value, float):
            raise TypeError("addAttrib: a float attribute needs a float default (an int makes an int attribute)")
        attribute = Attrib(name, attribData.Float, 1)
        self._attribs[name] = (attribute, [default_value] * len(self._points))
        return attribute

    def setPointFloatAttribValues(self, name, values):
        self.calls.append(("setPointFloatAttribValues", name, len(values)))
        self._writable()
        if name not in self._attribs:
            raise OperationFailed(f"Invalid attribute name: {name}")
        attribute, _ = self._attribs[name]
        if not isinstance(values, (tuple, list)) or not all(isinstance(v, numbers.Real) for v in values):
            raise TypeError("setPointFloatAttribValues: values is a sequence of floats")
        if len(values) != len(self._points) * attribute.size():
            raise InvalidSize(f"{len(values)} values for {len(self._points)} points of size {attribute.size()}")
        self._attribs[name] = (attribute, [float(v) for v in values])

    def standin_values(self, name):
        return self._attribs[name][1]


class Parm:
    def __init__(self, value):
        self._value = value

    def unexpandedString(self):
        if not isinstance(self._value, str):
            raise OperationFailed("unexpandedString: not a string parameter")
        return self._value

    def eval(self):
        return self._value

    def evalAsString(self):
        return str(self._value)


class StandInSop:
    """A SOP: name, inputs (other StandInSop or None), parameter values, cooked geometry."""

    def __init__(self, path, parms=None, inputs=(), geometry=None, frames=None):
        self._path, self._parms, self._inputs = path, dict(parms or {}), list(inputs)
        self._geometry, self._frames = geometry, frames or {}
        self.errors = []

    def path(self):
        return self._path

    def input(self, index):
        if not isinstance(index, int):
            raise TypeError("input(input_index: int)")
        return self._inputs[index] if index < len(self._inputs) else None

    def inputs(self):
        return tuple(self._inputs)

    def parm(self, name):
        return Parm(self._parms[name]) if name in self._parms else None

    def evalParm(self, name):
        if name not in self._parms:
            raise OperationFailed(f"Invalid parameter name: {name}")
        return self._parms[name]

    def evalParmTuple(self, name):
        if name not in self._parms or not isinstance(self._parms[name], tuple):
            raise OperationFailed(f"Invalid parameter tuple name: {name}")
        return self._parms[name]

    def geometry(self):
        return self._geometry

    def geometryAtFrame(self, frame):
        if not isinstance(frame, numbers.Real):
            raise TypeError("geometryAtFrame(frame: float)")
        return self._frames[float(frame)]


_current = [None]
_nodes = {}


def pwd():
    return _current[0]


def node(path):
    if not isinstance(path, str):
        raise TypeError("hou.node(path: str)")
    return _nodes.get(path)


class _HipFile:
    loaded = []

    def load(self, file_name, suppress_save_prompt=False, ignore_load_warnings=False):
        if not isinstance(file_name, str):
            raise TypeError("hou.hipFile.load(file_name: str, ...)")
        self.loaded.append(file_name)


hipFile = _HipFile()


variables = {"HIP": "/tmp"}


def expandStringAtFrame(text, frame_number):
    """$F, $F4 (zero-padded), ${F} and $VAR from `variables`, at frame_number."""
    import re as _re
    if not isinstance(text, str) or not isinstance(frame_number, numbers.Real):
        raise TypeError("expandStringAtFrame(str, frame_number: float)")

    def frame(match):
        width = match.group(1)
        return f"{int(frame_number):0{int(width)}d}" if width else str(int(frame_number))
    text = _re.sub(r"\$\{?F(\d?)\}?(?![A-Za-z0-9_])", frame, text)
    return _re.sub(r"\$\{?([A-Z_][A-Z0-9_]*)\}?", lambda m: variables.get(m.group(1), ""), text)


def isUIAvailable():
    return False


severityType = _Enum("severityType", "Message", "ImportantMessage", "Warning", "Error", "Fatal")


def standin_register(sop):
    _nodes[sop.path()] = sop


def standin_geometry(points, polygons, prim_types=None, read_only=True):
    prim_types = prim_types or [primType.Polygon] * len(polygons)
    return Geometry(points, list(zip(prim_types, polygons)), read_only)


def standin_cook(sop, cook):
    """Cooks `sop` with `cook(hou.pwd())` as Houdini runs a Python SOP: returns True on success; on a
    hou.NodeError records the message in sop.errors and leaves the node with no geometry."""
    first = sop.input(0)
    sop._geometry = first.geometry().copy(read_only=False) if first is not None else Geometry()
    _current[0] = sop
    try:
        cook(sop)
        return True
    except NodeError as error:
        sop.errors.append(str(error))
        sop._geometry = None
        return False
    finally:
        _current[0] = None
