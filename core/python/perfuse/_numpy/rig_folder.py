"""The appearance rig on disk, read by the numpy backend: core/src/rig/rig_folder.cpp's read_rig and
rig_json, with the same validation in the same order and the same messages (the first problem found is
the error, naming the file and the field).

    rig = read_rig("subject.perfuse")   # RigData: the manifest's fields and the maps (perfuse._numpy Maps)
    manifest = rig_manifest(rig)        # what perfuse_rig_json returns, as a dict (graph included)
"""

import json
import math
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy

from . import rig_graph
from .map import _read_map, read_file_info
from .report import error
from ..errors import ChannelNotFoundError, FileReadError, MissingFileError

SCHEMA_NAME = "perfuse.rig"
SCHEMA_VERSION = 1
MANIFEST = "rig.json"


@dataclass
class RigFile:
    file: str
    channel: str


@dataclass
class LutAxis:
    first: float
    last: float
    count: int
    log: bool


@dataclass
class AlbedoLut:
    file: str
    working_space: str
    melanin: LutAxis
    haemoglobin: LutAxis
    source: str = ""
    lut: object = None  # Map (R, G, B)


@dataclass
class Expression:
    name: str
    wheel_angle_degrees: Optional[float]
    gain: float
    bias_file: RigFile
    scale_file: RigFile
    bias_error: float = 0.0
    scale_error: float = 0.0
    source: str = ""
    bias: object = None  # Map, low resolution
    scale: object = None


@dataclass
class State:
    """perfuse::rig::RigState: a per-texel gain map on the haemoglobin (docs/rig.md "States")."""
    name: str
    gain_file: RigFile
    gain_error: float = 0.0
    source: str = ""
    gain: object = None  # Map, low resolution


@dataclass
class RigData:
    """perfuse::rig::Rig (perfuse/rig/rig.h): the manifest's fields and, once read, its maps."""

    subject: str = ""
    blending: str = "normalised"  # rig.json "blending" (rig.h "Blending"): or "additive"
    width: int = 0
    height: int = 0
    radius: int = 0
    downsample_factor: int = 1
    sigma_floor: float = 0.0
    color_space: str = "Raw"
    haemoglobin_unit: str = "volume fraction"
    melanin_unit: str = "volume fraction"
    neutral_haemoglobin_file: RigFile = None
    neutral_melanin_file: RigFile = None
    h0_file: RigFile = None
    neutral_bias_file: RigFile = None
    beta_file: Optional[RigFile] = None
    albedo_lut: Optional[AlbedoLut] = None
    expressions: list = field(default_factory=list)
    states: list = field(default_factory=list)
    provenance: dict = field(default_factory=dict)
    maps: dict = field(default_factory=dict)  # "neutral_haemoglobin", "neutral_melanin", "h0", "neutral_bias", "beta"

    @property
    def low_width(self):
        return (self.width + self.downsample_factor - 1) // self.downsample_factor

    @property
    def low_height(self):
        return (self.height + self.downsample_factor - 1) // self.downsample_factor

    def find_expression(self, name):
        return next((i for i, e in enumerate(self.expressions) if e.name == name), -1)

    def find_state(self, name):
        return next((i for i, s in enumerate(self.states) if s.name == name), -1)


def format_number(value):
    """A double as fmt's "{}" writes it (shortest round trip; integral values without ".0")."""
    value = float(value)
    if value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return repr(value)


def confined_file_name(name):
    """Whether a file name from rig.json stays inside the rig folder: relative, no "..", no root, not empty."""
    if not name or "\0" in name or "\\" in name or name.startswith("/"):
        return False
    parts = name.split("/")
    return all(part not in ("..", ".") for part in parts) and parts[-1] != ""


def valid_expression_name(name):
    return 0 < len(name) <= 64 and name != "neutral" and all(
        c.isascii() and (c.isalnum() or c in "_-") for c in name)


# ---- rig.json fields (rig_folder.cpp's typed accessors) ----

