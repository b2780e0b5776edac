"""The appearance rig and the surface divergence under the native backend (perfuse.h's rig and divergence
entries), as hosts use them; perfuse._numpy.rig and perfuse._numpy.divergence are the numpy twins.

    rig = perfuse.Rig.load("subject.perfuse")
    rig.expressions                       # ["anger", "joy", ...]
    h = rig.evaluate({"joy": 0.6, "anger": 0.4})   # a Map, width x height x 1 ("haemoglobin")
    rig.graph                             # the host graph: {"ops": [...], "outputs": {...}, "output": n}
    rig.evaluate_output("albedo", {"joy": 0.6})     # any graph output by the core's graph interpreter
    rig.states                            # ["alcohol", "exercise"]: per-texel gain maps (docs/rig.md)
    rig.evaluate({"joy": 1}, states={"exercise": 0.8})

    divergence = perfuse.Divergence(rest_positions, face_sizes, face_vertices)
    per_vertex = divergence.per_vertex(frame_positions)   # numpy float32, one value per vertex
"""

import ctypes
import json
import os

from . import _native
from ._convert import check, path_in, text_in, text_out
from ._rig_base import DivergenceBase, RigBase, frame_in, mesh_in
from .map import Map

__all__ = ["Divergence", "Rig", "geometric_haemoglobin"]

_DOUBLES = ctypes.POINTER(ctypes.c_double)
_FLOATS = ctypes.POINTER(ctypes.c_float)
_INTS = ctypes.POINTER(ctypes.c_int)


class Rig(RigBase):
    __doc__ = RigBase.__doc__

    @classmethod
    def load(cls, folder):
        """Loads and validates `folder`; the first problem found is the error (a PerfuseError)."""
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_rig_load(path_in(folder, "folder"), ctypes.byref(handle)),
              filename=os.fspath(folder))
        return cls.__new__(cls)._own(handle.value, _native.lib.perfuse_rig_release)._located(folder)

    @property
    def width(self):
        return _native.lib.perfuse_rig_width(self._live())

    @property
    def height(self):
        return _native.lib.perfuse_rig_height(self._live())

    @property
    def expressions(self):
        """The rig's expression (and extra state) names, in rig order."""
        handle = self._live()
        count = _native.lib.perfuse_rig_expression_count(handle)
        return [text_out(_native.lib.perfuse_rig_expression_name(handle, i)) for i in range(count)]

    @property
    def states(self):
        """The rig's state names (per-texel gain maps on the haemoglobin), in rig order; [] for none."""
        handle = self._live()
        count = _native.lib.perfuse_rig_state_count(handle)
        return [text_out(_native.lib.perfuse_rig_state_name(handle, i)) for i in range(count)]

    @property
    def blending(self):
        """How blend-shape weights combine: "normalised" (Eq 5.1) or "additive" (a FACS rig's keys)."""
        return self.manifest.get("blending", "normalised")

    @property
    def manifest(self):
        """rig.json as a dict (what the library validated)."""
        return json.loads(text_out(_native.lib.perfuse_rig_json(self._live())))

    def evaluate_output(self, output, weights, divergence=None):
        """Any graph output for raw blend-shape weights {expression: weight} (negatives count as 0) and
        raw state intensities {state: w} (clamped to 0..1) in the same dict, by the core's CPU interpreter
        of the graph. `divergence`: a Map (width x height x 1) of the per-vertex
        divergence baked to texels, for the geometric outputs. Returns a Map (x 3 R, G, B for albedo)."""
        names = [text_in(name, "expression name") for name in weights]
        values = (ctypes.c_double * max(1, len(names)))(*[float(weights[name]) for name in weights])
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_rig_evaluate_output(self._live(), text_in(output, "output"),
                                                      _native.name_array(names), values, len(names),
                                                      divergence._live() if divergence is not None else None,
                                                      ctypes.byref(handle)))
        return Map._adopt(handle.value)

    def evaluate(self, weights, clamp_negative=False, states=None):
        """Haemoglobin for blend-shape weights {expression: weight}: the neutral takes max(0, 1 - sum),
        then all are normalised to sum to one (an additive rig: as given, the neutral 1 - sum, clamped
        at 0); states {state: intensity 0..1} then multiply it by
        max(0, 1 + sum w (gain - 1)). Returns a Map (width x height x 1, "haemoglobin")."""
        names = [text_in(name, "expression name") for name in weights]
        values = (ctypes.c_double * max(1, len(names)))(*[float(weights[name]) for name in weights])
        states = states or {}
        state_names = [text_in(name, "state name") for name in states]
        intensities = (ctypes.c_double * max(1, len(state_names)))(*[float(states[name]) for name in states])
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_rig_evaluate_states(self._live(), _native.name_array(names), values, len(names),
                                                      _native.name_array(state_names), intensities,
                                                      len(state_names), int(bool(clamp_negative)),
                                                      ctypes.byref(handle)))
        return Map._adopt(handle.value)

    def map(self, name):
        """A copy of one of the rig's own maps: "neutral_haemoglobin", "neutral_melanin", "h0" (W x H x 1),
        "beta" (when the rig has the geometric model) or "albedo_lut" (R, G, B, when it has a LUT)."""
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_rig_map(self._live(), text_in(name, "name"), ctypes.byref(handle)))
        return Map._adopt(handle.value)

    def wheel_weights(self, x, y):
        """A wheel position (x, y) in the unit disc -> {"neutral": w0, expression: w, ...} summing to one."""
        names = self.expressions
        neutral = ctypes.c_double()
        values = (ctypes.c_double * max(1, len(names)))()
        check(_native.lib.perfuse_rig_wheel_weights(self._live(), float(x), float(y), ctypes.byref(neutral), values))
        result = {"neutral": neutral.value}
        result.update({name: values[i] for i, name in enumerate(names)})
        return result


