"""The appearance rig under the numpy backend: perfuse_rig_evaluate, perfuse_rig_evaluate_output and
perfuse_rig_wheel_weights with numpy, on a rig folder read by perfuse._numpy.rig_folder.

- evaluate: Eq 5.1's weights (blend_weights.h), then Eq 4.15 as core/src/rig/haemoglobin.cpp computes
  it — the weighted bias and scale combined at the stored resolution (weight · gain rounded to float, as
  the core's terms are), upsampled with resample_bilinear's pixel-centre rule (the same source rows,
  columns and float weights), then bias + H0 · scale. The combination is float64, the full-resolution
  passes float32 as the core's are, so the two differ by rounding alone (the core fuses multiply-adds).
  States: F = 1 + Σ w (G − 1) combined at the stored resolution (float32, as the core's), upsampled by
  the same tables, and H · max(0, F).
- evaluate_output: the rig's host graph by perfuse.host.interpret_graph (the one numpy interpreter of
  the graph), fed the maps this rig read.
- wheel_weights: perfuse.host.wheel_weights (the core's wheel_weights.h, mirrored).
"""

import copy
import math
from pathlib import Path

import numpy

from .. import host
from .._convert import path_in, text_in
from .._rig_base import RigBase
from ..errors import InvalidArgumentError
from .map import Map
from .report import error
from .rig_folder import format_number, read_rig, rig_manifest

__all__ = ["Rig", "blend_weights"]

_ROUND_OFF = 1e-6


def blend_weights(blend_shape_weights, clamp_negative=False, blending="normalised"):
    """blend_weights.h: {name: raw weight} → (neutral, {name: weight}) normalised to sum to one; the
    neutral takes max(0, 1 − Σ). Names in sorted order, as the core's std::map holds them. blending
    "additive" (rig.h "Blending"): the weights as given, the neutral 1 − Σ (negative past 1)."""
    weights, total = {}, 0.0
    for name in sorted(blend_shape_weights):
        w = float(blend_shape_weights[name])
        if not math.isfinite(w):
            raise error(InvalidArgumentError, f"weight of \"{name}\" is {format_number(w)}, expected a finite number")
        if w < -_ROUND_OFF and not clamp_negative:
            raise error(InvalidArgumentError, f"weight of \"{name}\" is {format_number(w)}, expected >= 0 (clamp negative weights "
                        f"to 0 to accept it)")
        weights[name] = max(0.0, w)
        total += weights[name]
    if blending == "additive":  # each key adds its change; the neutral may go negative
        return 1.0 - total, weights
    neutral = max(0.0, 1.0 - total)  # Eq 5.1: the neutral takes what is left
    divisor = neutral + total  # >= 1
    return neutral / divisor, {name: w / divisor for name, w in weights.items()}


def _sample_table(low, full):
    """resample_bilinear's pixel-centre rule from `low` samples to `full`: (i0, i1, w) per output index,
    w rounded to float as the core's table holds it."""
    scale = low / full
    s = numpy.clip((numpy.arange(full) + 0.5) * scale - 0.5, 0.0, float(low - 1))
    i0 = s.astype(numpy.int64)
    i1 = numpy.minimum(i0 + 1, low - 1)
    return i0, i1, (s - i0).astype(numpy.float32)