class _Fields:
    """Typed field access that names the field on failure; `origin` is rig.json's path."""

    def __init__(self, origin):
        self.origin = origin

    def bad(self, what):
        return error(FileReadError, f"{self.origin}: {what}", self.origin)

    def field(self, obj, key, where):
        if not isinstance(obj, dict):
            raise self.bad(f"{where} must be an object")
        if key not in obj:
            raise self.bad(f"{where}: missing field \"{key}\"")
        return obj[key]

    def string(self, obj, key, where):
        value = self.field(obj, key, where)
        if not isinstance(value, str):
            raise self.bad(f"{where}.{key} must be a string")
        return value

    def number(self, obj, key, where):
        value = self.field(obj, key, where)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.bad(f"{where}.{key} must be a number")
        if not math.isfinite(value):
            raise self.bad(f"{where}.{key} must be finite")
        return float(value)

    def integer(self, obj, key, where, low, high):
        value = self.field(obj, key, where)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.bad(f"{where}.{key} must be an integer")
        if value < low or value > high:
            raise self.bad(f"{where}.{key} is {value}, expected {low} … {high}")
        return value

    def file(self, obj, key, where):
        inner = f"{where}.{key}"
        value = self.field(obj, key, where)
        result = RigFile(self.string(value, "file", inner), self.string(value, "channel", inner))
        if not confined_file_name(result.file):
            raise self.bad(f"{inner}.file \"{result.file}\" leaves the rig folder (expected a relative name without "
                           f"\"..\")")
        if not result.channel:
            raise self.bad(f"{inner}.channel is empty")
        return result

    def axis(self, obj, key, where):
        inner = f"{where}.{key}"
        value = self.field(obj, key, where)
        first, last = self.number(value, "first", inner), self.number(value, "last", inner)
        count = self.integer(value, "count", inner, 2, 65536)
        spacing = self.string(value, "spacing", inner)
        if spacing not in ("log", "linear"):
            raise self.bad(f"{inner}.spacing is \"{spacing}\", expected \"log\" or \"linear\"")
        axis = LutAxis(first, last, count, spacing == "log")
        if not first < last or (axis.log and not first > 0):
            raise self.bad(f"{inner}: expected first < last (and first > 0 for a log axis), got "
                           f"{format_number(first)} … {format_number(last)}")
        return axis


def _reject_constant(name):
    raise ValueError(f"{name} is not JSON")


def _new_name(fields, entry, where, names, what, repeated_note):
    """`entry`'s "name" (read through `fields`): a valid graph input name (`what` says which kind, for the message) not in `names`
    (added to it); the same checks and words as the core's rig.json reader."""
    name = fields.string(entry, "name", where)
    if not valid_expression_name(name):
        raise fields.bad(f"{where}.name \"{name}\" is not a valid {what}")
    if name in names:
        raise fields.bad(f"{where}.name \"{name}\" is repeated{repeated_note}")
    names.add(name)
    return name