class Divergence(DivergenceBase):
    __doc__ = DivergenceBase.__doc__

    def __init__(self, rest_positions, face_sizes, face_vertices):
        """rest_positions: (V, 3) floats; face_sizes: corners per face; face_vertices: the faces' vertex
        indices one after another (as Blender's polygon loop_total / loop vertices hold them)."""
        self._handle = None
        rest, sizes, corners = mesh_in(rest_positions, face_sizes, face_vertices)
        self.vertex_count = rest.shape[0]
        self._keep_topology(sizes, corners)
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_divergence_create(rest.ctypes.data_as(_FLOATS), rest.shape[0],
                                                    sizes.ctypes.data_as(_INTS), sizes.size,
                                                    corners.ctypes.data_as(_INTS), ctypes.byref(handle)))
        self._handle = handle.value
        self._release = _native.lib.perfuse_divergence_release

    def __del__(self):
        if getattr(self, "_handle", None) is not None:
            self._release(self._handle)
            self._handle = None

    def per_vertex(self, positions, out=None):
        """Per-vertex divergence of a frame ((V, 3) floats, the rest's topology) relative to the rest."""
        frame, out = frame_in(positions, out, self.vertex_count)
        check(_native.lib.perfuse_divergence_per_vertex(self._handle, frame.ctypes.data_as(_FLOATS), frame.shape[0],
                                                        out.ctypes.data_as(_FLOATS)))
        return out

    def _set_uv_layout(self, uvs, face_uvs, width, height, padding):
        check(_native.lib.perfuse_divergence_set_uv_layout(self._handle, uvs.ctypes.data_as(_FLOATS), uvs.shape[0],
                                                           face_uvs.ctypes.data_as(_INTS), face_uvs.size, width,
                                                           height, padding))

    def _per_texel(self, frame):
        handle = ctypes.c_void_p()
        check(_native.lib.perfuse_divergence_per_texel(self._handle, frame.ctypes.data_as(_FLOATS), frame.shape[0],
                                                       ctypes.byref(handle)))
        return Map._adopt(handle.value)


def geometric_haemoglobin(neutral, beta, divergence):
    """The geometric model per texel (docs/science.md §6): H = neutral + β · divergence where β and the divergence are
    finite, the neutral elsewhere. Three Maps of one size, one channel each (e.g. rig.map("neutral_haemoglobin"),
    rig.map("beta"), Divergence.per_texel); the result is "haemoglobin" with the neutral's tags."""
    handle = ctypes.c_void_p()
    check(_native.lib.perfuse_geometric_haemoglobin(neutral._live(), beta._live(), divergence._live(),
                                                    ctypes.byref(handle)))
    return Map._adopt(handle.value)
