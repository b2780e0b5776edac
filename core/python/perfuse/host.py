"""The host-neutral layer every host adapter shares (Blender, Maya, Houdini): no bpy, maya or hou here.

DESIGN "Hosts": the adapters are thin; what they have in common lives in this module.

- Names: host shape-key / blend-shape names → rig expressions (case-insensitive, common prefixes and
  suffixes, Ekman synonyms, an editable mapping), with what did not match reported.

      match = match_names(["BS_Joy", "angry.001", "jawOpen"], rig.expressions)
      match.by_expression     # {"joy": "BS_Joy", "anger": "angry.001"}
      match.unmatched_hosts   # ["jawOpen"]

- Graph: host_graph(rig) is the rig's host graph in the current form (raw weight inputs, normalisation
  inside the graph, named outputs); an older rig's graph (normalised weight inputs incl. "neutral") is
  rewritten into it. walk_graph(graph, folder, host) calls one method of `host` per op (GraphHost
  lists them), so each host only says how to make one node of each kind.
  interpret_graph() evaluates the same graph with numpy: the reference a host's nodes are compared with
  when the core has no evaluation of that output, and the numpy backend's Rig.evaluate_output.
  State inputs (rig states: exercise, alcohol, …) are GraphHost.state; graph_states lists them.

- Wheel: the spokes of a rig, its barycentric wheel weights (the core's wheel_weights.h, mirrored), and
  the same function as one side-effect-free arithmetic expression per expression (for host drivers).

- Bake: weights per frame → one EXR per output and frame through the core; the frame pattern and the
  skip / overwrite / error decision are the core's sequence layer's (perfuse.sequence); atomic
  (Map.save writes beside, then renames), progress callback.
"""

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy

# ---------------------------------------------------------------------------------------------------------
# Names

# Stripped from host names (after lowercasing) before comparing; applied repeatedly.
NAME_PREFIXES = ("blendshape", "blend_shape", "bs_", "bs.", "sk_", "shape_", "shapekey_", "target_", "expr_",
                 "expression_", "perfuse_", "face_", "head_", "emotion_")
NAME_SUFFIXES = ("_shape", "_bs", "_target", "_expr", "_expression", "_key", "_sk", "shape", "_emotion")
# Host names that mean "no expression" (the rest pose): never reported as unmatched.
IGNORED_NAMES = frozenset({"basis", "neutral", "rest", "reference", "default", "base"})
# Other words artists use for the Ekman expressions; a rig expression matches its own name or these.
SYNONYMS = {
    "joy": ("happy", "happiness", "joyful", "smile"),
    "anger": ("angry", "mad", "rage"),
    "sadness": ("sad", "sorrow"),
    "surprise": ("surprised",),
    "disgust": ("disgusted",),
    "fear": ("afraid", "scared", "fearful"),
}


def name_key(name):
    """The comparison key of a host or expression name: lowercased, namespace ("ns:" or Maya's
    "blendShape1.") and Blender's ".001" dropped, common prefixes and suffixes stripped, separators
    removed. name_key("BS_Joy.001") == name_key("joy_shape") == "joy"."""
    text = str(name).strip().lower()
    text = re.sub(r"\.\d{3}$", "", text)          # Blender's duplicate suffix
    text = text.rsplit(":", 1)[-1]                  # Maya namespace
    if "." in text:                                 # blendShape1.joy (a Maya attribute path)
        head, tail = text.rsplit(".", 1)
        if tail:
            text = tail
    changed = True
    while changed:
        changed = False
        for prefix in NAME_PREFIXES:
            if text.startswith(prefix) and len(text) > len(prefix):
                text, changed = text[len(prefix):], True
        for suffix in NAME_SUFFIXES:
            if text.endswith(suffix) and len(text) > len(suffix):
                text, changed = text[: -len(suffix)], True
        stripped = text.strip("_-. ")
        changed |= stripped != text
        text = stripped
    return re.sub(r"[\s_\-.]+", "", text)