class Rig(RigBase):
    __doc__ = RigBase.__doc__

    @classmethod
    def load(cls, folder):
        """Loads and validates `folder`; the first problem found is the error (a PerfuseError)."""
        path_in(folder, "folder")
        data = read_rig(folder)
        rig = cls.__new__(cls)._own(data, lambda data: None)._located(folder)
        rig._manifest = rig_manifest(data)
        columns, rows = _sample_table(data.low_width, data.width), _sample_table(data.low_height, data.height)
        rig._upsampling = (columns, rows)
        return rig

    @property
    def width(self):
        return self._live().width

    @property
    def height(self):
        return self._live().height

    @property
    def expressions(self):
        """The rig's expression (and extra state) names, in rig order."""
        return [e.name for e in self._live().expressions]

    @property
    def states(self):
        """The rig's state names (per-texel gain maps on the haemoglobin), in rig order; [] for none."""
        return [s.name for s in self._live().states]

    @property
    def manifest(self):
        """rig.json as a dict (what was validated; the graph as the core builds it)."""
        self._live()
        return copy.deepcopy(self._manifest)

    # ---- Eq 4.15 ----

    def _terms(self, neutral, weights):
        """haemoglobin.cpp's terms: (weight, bias plane, scale plane or None for the neutral's 1)."""
        rig = self._live()
        terms = []
        if neutral != 0:
            terms.append((float(numpy.float32(neutral)), rig.maps["neutral_bias"].array[0], None))
        for name, w in weights.items():
            index = rig.find_expression(name)
            if index < 0:
                raise error(InvalidArgumentError, f"the rig has no expression \"{name}\" (it has: "
                            f"{', '.join(self.expressions)})")
            expression = rig.expressions[index]
            if w != 0:
                terms.append((float(numpy.float32(w * expression.gain)), expression.bias.array[0],
                              expression.scale.array[0]))
        return terms

    def _upsample(self, low):
        """A low-resolution plane (float32) at full resolution by the sampling tables: along rows at the
        low resolution, then down columns (a + w (b − a) each way; bilinear is separable, so the order
        changes rounding only). In place where it can: this is the evaluation's memory traffic."""
        (x0, x1, wx), (y0, y1, wy) = self._upsampling
        left, across = numpy.take(low, x0, axis=1), numpy.take(low, x1, axis=1)
        across -= left
        across *= wx
        across += left
        top, full = numpy.take(across, y0, axis=0), numpy.take(across, y1, axis=0)
        full -= top
        full *= wy[:, None]
        full += top
        return full

    def _state_terms(self, states):
        """haemoglobin.cpp's state terms: (intensity as float, gain plane) of each state not at 0."""
        rig = self._live()
        terms = []
        for name in states:
            key = text_in(name, "state name").decode("utf-8")
            index = rig.find_state(key)
            if index < 0:
                guess = host.nearest_name(key, self.states)
                raise error(InvalidArgumentError, f"the rig has no state \"{key}\""
                            f"{f'; did you mean {guess}?' if guess else ''} (it has: {', '.join(self.states) or 'none'})")
            w = float(states[name])
            if not math.isfinite(w) or w < -_ROUND_OFF or w > 1 + _ROUND_OFF:
                raise error(InvalidArgumentError, f"intensity of state \"{key}\" is {format_number(w)}, expected 0 … 1")
            w = min(1.0, max(0.0, w))
            if w != 0:
                terms.append((numpy.float32(w), rig.states[index].gain.array[0]))
        return terms

    def evaluate(self, weights, clamp_negative=False, states=None):
        """Haemoglobin for blend-shape weights {expression: weight}: the neutral takes max(0, 1 - sum),
        then all are normalised to sum to one (an additive rig: as given, the neutral 1 - sum, clamped
        at 0); states {state: intensity 0..1} then multiply it by
        max(0, 1 + sum w (gain - 1)). Returns a Map (width x height x 1, "haemoglobin")."""
        raw = {text_in(name, "expression name").decode("utf-8"): weights[name] for name in weights}
        rig = self._live()
        neutral, normalised = blend_weights(raw, clamp_negative, rig.blending)
        terms = self._terms(neutral, normalised)
        state_terms = self._state_terms(states or {})
        bias = numpy.zeros((rig.low_height, rig.low_width))
        scale = numpy.zeros_like(bias)
        for weight, bias_plane, scale_plane in terms:
            bias += weight * bias_plane
            scale += weight if scale_plane is None else weight * scale_plane
        pixels = self._upsample(scale.astype(numpy.float32))
        pixels *= rig.maps["h0"].array[0]
        pixels += self._upsample(bias.astype(numpy.float32))
        if neutral < 0:  # additive blending past Σ = 1: no texel holds negative blood
            numpy.maximum(pixels, numpy.float32(0), out=pixels)
        if state_terms:
            factor = numpy.ones((rig.low_height, rig.low_width), numpy.float32)
            for weight, gain in state_terms:
                factor += weight * (gain.astype(numpy.float32) - numpy.float32(1))
            pixels *= numpy.maximum(self._upsample(factor), numpy.float32(0))
        return Map._of(pixels[numpy.newaxis], ["haemoglobin"], rig.color_space, rig.haemoglobin_unit)

    # ---- the host graph ----

    def _texture_arrays(self):
        """{(path, channels): (C, h, w) float64} of every map the graph fetches, from what load read."""
        rig, folder = self._live(), Path(self.folder)
        arrays = {}

        def add(rig_file_name, channels, map_):
            arrays[(str(folder / rig_file_name), tuple(channels))] = map_

        for name, rig_file in (("neutral_haemoglobin", rig.neutral_haemoglobin_file),
                               ("neutral_melanin", rig.neutral_melanin_file), ("h0", rig.h0_file),
                               ("neutral_bias", rig.neutral_bias_file), ("beta", rig.beta_file)):
            if rig_file is not None:
                add(rig_file.file, [rig_file.channel], rig.maps[name])
        for e in rig.expressions:
            add(e.bias_file.file, [e.bias_file.channel], e.bias)
            add(e.scale_file.file, [e.scale_file.channel], e.scale)
        for state in rig.states:
            add(state.gain_file.file, [state.gain_file.channel], state.gain)
        if rig.albedo_lut is not None:
            add(rig.albedo_lut.file, ["R", "G", "B"], rig.albedo_lut.lut)
        return arrays

    def evaluate_output(self, output, weights, divergence=None):
        """Any graph output for raw blend-shape weights {expression: weight} (negatives count as 0) and
        raw state intensities {state: w} (clamped to 0..1) in the same dict, by perfuse.host.interpret_graph. `divergence`: a Map (width x height x 1) of the per-vertex divergence
        baked to texels, for the geometric outputs. Returns a Map (x 3 R, G, B for albedo)."""
        rig = self._live()
        output = text_in(output, "output").decode("utf-8")
        raw = {}
        for name in weights:
            key = text_in(name, "expression name").decode("utf-8")
            if rig.find_expression(key) < 0 and rig.find_state(key) < 0:
                raise error(InvalidArgumentError, f"the rig has no expression or state \"{key}\"")
            raw[key] = float(weights[name])
        graph = self._manifest["graph"]
        if output not in graph["outputs"]:
            raise error(InvalidArgumentError, f"graph: no output \"{output}\" (this rig has: "
                        f"{', '.join(sorted(graph['outputs']))})")
        needed = host.graph_dependencies(graph, [output])
        attributes = {}
        for i in needed:
            op = graph["ops"][i]
            if op["op"] != "attribute_input":
                continue
            if divergence is None:
                raise error(InvalidArgumentError, f"graph: op {i} needs the attribute \"{op['attribute']}\" (a "
                            f"{rig.width} x {rig.height} map), none given")
            if divergence.shape != (1, rig.height, rig.width):
                c, h, w = divergence.shape
                raise error(InvalidArgumentError, f"graph: attribute \"{op['attribute']}\" is {w} x {h} x {c}, "
                            f"expected {rig.width} x {rig.height} x 1")
            attributes[op["attribute"]] = numpy.asarray(divergence.array[0], dtype=numpy.float64)
        arrays = self._texture_arrays()

        def load(path, channels):
            return numpy.asarray(arrays[(str(path), tuple(channels))].array, dtype=numpy.float64)

        u, v = host.texel_uv(rig.width, rig.height)
        value = host.interpret_graph(graph, self.folder, raw, u, v, attributes, [output], load=load)[output]
        pixels = numpy.ascontiguousarray(numpy.broadcast_to(value, (3 if value.ndim == 3 else 1,) + u.shape),
                                         dtype=numpy.float32)
        return self._output_map(graph, output, pixels, arrays, divergence)

    def _output_map(self, graph, output, pixels, arrays, divergence):
        """The output's Map with the core's tags: a fetched map's own, the divergence's, else Raw."""
        root = graph["ops"][graph["outputs"][output]]
        color_space, unit = "Raw", ""
        if root["op"] == "texture_fetch":
            source = arrays[(str(Path(self.folder) / root["file"]), (root["channel"],))]
            color_space, unit = source.color_space, source.unit
        elif root["op"] == "attribute_input":
            color_space, unit = divergence.color_space, divergence.unit
        names = ["R", "G", "B"] if pixels.shape[0] == 3 else [output]
        return Map._of(pixels, names, color_space, unit)

    def map(self, name):
        """A copy of one of the rig's own maps: "neutral_haemoglobin", "neutral_melanin", "h0" (W x H x 1),
        "beta" (when the rig has the geometric model) or "albedo_lut" (R, G, B, when it has a LUT)."""
        rig, name = self._live(), text_in(name, "name").decode("utf-8")
        if name == "albedo_lut":
            source = rig.albedo_lut.lut if rig.albedo_lut is not None else None
        elif name in ("neutral_haemoglobin", "neutral_melanin", "h0", "beta"):
            source = rig.maps.get(name)
        else:
            raise error(InvalidArgumentError, f"no rig map \"{name}\" (expected neutral_haemoglobin, neutral_melanin, "
                        f"h0, beta or albedo_lut)")
        if source is None:
            option = "beta" if name == "beta" else "albedo-lut"
            raise error(InvalidArgumentError, f"the rig has no {name} map (rig build --{option})")
        return Map._of(source.array.copy(), source.channel_names, source.color_space, source.unit)

    # ---- the wheel ----

    def wheel_weights(self, x, y):
        """A wheel position (x, y) in the unit disc -> {"neutral": w0, expression: w, ...} summing to one."""
        self._live()
        x, y = float(x), float(y)
        if not (math.isfinite(x) and math.isfinite(y)) or x * x + y * y > 1 + 1e-9:  # the core's words for it
            raise error(InvalidArgumentError, f"wheel position ({format_number(x)}, {format_number(y)}) is outside "
                        f"the unit disc")
        try:
            on_wheel = host.wheel_weights(host.wheel_spokes(self._manifest), x, y)
        except ValueError as failure:
            raise error(InvalidArgumentError, str(failure)) from None
        result = {"neutral": on_wheel["neutral"]}
        result.update({name: on_wheel.get(name, 0.0) for name in self.expressions})
        return result