def parse_rig_json(text, origin):
    """rig.json text → RigData without maps; raises FileReadError naming `origin` and the field."""
    fields = _Fields(origin)
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except ValueError as failure:
        position = getattr(failure, "pos", None)
        where = f" at byte {position + 1}" if position is not None else ""
        raise fields.bad(f"not valid JSON (corrupt or truncated){where}") from None
    if not isinstance(doc, dict):
        raise fields.bad("expected a JSON object")
    if fields.string(doc, "schema", "rig") != SCHEMA_NAME:
        raise fields.bad(f"schema is not \"{SCHEMA_NAME}\"")
    version = fields.integer(doc, "schema_version", "rig", 1, 1 << 30)
    if version > SCHEMA_VERSION:
        raise fields.bad(f"schema_version {version} is newer than this Perfuse reads ({SCHEMA_VERSION})")
    rig = RigData(subject=fields.string(doc, "subject", "rig"))
    if "blending" in doc:
        rig.blending = fields.string(doc, "blending", "rig")
        if rig.blending not in ("normalised", "additive"):
            raise fields.bad(f"rig.blending is \"{rig.blending}\", expected \"normalised\" or \"additive\"")
    resolution = fields.field(doc, "uv_resolution", "rig")
    if not (isinstance(resolution, list) and len(resolution) == 2 and
            all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 65536 for v in resolution)):
        raise fields.bad("rig.uv_resolution must be [width, height], each 1 … 65536")
    rig.width, rig.height = resolution
    units = fields.field(doc, "units", "rig")
    rig.haemoglobin_unit = fields.string(units, "haemoglobin", "rig.units")
    rig.melanin_unit = fields.string(units, "melanin", "rig.units")
    rig.color_space = fields.string(doc, "color_space", "rig")
    rig.radius = fields.integer(doc, "radius", "rig", 1, 1 << 20)
    rig.downsample_factor = fields.integer(doc, "downsample_factor", "rig", 1, min(rig.width, rig.height))
    rig.sigma_floor = fields.number(doc, "sigma_floor", "rig")
    if rig.sigma_floor < 0:
        raise fields.bad("rig.sigma_floor must be >= 0")
    maps = fields.field(doc, "maps", "rig")
    rig.neutral_haemoglobin_file = fields.file(maps, "neutral_haemoglobin", "rig.maps")
    rig.neutral_melanin_file = fields.file(maps, "neutral_melanin", "rig.maps")
    rig.h0_file = fields.file(maps, "h0", "rig.maps")
    rig.neutral_bias_file = fields.file(maps, "neutral_bias", "rig.maps")
    if "beta" in maps:
        rig.beta_file = fields.file(maps, "beta", "rig.maps")
    if "albedo_lut" in doc:
        lut = doc["albedo_lut"]
        lut_file = fields.string(lut, "file", "rig.albedo_lut")
        if not confined_file_name(lut_file):
            raise fields.bad(f"rig.albedo_lut.file \"{lut_file}\" leaves the rig folder")
        rig.albedo_lut = AlbedoLut(lut_file, fields.string(lut, "working_space", "rig.albedo_lut"),
                                   fields.axis(lut, "melanin_axis", "rig.albedo_lut"),
                                   fields.axis(lut, "haemoglobin_axis", "rig.albedo_lut"))
        if isinstance(lut.get("source"), str):
            rig.albedo_lut.source = lut["source"]
    expressions = fields.field(doc, "expressions", "rig")
    if not isinstance(expressions, list) or not expressions:
        raise fields.bad("rig.expressions must be a non-empty array")
    names = set()
    for i, entry in enumerate(expressions):
        where = f"rig.expressions[{i}]"
        name = _new_name(fields, entry, where, names, "expression name", "")
        angle = fields.field(entry, "wheel_angle_degrees", where)
        angle = None if angle is None else fields.number(entry, "wheel_angle_degrees", where)
        gain = fields.number(entry, "gain", where)
        if gain <= 0:
            raise fields.bad(f"{where}.gain is {format_number(gain)}, expected > 0")
        expression = Expression(name, angle, gain, fields.file(entry, "bias", where), fields.file(entry, "scale", where))
        errors = entry.get("downsample_error")
        if isinstance(errors, dict):
            for key in ("bias", "scale"):
                if isinstance(errors.get(key), (int, float)) and not isinstance(errors.get(key), bool):
                    setattr(expression, f"{key}_error", float(errors[key]))
        if isinstance(entry.get("source"), str):
            expression.source = entry["source"]
        rig.expressions.append(expression)
    # States (optional): names unique across expressions and states (they share the graph's inputs).
    if "states" in doc:
        states = doc["states"]
        if not isinstance(states, list):
            raise fields.bad("rig.states must be an array")
        for i, entry in enumerate(states):
            where = f"rig.states[{i}]"
            name = _new_name(fields, entry, where, names, "state name ([A-Za-z0-9_-], not \"neutral\")",
                             " (expression and state names are unique)")
            state = State(name, fields.file(entry, "gain", where))
            error_value = entry.get("downsample_error")
            if isinstance(error_value, (int, float)) and not isinstance(error_value, bool):
                state.gain_error = float(error_value)
            if isinstance(entry.get("source"), str):
                state.source = entry["source"]
            rig.states.append(state)
    # The graph is derived (rig_graph rebuilds it), but hosts read it: its file names are checked too.
    if "graph" in doc:
        graph = doc["graph"]
        if not isinstance(graph, dict) or not isinstance(graph.get("ops"), list):
            raise fields.bad("rig.graph.ops must be an array")
        for op in graph["ops"]:
            if isinstance(op, dict) and "file" in op and (
                    not isinstance(op["file"], str) or not confined_file_name(op["file"])):
                raise fields.bad(f"rig.graph: a texture file name leaves the rig folder ({json.dumps(op['file'])})")
    if isinstance(doc.get("provenance"), dict):
        rig.provenance = {key: value if isinstance(value, str) else json.dumps(value, separators=(",", ":"))
                          for key, value in doc["provenance"].items()}
    return rig