@dataclass
class NameMatch:
    """The outcome of match_names."""
    by_expression: dict = field(default_factory=dict)  # expression → host name
    unmatched_hosts: list = field(default_factory=list)  # host names that drive nothing
    unmatched_expressions: list = field(default_factory=list)  # expressions nothing drives
    ambiguous: dict = field(default_factory=dict)  # expression → the other host names that matched it

    @property
    def by_host(self):
        return {host: expression for expression, host in self.by_expression.items()}

    def report(self):
        """One line for an artist: what matched, what did not."""
        parts = [f"{len(self.by_expression)} matched"]
        if self.unmatched_hosts:
            parts.append("no expression for " + ", ".join(self.unmatched_hosts))
        if self.unmatched_expressions:
            parts.append("nothing drives " + ", ".join(self.unmatched_expressions))
        for expression, others in self.ambiguous.items():
            parts.append(f"{expression} also matched by {', '.join(others)} (ignored)")
        return "; ".join(parts)


def match_names(host_names, expressions, mapping=None):
    """Matches host names to rig expressions. mapping: {host name: expression, or None to leave that host
    name out}, applied first and never second-guessed (an artist's edit); a mapping to an expression the
    rig lacks raises ValueError naming both. Then each remaining host name whose name_key equals an
    expression's key (or one of its SYNONYMS) drives it; an exact key beats a synonym, and the first host
    name in order beats later ones (those are listed in `ambiguous`)."""
    expressions = list(expressions)
    mapping = dict(mapping or {})
    known = set(expressions)
    result = NameMatch()
    taken = {}
    rank = {}
    for host, expression in mapping.items():
        if expression is None:
            continue
        if expression not in known:
            raise ValueError(f"mapping: {host!r} → {expression!r}, but the rig has no expression {expression!r} "
                             f"(it has {', '.join(expressions)})")
        if expression in taken:
            raise ValueError(f"mapping: {taken[expression]!r} and {host!r} both drive {expression!r}")
        taken[expression] = host
    exact = {name_key(e): e for e in expressions}
    synonym = {}
    for e in expressions:
        for word in SYNONYMS.get(e.lower(), ()):
            synonym.setdefault(name_key(word), e)
    for host in host_names:
        if host in mapping:
            continue
        key = name_key(host)
        if key in exact:
            expression, level = exact[key], 0
        elif key in synonym:
            expression, level = synonym[key], 1
        else:
            if key not in IGNORED_NAMES:
                result.unmatched_hosts.append(host)
            continue
        if expression in taken and (taken[expression] in mapping or rank[expression] <= level):
            result.ambiguous.setdefault(expression, []).append(host)
            continue
        if expression in taken:  # a synonym gave way to the exact name
            result.ambiguous.setdefault(expression, []).append(taken[expression])
        taken[expression], rank[expression] = host, level
    result.by_expression = {e: taken[e] for e in expressions if e in taken}
    result.unmatched_expressions = [e for e in expressions if e not in taken]
    return result


# ---------------------------------------------------------------------------------------------------------
# The host graph

SCALAR_BINARY = ("add", "multiply", "divide", "maximum", "minimum")
OP_KINDS = ("texture_fetch", "texture_fetch_2d", "weight_input", "state_input", "attribute_input", "constant",
            "log") + SCALAR_BINARY
DIVERGENCE_ATTRIBUTE = "perfuse_divergence"


def _manifest_of(rig):
    return rig if isinstance(rig, dict) else rig.manifest


def is_legacy_graph(graph):
    """Whether `graph` is the first form: weight inputs are the *normalised* weights ("neutral" among
    them) and only one output."""
    return "outputs" not in graph or any(op.get("op") == "weight_input" and op.get("weight") == "neutral"
                                         for op in graph.get("ops", ()))


def host_graph(rig):
    """The rig's host graph (a dict, see /docs/blender.md "The graph"): {"ops": [...], "outputs":
    {"haemoglobin": i, "melanin": j, ...}}. rig: a perfuse.Rig or its manifest dict. A first-form graph
    is rewritten: raw weight inputs, clamped at 0, the neutral max(0, 1 − Σ), all divided by max(1, Σ)
    (docs/science.md Eq 5.1, blend_weights.h), in front of the old ops; a melanin output (the neutral melanin
    map) is added when the graph has none."""
    manifest = _manifest_of(rig)
    graph = manifest["graph"]
    if not is_legacy_graph(graph):
        result = {"ops": [dict(op) for op in graph["ops"]], "outputs": dict(graph["outputs"])}
    else:
        expressions = [e["name"] for e in manifest.get("expressions", [])]
        for op in graph["ops"]:
            name = op.get("weight")
            if op.get("op") == "weight_input" and name != "neutral" and name not in expressions:
                expressions.append(name)
        ops = []

        def emit(op):
            ops.append(op)
            return len(ops) - 1

        zero, one = emit({"op": "constant", "value": 0.0}), emit({"op": "constant", "value": 1.0})
        minus_one = emit({"op": "constant", "value": -1.0})
        clamped = {}
        total = None
        for name in expressions:
            raw = emit({"op": "weight_input", "weight": name})
            clamped[name] = emit({"op": "maximum", "a": raw, "b": zero})
            total = clamped[name] if total is None else emit({"op": "add", "a": total, "b": clamped[name]})
        if total is None:
            total = zero
        rest = emit({"op": "add", "a": one, "b": emit({"op": "multiply", "a": total, "b": minus_one})})
        neutral = emit({"op": "maximum", "a": rest, "b": zero})
        divisor = emit({"op": "maximum", "a": total, "b": one})
        normalised = {"neutral": emit({"op": "divide", "a": neutral, "b": divisor})}
        for name in expressions:
            normalised[name] = emit({"op": "divide", "a": clamped[name], "b": divisor})
        index = {}
        for i, op in enumerate(graph["ops"]):
            if op.get("op") == "weight_input":
                index[i] = normalised[op["weight"]]
                continue
            op = dict(op)
            for operand in ("a", "b"):
                if operand in op:
                    op[operand] = index[op[operand]]
            index[i] = emit(op)
        result = {"ops": ops, "outputs": {"haemoglobin": index[graph["output"]]}}
    if "melanin" not in result["outputs"]:
        maps = manifest.get("maps", {})
        melanin = maps.get("neutral_melanin")
        if melanin:
            result["ops"].append({"op": "texture_fetch", "texture": "neutral_melanin", "file": melanin["file"],
                                  "channel": melanin["channel"]})
            result["outputs"]["melanin"] = len(result["ops"]) - 1
    result["output"] = result["outputs"]["haemoglobin"]
    return result


def graph_weights(graph):
    """The weight input names of a graph, in op order, without repeats."""
    names = []
    for op in graph["ops"]:
        if op.get("op") == "weight_input" and op["weight"] not in names:
            names.append(op["weight"])
    return names


def graph_states(graph):
    """The state input names of a graph (rig states: exercise, alcohol, …), in op order, without repeats."""
    names = []
    for op in graph["ops"]:
        if op.get("op") == "state_input" and op["state"] not in names:
            names.append(op["state"])
    return names