# ---- the folder ----

def _read_rig_map(folder, rig_file, width, height):
    """One map of the rig (its channel, at the size rig.json says)."""
    path = os.path.join(folder, rig_file.file)
    info = read_file_info(path)
    if rig_file.channel not in info.channel_names:
        raise error(ChannelNotFoundError, f"{path}: no channel \"{rig_file.channel}\" (rig.json names it)", path)
    if (info.width, info.height) != (width, height):
        raise error(FileReadError, f"{path}: {info.width} x {info.height}, expected {width} x {height} (rig.json)", path)
    return _read_map(path, [rig_file.channel])


def _read_albedo_lut(folder, albedo):
    path = os.path.join(folder, albedo.file)
    info = read_file_info(path)
    for channel in ("R", "G", "B"):
        if channel not in info.channel_names:
            raise error(ChannelNotFoundError, f"{path}: no channel \"{channel}\" (the albedo LUT needs R, G, B)", path)
    if (info.width, info.height) != (albedo.melanin.count, albedo.haemoglobin.count):
        raise error(FileReadError, f"{path}: {info.width} x {info.height}, expected {albedo.melanin.count} x "
                    f"{albedo.haemoglobin.count} (rig.json's albedo_lut axes)", path)
    return _read_map(path, ["R", "G", "B"])


def _check_finite(folder, map_, rig_file):
    """The evaluated maps must be finite (the build masks non-finite input)."""
    values = map_.array.ravel()
    bad = numpy.flatnonzero(~numpy.isfinite(values))
    if bad.size:
        i, width, height = int(bad[0]), map_.width, map_.height
        path = os.path.join(folder, rig_file.file)
        raise error(FileReadError, f"{path}: channel \"{rig_file.channel}\" holds NaN or Inf (pixel {i % width}, "
                    f"{(i // width) % height})", path)