def nearest_name(word, names):
    """The name of `names` nearest to `word` when near enough to be a slip (a third of its letters, at
    least two edits), else "": the core's perfuse::nearest_name (perfuse/base/text.h)."""
    def distance(a, b):
        row = list(range(len(b) + 1))
        for i in range(1, len(a) + 1):
            diagonal, row[0] = row[0], i
            for j in range(1, len(b) + 1):
                above = row[j]
                row[j] = min(row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1]))
                diagonal = above
        return row[len(b)]

    best, best_distance = "", max(2, len(word) // 3) + 1
    for name in names:
        d = distance(word, name)
        if d < best_distance:
            best, best_distance = name, d
    return best


class GraphHost:
    """What walk_graph calls, one method per op kind; a host adapter subclasses it and returns its own
    node (or socket) handles. Scalars and colours are whatever the host uses; walk_graph only passes them
    back in. Methods a host leaves out raise NotImplementedError naming the op kind."""

    def texture(self, op, path):
        """texture_fetch: the scalar channel op["channel"] of the EXR `path` at the mesh UV (bilinear,
        extend, Non-Color)."""
        raise NotImplementedError("texture_fetch")

    def texture_2d(self, op, path, u, v):
        """texture_fetch_2d: the colour op["channels"] of `path` at texture coordinates (u, v) (handles)."""
        raise NotImplementedError("texture_fetch_2d")

    def weight(self, name):
        """weight_input: the raw weight of expression `name` (the host's driven value)."""
        raise NotImplementedError("weight_input")

    def state(self, name):
        """state_input: the raw intensity (0..1) of rig state `name` (exercise, alcohol, …; e.g. a custom
        property). A host that does not drive states leaves this: its states stay at 0 (no change)."""
        return self.constant(0.0)

    def attribute(self, name):
        """attribute_input: a per-vertex float attribute of the mesh, interpolated over faces."""
        raise NotImplementedError("attribute_input")

    def constant(self, value):
        raise NotImplementedError("constant")

    def math(self, kind, a, b=None):
        """kind in add, multiply, divide, maximum, minimum (a, b) or log (a: natural logarithm)."""
        raise NotImplementedError(kind)


def check_graph(graph):
    """Raises ValueError naming the op when the graph is malformed (unknown kind, operand not earlier,
    missing field, output out of range)."""
    ops = graph.get("ops")
    if not isinstance(ops, list):
        raise ValueError("graph: \"ops\" must be a list")
    needs = {"texture_fetch": ("file", "channel"), "texture_fetch_2d": ("file", "channels", "a", "b"),
             "weight_input": ("weight",), "state_input": ("state",), "attribute_input": ("attribute",),
             "constant": ("value",),
             "log": ("a",)}
    for i, op in enumerate(ops):
        kind = op.get("op") if isinstance(op, dict) else None
        if kind not in OP_KINDS:
            raise ValueError(f"graph op {i}: unknown kind {kind!r} (known: {', '.join(OP_KINDS)})")
        for key in needs.get(kind, ("a", "b")):
            if key not in op:
                raise ValueError(f"graph op {i} ({kind}): no {key!r}")
        for key in ("a", "b"):
            if key in op and not (isinstance(op[key], int) and 0 <= op[key] < i):
                raise ValueError(f"graph op {i} ({kind}): operand {key}={op[key]!r} is not an earlier op")
    outputs = graph.get("outputs", {"haemoglobin": graph.get("output")})
    for name, index in outputs.items():
        if not (isinstance(index, int) and 0 <= index < len(ops)):
            raise ValueError(f"graph output {name!r}: {index!r} is not an op index (0..{len(ops) - 1})")


def graph_dependencies(graph, outputs):
    """The indices of the ops the named outputs depend on (themselves included), in evaluation order.
    Raises ValueError naming an output the graph does not have."""
    named = graph.get("outputs", {"haemoglobin": graph.get("output")})
    needed = set()
    for name in outputs:
        if name not in named:
            raise ValueError(f"graph: no output {name!r} (it has: {', '.join(sorted(named))})")
        needed.add(named[name])
    ops = graph["ops"]
    for i in range(len(ops) - 1, -1, -1):
        if i in needed:
            needed.update(ops[i][key] for key in ("a", "b") if key in ops[i])
    return sorted(needed)


def walk_graph(graph, folder, host, outputs=None):
    """Builds the graph with `host` (a GraphHost): one call per op in evaluation order; texture paths are
    resolved against the rig folder. outputs: the output names wanted (None: all; then only the ops they
    depend on are built). Returns {output name: handle}."""
    check_graph(graph)
    folder = Path(folder)
    named = graph.get("outputs", {"haemoglobin": graph.get("output")})
    wanted = list(named) if outputs is None else list(outputs)
    needed = None if outputs is None else set(graph_dependencies(graph, wanted))
    values = []
    for i, op in enumerate(graph["ops"]):
        if needed is not None and i not in needed:
            values.append(None)
            continue
        kind = op["op"]
        if kind == "texture_fetch":
            value = host.texture(op, folder / op["file"])
        elif kind == "texture_fetch_2d":
            value = host.texture_2d(op, folder / op["file"], values[op["a"]], values[op["b"]])
        elif kind == "weight_input":
            value = host.weight(op["weight"])
        elif kind == "state_input":
            value = host.state(op["state"])
        elif kind == "attribute_input":
            value = host.attribute(op["attribute"])
        elif kind == "constant":
            value = host.constant(float(op["value"]))
        elif kind == "log":
            value = host.math("log", values[op["a"]])
        else:
            value = host.math(kind, values[op["a"]], values[op["b"]])
        values.append(value)
    return {name: values[named[name]] for name in wanted}


def sample_bilinear(image, u, v):
    """image: (C, h, w) array, row 0 at the top; u, v arrays in UV (v up). Bilinear at pixel centres,
    edges clamped: what a host's Linear + Extend image texture does. Returns (C, *u.shape)."""
    channels, h, w = image.shape
    x = numpy.clip(u * w - 0.5, 0, w - 1)
    y = numpy.clip((1 - v) * h - 0.5, 0, h - 1)
    x0, y0 = numpy.floor(x).astype(int), numpy.floor(y).astype(int)
    x1, y1 = numpy.minimum(x0 + 1, w - 1), numpy.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    top = image[:, y0, x0] * (1 - fx) + image[:, y0, x1] * fx
    bottom = image[:, y1, x0] * (1 - fx) + image[:, y1, x1] * fx
    return top * (1 - fy) + bottom * fy


class _NumpyHost(GraphHost):
    def __init__(self, u, v, weights, attributes, load):
        self.u, self.v, self.weights, self.attributes, self.load = u, v, weights, attributes, load

    def texture(self, op, path):
        return sample_bilinear(self.load(path, [op["channel"]]), self.u, self.v)[0]

    def texture_2d(self, op, path, u, v):
        return sample_bilinear(self.load(path, list(op["channels"])), u, v)

    def weight(self, name):
        return numpy.full(self.u.shape, float(self.weights.get(name, 0.0)))

    def state(self, name):
        return numpy.full(self.u.shape, float(self.weights.get(name, 0.0)))

    def attribute(self, name):
        if name not in self.attributes:
            raise ValueError(f"attribute_input {name!r}: no such attribute given")
        return numpy.asarray(self.attributes[name], dtype=numpy.float64)

    def constant(self, value):
        return numpy.full(self.u.shape, value)

    def math(self, kind, a, b=None):
        with numpy.errstate(divide="ignore", invalid="ignore"):
            return {"add": numpy.add, "multiply": numpy.multiply, "divide": numpy.divide,
                    "maximum": numpy.maximum, "minimum": numpy.minimum}[kind](a, b) if kind != "log" else numpy.log(a)


def interpret_graph(graph, folder, weights, u, v, attributes=None, outputs=None, load=None):
    """Evaluates `graph` with numpy at texture coordinates (u, v) (arrays of one shape) for raw weights
    {expression: value}; attributes: {name: array of u's shape}. outputs: the names wanted (None: all);
    only the ops they need are evaluated. load(path, channels) → (C, h, w) array: how textures are read
    (None: perfuse.load, whichever backend). Returns {output: array} (colour outputs (3, *shape)). A second
    method beside the core's CPU evaluation, used to check hosts and rewrites, and the numpy backend's
    Rig.evaluate_output."""
    if load is None:
        import perfuse  # the binding reads the EXRs (names and channels as the rig says)

        cache = {}

        def load(path, channels):
            key = (str(path), tuple(channels))
            if key not in cache:
                cache[key] = numpy.array(perfuse.load(path, channels).array, dtype=numpy.float64)
            return cache[key]

    u, v = numpy.asarray(u, dtype=numpy.float64), numpy.asarray(v, dtype=numpy.float64)
    return walk_graph(graph, folder, _NumpyHost(u, v, weights, attributes or {}, load), outputs)


def texel_uv(width, height):
    """UV of every texel centre of a W × H map, row 0 at the top: (u, v) arrays of shape (H, W)."""
    y, x = numpy.mgrid[0:height, 0:width]
    return (x + 0.5) / width, 1 - (y + 0.5) / height


# ---------------------------------------------------------------------------------------------------------
# The wheel

def wheel_spokes(rig):
    """[(expression, angle in degrees)] of the rig's wheel, sorted by angle in [0, 360); extra states
    (no angle) are not on the wheel."""
    manifest = _manifest_of(rig)
    spokes = [(e["name"], float(e["wheel_angle_degrees"]) % 360.0) for e in manifest.get("expressions", [])
              if e.get("wheel_angle_degrees") is not None]
    return sorted(spokes, key=lambda s: s[1])


def _check_wheel(spokes):
    if len(spokes) < 2:
        raise ValueError(f"the wheel needs at least two spokes, the rig has {len(spokes)}")
    names = [name for name, _ in spokes]
    if len(set(names)) != len(names):
        raise ValueError(f"wheel spokes repeat a name: {names}")
    angles = [angle for _, angle in spokes]
    for i, (name, angle) in enumerate(spokes):
        nxt_name, nxt = spokes[(i + 1) % len(spokes)]
        gap = (nxt - angle) % 360.0 if len(spokes) > 1 else 360.0
        if gap == 0 or len(set(angles)) != len(angles):
            raise ValueError(f"wheel spokes {name} and {nxt_name} share the angle {angle}°")
        if gap >= 180.0:
            raise ValueError(f"wheel spokes {name} ({angle}°) and {nxt_name} ({nxt}°) are {gap}° apart; "
                             f"adjacent spokes must be less than 180° apart")


def wheel_sectors(spokes):
    """The wheel as its triangles: [(a, b, (ax, ay), (bx, by))], spoke a then b counter-clockwise."""
    _check_wheel(spokes)
    sectors = []
    for i, (a, angle_a) in enumerate(spokes):
        b, angle_b = spokes[(i + 1) % len(spokes)]
        pa = (math.cos(math.radians(angle_a)), math.sin(math.radians(angle_a)))
        pb = (math.cos(math.radians(angle_b)), math.sin(math.radians(angle_b)))
        sectors.append((a, b, pa, pb))
    return sectors


def _barycentric(pa, pb, x, y):
    det = pa[0] * pb[1] - pa[1] * pb[0]
    alpha = (x * pb[1] - y * pb[0]) / det
    beta = (pa[0] * y - pa[1] * x) / det
    return alpha, beta


def wheel_weights(spokes, x, y):
    """A wheel position → {"neutral": w0, spoke: w, ...}, Σ = 1: barycentric in the triangle (centre, a,
    b) of the two spokes around (x, y); past the chord ab, α and β are divided by α + β (neutral 0).
    The same rule as the core's perfuse::rig::wheel_weights (rig.wheel_weights(x, y))."""
    if not (math.isfinite(x) and math.isfinite(y)) or x * x + y * y > 1 + 1e-9:
        raise ValueError(f"wheel position ({x}, {y}) is outside the unit disc")
    result = {"neutral": 1.0}
    result.update({name: 0.0 for name, _ in spokes})
    for a, b, pa, pb in wheel_sectors(spokes):
        alpha, beta = _barycentric(pa, pb, x, y)
        if alpha >= -1e-12 and beta >= -1e-12:
            alpha, beta = max(alpha, 0.0), max(beta, 0.0)
            total = alpha + beta
            if total > 1:
                alpha, beta = alpha / total, beta / total
            result[a], result[b] = alpha, beta
            result["neutral"] = max(0.0, 1.0 - alpha - beta)
            break
    return result


def _number(value, digits=15):
    """Fixed-point text (no exponent: host expression parsers such as Blender's simple expressions
    do not read 1e-17); round-off below 10^-digits is 0."""
    value = round(float(value), digits)
    if value == 0:
        return "0"
    return format(value, f".{digits}f").rstrip("0").rstrip(".")


def wheel_sector_terms(spokes, x="x", y="y", digits=10):
    """The wheel weights sector by sector, as arithmetic expressions in x, y using only + − * /, min and
    max (no conditionals, no other calls), short enough for Blender's 256-character driver expressions:
    [{"a": spoke, "b": next spoke counter-clockwise, "weight_a": text, "weight_b": text}].

    In the sector (a, b), α = A·p and β = B·p (the barycentric coordinates, linear in p); a's weight is
    α / max(1, α + β) when α ≥ 0 and β ≥ 0, else 0. max(0, α) is already 0 for α < 0, so only β needs an
    indicator, written min(1, max(0, β·1e9 + 2)): 1 for β ≥ −1e-9 (round-off on the spoke's ray counts
    as inside), 0 below −2e-9 (and the weights are continuous across the ray). A spoke's weight is the
    larger of its two sectors' terms (both equal on the shared ray, 0 elsewhere)."""
    terms = []
    for a, b, pa, pb in wheel_sectors(spokes):
        det = pa[0] * pb[1] - pa[1] * pb[0]
        alpha = f"({_number(pb[1] / det, digits)}*{x}+{_number(-pb[0] / det, digits)}*{y})"
        beta = f"({_number(-pa[1] / det, digits)}*{x}+{_number(pa[0] / det, digits)}*{y})"

        def term(own, other):
            return f"max(0,{own})*min(1,max(0,{other}*1000000000+2))/max(1,{alpha}+{beta})"

        terms.append({"a": a, "b": b, "weight_a": term(alpha, beta), "weight_b": term(beta, alpha)})
    return terms


def wheel_expression(spokes, name, x="x", y="y", digits=15):
    """One spoke's wheel weight as a single arithmetic expression in x, y (+ − * /, min, max only), equal
    to wheel_weights(spokes, x, y)[name]: the larger of its two sectors' terms (wheel_sector_terms).
    Hosts whose expressions have a length limit (Blender: 256 characters) drive the sector terms as
    intermediate values instead."""
    names = [n for n, _ in spokes]
    if name not in names:
        raise ValueError(f"{name!r} is not a wheel spoke (spokes: {', '.join(names)})")
    parts = []
    for sector in wheel_sector_terms(spokes, x, y, digits):
        if sector["a"] == name:
            parts.append(sector["weight_a"])
        if sector["b"] == name:
            parts.append(sector["weight_b"])
    return parts[0] if len(parts) == 1 else f"max({parts[0]},{parts[1]})"


# ---------------------------------------------------------------------------------------------------------
# Bake

BAKE_PATTERN = "{output}.%04d.exr"  # {output} the output's name; the frame as perfuse.sequence reads it
EXISTING_POLICIES = {"skip": "skip", "overwrite": "overwrite", "error": "refuse"}  # bake_sequence's words


@dataclass
class BakeReport:
    written: list = field(default_factory=list)  # paths written
    skipped: list = field(default_factory=list)  # paths that existed and were left alone
    cancelled: bool = False


def bake_path(folder, output, frame, pattern=BAKE_PATTERN):
    """folder / pattern with {output} filled in and the frame put in by perfuse.sequence.frame_path (its
    tokens: %04d, ####, $F4; see perfuse/base/sequence.h)."""
    from . import sequence

    return Path(folder) / sequence.frame_path(pattern.format(output=output), frame, "pattern")


def evaluate_output(rig, output, weights):
    """The core's CPU evaluation of one output for raw weights {expression: value} (negatives count as 0)
    and raw state intensities {state: value} in the same dict (clamped to 0..1, as the graph does)."""
    weights = {name: value for name, value in weights.items() if name != "neutral"}
    state_names = set(getattr(rig, "states", ()))
    if output == "haemoglobin":
        states = {name: min(1.0, max(0.0, float(value))) for name, value in weights.items() if name in state_names}
        expressions = {name: value for name, value in weights.items() if name not in state_names}
        if not states:
            return rig.evaluate(expressions, clamp_negative=True)
        return rig.evaluate(expressions, clamp_negative=True, states=states)
    if hasattr(rig, "evaluate_output"):
        clamped = {name: max(0.0, float(value)) for name, value in weights.items()}
        return rig.evaluate_output(output, clamped)
    raise ValueError(f"bake: output {output!r} needs rig.evaluate_output, which this core does not have "
                     f"(only haemoglobin can be baked with it)")


def bake_sequence(rig, frames, weights_at, folder, outputs=("haemoglobin",), existing="skip",
                  pattern=BAKE_PATTERN, progress=None, pixel_type="float"):
    """Writes `outputs` for each frame: weights_at(frame) → {expression: raw weight} → the core's
    evaluation → bake_path(folder, output, frame), each written atomically by the core.

    existing, decided for the whole range before anything is written (perfuse.sequence.plan, the core's
    rule): "skip" leaves a frame whose outputs are all there (and does not evaluate it; a frame with only
    some of them, an interrupted one, is written again, whole), "overwrite" replaces them, "error" raises
    FileExistsError (perfuse.sequence.OutputExistsError) naming the first that exists.
    progress(done, total, path): called after each file; returning False cancels (report.cancelled).
    Returns a BakeReport."""
    from . import sequence

    if existing not in EXISTING_POLICIES:
        raise ValueError(f"existing must be skip, overwrite or error, not {existing!r}")
    frames = list(frames)
    folder = Path(folder)
    paths = {frame: [bake_path(folder, output, frame, pattern) for output in outputs] for frame in frames}
    every = [path for frame in frames for path in paths[frame]]
    if len(set(every)) < len(every):
        raise ValueError(f"bake: pattern {pattern!r} gives two outputs one path: put {{output}} and a frame "
                         f"token (%04d, ####, $F4) in it")
    for parent in sorted({path.parent for path in every}):
        parent.mkdir(parents=True, exist_ok=True)
    actions = sequence.plan([(frame, paths[frame]) for frame in frames], EXISTING_POLICIES[existing],
                            overwrite_hint='existing="overwrite"', skip_hint='existing="skip"')
    report = BakeReport()
    done, total = 0, len(frames) * len(outputs)
    for frame, action in zip(frames, actions):
        weights = dict(weights_at(frame)) if action == "write" else None
        for output, path in zip(outputs, paths[frame]):
            if action == "skip":
                report.skipped.append(path)
            else:
                evaluate_output(rig, output, weights).save(os.fspath(path), pixel_type)
                report.written.append(path)
            done += 1
            if progress is not None and progress(done, total, path) is False:
                report.cancelled = True
                return report
    return report