def read_rig(folder):
    """Reads and validates a rig folder, maps included (rig_folder.h's read_rig)."""
    folder = os.fsdecode(os.fspath(folder))
    if not os.path.exists(folder):
        raise error(MissingFileError, f"{folder}: no such rig", folder)
    if not os.path.isdir(folder):
        raise error(FileReadError, f"{folder}: not a rig folder (NAME.perfuse/)", folder)
    manifest = os.path.join(folder, MANIFEST)
    if not os.path.exists(manifest):
        raise error(MissingFileError, f"{manifest}: no such file", manifest)
    try:
        with open(manifest, "rb") as file:
            text = file.read().decode("utf-8", "replace")
    except OSError:
        raise error(FileReadError, f"{manifest}: cannot be read", manifest) from None
    rig = parse_rig_json(text, manifest)
    full, low = (rig.width, rig.height), (rig.low_width, rig.low_height)
    rig.maps["neutral_haemoglobin"] = _read_rig_map(folder, rig.neutral_haemoglobin_file, *full)
    rig.maps["neutral_melanin"] = _read_rig_map(folder, rig.neutral_melanin_file, *full)
    rig.maps["h0"] = _read_rig_map(folder, rig.h0_file, *full)
    rig.maps["neutral_bias"] = _read_rig_map(folder, rig.neutral_bias_file, *low)
    for expression in rig.expressions:
        expression.bias = _read_rig_map(folder, expression.bias_file, *low)
        expression.scale = _read_rig_map(folder, expression.scale_file, *low)
    for state in rig.states:
        state.gain = _read_rig_map(folder, state.gain_file, *low)
    if rig.beta_file is not None:
        rig.maps["beta"] = _read_rig_map(folder, rig.beta_file, *full)
    if rig.albedo_lut is not None:
        rig.albedo_lut.lut = _read_albedo_lut(folder, rig.albedo_lut)
    _check_finite(folder, rig.maps["h0"], rig.h0_file)
    _check_finite(folder, rig.maps["neutral_bias"], rig.neutral_bias_file)
    for expression in rig.expressions:
        _check_finite(folder, expression.bias, expression.bias_file)
        _check_finite(folder, expression.scale, expression.scale_file)
    for state in rig.states:
        _check_finite(folder, state.gain, state.gain_file)
        negative = numpy.flatnonzero(state.gain.array.ravel() < 0)
        if negative.size:
            i, width = int(negative[0]), state.gain.width
            path = os.path.join(folder, state.gain_file.file)
            value = numpy.float32(state.gain.array.ravel()[i])  # a float as fmt writes it (shortest)
            text = format_number(value) if float(value).is_integer() else str(value)
            raise error(FileReadError, f"{path}: channel \"{state.gain_file.channel}\" is {text} at "
                        f"pixel {i % width}, {i // width}: a state's gain must be >= 0", path)
    if rig.beta_file is not None:
        _check_finite(folder, rig.maps["beta"], rig.beta_file)
    if rig.albedo_lut is not None:
        _check_finite(folder, rig.albedo_lut.lut, RigFile(rig.albedo_lut.file, "R, G, B"))
    return rig


# ---- rig.json as perfuse_rig_json returns it (rig_folder.cpp's rig_json) ----

def _file_json(rig_file):
    return {"file": rig_file.file, "channel": rig_file.channel}


def _axis_json(axis):
    return {"first": axis.first, "last": axis.last, "count": axis.count, "spacing": "log" if axis.log else "linear"}


def rig_manifest(rig):
    """The manifest dict the core writes for `rig`, its host graph rebuilt by rig_graph (as the core's is)."""
    maps = {"neutral_haemoglobin": _file_json(rig.neutral_haemoglobin_file),
            "neutral_melanin": _file_json(rig.neutral_melanin_file), "h0": _file_json(rig.h0_file),
            "neutral_bias": _file_json(rig.neutral_bias_file)}
    if rig.beta_file is not None:
        maps["beta"] = _file_json(rig.beta_file)
    expressions = [{"name": e.name, "wheel_angle_degrees": e.wheel_angle_degrees, "gain": e.gain,
                    "bias": _file_json(e.bias_file), "scale": _file_json(e.scale_file),
                    "downsample_error": {"bias": e.bias_error, "scale": e.scale_error}, "source": e.source}
                   for e in rig.expressions]
    manifest = {"schema": SCHEMA_NAME, "schema_version": SCHEMA_VERSION, "subject": rig.subject,
                "uv_resolution": [rig.width, rig.height],
                "units": {"haemoglobin": rig.haemoglobin_unit, "melanin": rig.melanin_unit},
                "color_space": rig.color_space, "radius": rig.radius, "downsample_factor": rig.downsample_factor,
                "sigma_floor": rig.sigma_floor, "maps": maps, "expressions": expressions,
                "provenance": dict(rig.provenance), "graph": rig_graph.rig_graph(rig)}
    if rig.states:
        manifest["states"] = [{"name": s.name, "gain": _file_json(s.gain_file), "downsample_error": s.gain_error,
                               "source": s.source} for s in rig.states]
    if rig.blending != "normalised":
        manifest["blending"] = rig.blending
    if rig.albedo_lut is not None:
        lut = rig.albedo_lut
        manifest["albedo_lut"] = {"file": lut.file, "channels": ["R", "G", "B"], "working_space": lut.working_space,
                                  "melanin_axis": _axis_json(lut.melanin),
                                  "haemoglobin_axis": _axis_json(lut.haemoglobin), "source": lut.source}
    return manifest
