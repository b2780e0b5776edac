"""The numpy backend (perfuse._numpy) against the native library on the same inputs: rig loading, evaluation
at many weight sets, every graph output, wheel weights, per-vertex divergence; and the binding as a whole
with PERFUSE_BACKEND=numpy and no library at all.

Expectation: the native library (a second implementation, in C++). Tolerance: _compare.py's
max |numpy − native| <= 1e-6 · max |native| + 1e-12 per compared array. Rigs are built by
`perfuse rig build` (PERFUSE_CLI), as tests/python/test_rig_binding.py builds them.
"""

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perfuse
from _compare import CLI, _numpy, assert_equal_within_rounding, needs_native

REPO = Path(__file__).resolve().parents[2]
ICT_FACE = Path(os.environ.get("PERFUSE_ICT_FACE", "/work/shared/data/faces/ict-facekit"))
EXPRESSIONS = ["joy", "anger", "fear", "sadness", "exercise"]  # "exercise": an extra state, off the wheel

WEIGHT_SETS = [
    {},  # the neutral alone
    {"joy": 1.0},
    {"joy": 0.6, "anger": 0.4},  # Σ = 1: no neutral
    {"joy": 0.3, "fear": 0.2},  # Σ < 1: the neutral takes the rest
    {"joy": 1.0, "anger": 1.0, "fear": 0.7, "sadness": 0.5, "exercise": 0.4},  # Σ > 1: normalised
    {"exercise": 0.8},
    {"fear": 1e-7, "sadness": 0.999},
]
NEGATIVE_SETS = [{"anger": -0.5, "joy": 0.7}, {"sadness": -2.0}, {"joy": -1e-7, "fear": 0.4}]
STATES = ["flush", "chill"]  # rig states (per-texel gain maps), on the rigs built with states=True
STATE_SETS = [({"joy": 0.6}, {"flush": 0.8}), ({}, {"flush": 1.0, "chill": 0.5}), ({"anger": 1.0}, {"chill": 1.0}),
              ({"fear": 0.3}, {"flush": 0.0})]


def smooth_field(rng, width, height, scale):
    y, x = np.mgrid[0:height, 0:width] / max(width, height)
    return scale * (1 + 0.3 * np.sin(6 * x + rng.random()) * np.cos(5 * y + rng.random())) + \
        0.002 * rng.standard_normal((height, width))


def build_rig(folder, width, height, factor, albedo=False, beta=False, seed=3, states=False, blending=None):
    """A rig by the CLI: four spokes and an extra state, gains on two, optionally an albedo LUT, β, two
    rig states (gain maps: flush about 1.4, chill about 0.7) and a blending ("additive": a FACS rig's)."""
    rng = np.random.default_rng(seed)
    for name in ["neutral", "melanin"] + EXPRESSIONS:
        scale = 0.05 if name == "melanin" else 0.02 + 0.01 * rng.random()
        perfuse.Map.from_array(smooth_field(rng, width, height, scale).astype(np.float32), ["Y"]) \
            .save(folder / f"{name}.exr")
    rig = folder / f"rig_{width}x{height}_f{factor}{'_' + blending if blending else ''}.perfuse"
    command = [CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
               "--radius", "3", "--factor", str(factor), "--gain", "joy=1.3", "--gain", "anger=0.8", "--out", rig,
               "--angle", "joy=0", "--angle", "fear=100", "--angle", "sadness=190", "--angle", "anger=280"]
    for name in EXPRESSIONS:
        command += ["--expression", f"{name}={folder / (name + '.exr')}"]
    if blending:
        command += ["--blending", blending]
    if albedo:
        subprocess.run([CLI, "albedo", "--melanin", folder / "melanin.exr", "--haemoglobin", folder / "neutral.exr",
                        "--out", folder / "unused.exr", "--lut-out", folder / "lut.exr", "--grid", "24",
                        "--space", "Linear Rec.709"], check=True, capture_output=True)
        command += ["--albedo-lut", folder / "lut.exr"]
    if beta:
        perfuse.Map.from_array(smooth_field(rng, width, height, 0.4).astype(np.float32), ["Y"]).save(folder / "beta.exr")
        command += ["--beta", folder / "beta.exr"]
    if states:
        for name, level in zip(STATES, (1.4, 0.7)):
            gain = smooth_field(rng, width, height, level).astype(np.float32)
            perfuse.Map.from_array(gain, ["gain"]).save(folder / f"{name}_{width}.exr")
            command += ["--state", f"{name}={folder / f'{name}_{width}.exr'}"]
    subprocess.run(command, check=True, capture_output=True)
    return rig


@pytest.fixture(scope="module")
def rigs(tmp_path_factory):
    """Rigs of several shapes: square and not; factor 4 over a size it divides and one it does not (the
    clamped last low-resolution column), factor 1 and 3; the full one with every graph output."""
    if not perfuse.backend().startswith("native"):
        pytest.skip(f"the native library is the expectation; perfuse.backend() is {perfuse.backend()}")
    folder = tmp_path_factory.mktemp("numpy_rigs")
    (folder / "additive").mkdir()
    return {"full 42x30 f4": build_rig(folder, 42, 30, 4, albedo=True, beta=True, states=True),
            "square 48 f4": build_rig(folder, 48, 48, 4, seed=5),
            "odd 37x23 f3": build_rig(folder, 37, 23, 3, seed=6, states=True),
            "f1 20x16": build_rig(folder, 20, 16, 1, seed=8),
            "additive 42x30 f4": build_rig(folder / "additive", 42, 30, 4, albedo=True, seed=9, states=True,
                                           blending="additive")}


def both(path):
    return _numpy.Rig.load(path), perfuse.Rig.load(path)


def assert_same_map(ours, theirs, what):
    assert (ours.channel_names, ours.color_space, ours.unit) == (theirs.channel_names, theirs.color_space, theirs.unit)
    return assert_equal_within_rounding(ours.array, theirs.array, what)


# ---- the rig ----

@needs_native
def test_a_rig_loads_with_the_same_shape_names_and_manifest(rigs):
    for name, path in rigs.items():
        ours, theirs = both(path)
        assert (ours.width, ours.height, ours.expressions) == (theirs.width, theirs.height, theirs.expressions), name
        assert ours.manifest == theirs.manifest, name  # graph included: the same ops in the same order
        assert ours.outputs == theirs.outputs and ours.folder == theirs.folder, name
    assert both(rigs["full 42x30 f4"])[0].outputs == ["albedo", "geometric_albedo", "geometric_haemoglobin",
                                                      "haemoglobin", "melanin"]


@needs_native
def test_evaluate_equals_native(rigs):
    worst = 0.0
    for name, path in rigs.items():
        ours, theirs = both(path)
        for weights in WEIGHT_SETS:
            worst = max(worst, assert_same_map(ours.evaluate(weights), theirs.evaluate(weights), f"{name} {weights}"))
        for weights in NEGATIVE_SETS:
            worst = max(worst, assert_same_map(ours.evaluate(weights, clamp_negative=True),
                                               theirs.evaluate(weights, clamp_negative=True), f"{name} {weights}"))
    print(f"evaluate: worst max|numpy - native| / max|native| = {worst:.3g}")


@needs_native
def test_evaluate_with_states_equals_native(rigs):
    worst = 0.0
    for name in ("full 42x30 f4", "odd 37x23 f3"):
        ours, theirs = both(rigs[name])
        assert ours.states == theirs.states == STATES
        for weights, states in STATE_SETS:
            worst = max(worst, assert_same_map(ours.evaluate(weights, states=states),
                                               theirs.evaluate(weights, states=states), f"{name} {states}"))
            # The graph's raw inputs (states among them) by both interpreters, every output.
            for output in ("haemoglobin", "albedo") if name.startswith("full") else ("haemoglobin",):
                raw = dict(weights, **states)
                worst = max(worst, assert_same_map(ours.evaluate_output(output, raw),
                                                   theirs.evaluate_output(output, raw), f"{name} {output} {raw}"))
    assert both(rigs["square 48 f4"])[1].states == []
    print(f"evaluate with states: worst max|numpy - native| / max|native| = {worst:.3g}")


@needs_native
def test_state_errors_are_the_native_ones(rigs):
    ours, theirs = both(rigs["full 42x30 f4"])
    for states in ({"flsh": 0.5}, {"flush": 1.5}, {"chill": float("nan")}, {"exercise": 0.5}):
        mine, native = failure(lambda: ours.evaluate({}, states=states)), \
            failure(lambda: theirs.evaluate({}, states=states))
        assert (str(mine), mine.code) == (str(native), native.code), states
    assert "did you mean flush?" in str(failure(lambda: theirs.evaluate({}, states={"flsh": 0.5})))


@needs_native
def test_evaluate_at_wheel_weights_equals_native(rigs):
    ours, theirs = both(rigs["square 48 f4"])
    for angle in range(0, 360, 45):
        x, y = 0.8 * math.cos(math.radians(angle)), 0.8 * math.sin(math.radians(angle))
        weights = {k: v for k, v in theirs.wheel_weights(x, y).items() if k != "neutral"}
        assert_same_map(ours.evaluate(weights), theirs.evaluate(weights), f"wheel at {angle}°")


def failure(call):
    try:
        call()
    except perfuse.PerfuseError as error:
        return error
    raise AssertionError("no PerfuseError")


@needs_native
def test_evaluation_errors_are_the_native_ones(rigs):
    ours, theirs = both(rigs["square 48 f4"])
    cases = [lambda rig: rig.evaluate({"frown": 1.0}), lambda rig: rig.evaluate({"joy": -0.5}),
             lambda rig: rig.evaluate({"joy": float("nan")}), lambda rig: rig.evaluate_output("albedo", {}),
             lambda rig: rig.evaluate_output("haemoglobin", {"frown": 1}), lambda rig: rig.wheel_weights(0.9, 0.9),
             lambda rig: rig.wheel_weights(float("inf"), 0)]
    for i, case in enumerate(cases):
        mine, native = failure(lambda: case(ours)), failure(lambda: case(theirs))
        assert (type(mine), mine.code) == (type(native), native.code), i
        assert str(mine) == str(native), i
    full_ours, full_theirs = both(rigs["full 42x30 f4"])
    for rig in (full_ours, full_theirs):
        with pytest.raises(perfuse.InvalidArgumentError, match="perfuse_divergence"):
            rig.evaluate_output("geometric_haemoglobin", {})


@needs_native
def test_rig_folder_errors_name_the_file_as_the_native_ones_do(rigs, tmp_path):
    source = rigs["f1 20x16"]
    cases = {}
    for name, change in {
        "missing map": lambda folder: (folder / "h0.exr").unlink(),
        "wrong channel": lambda folder: perfuse.Map.from_array(np.zeros((16, 20), np.float32), ["other"])
            .save(folder / "h0.exr"),
        "wrong size": lambda folder: perfuse.Map.from_array(np.zeros((16, 21), np.float32), ["h0"])
            .save(folder / "h0.exr"),
        "NaN": lambda folder: perfuse.Map.from_array(np.full((16, 20), np.nan, np.float32), ["h0"])
            .save(folder / "h0.exr"),
        "bad json": lambda folder: (folder / "rig.json").write_text("{ \"schema\": "),
        "bad gain": lambda folder: (folder / "rig.json").write_text(
            (folder / "rig.json").read_text().replace('"gain": 1.3', '"gain": -1')),
        "escaping file": lambda folder: (folder / "rig.json").write_text(
            (folder / "rig.json").read_text().replace('"h0.exr"', '"../h0.exr"')),
    }.items():
        folder = tmp_path / name.replace(" ", "_") / "subject.perfuse"
        shutil.copytree(source, folder)
        change(folder)
        cases[name] = folder
    cases["no folder"] = tmp_path / "absent.perfuse"
    for name, folder in cases.items():
        mine, native = failure(lambda: _numpy.Rig.load(folder)), failure(lambda: perfuse.Rig.load(folder))
        assert (type(mine), mine.code) == (type(native), native.code), name
        if name != "bad json":  # the byte offset of a JSON syntax error is the parser's own
            assert str(mine) == str(native), name
        assert str(folder) in str(mine), name


# ---- wheel weights ----

def wheel_points():
    """A polar grid of the disc, the rim, every spoke's ray and the centre."""
    points = [(0.0, 0.0)]
    for radius in (0.05, 0.3, 0.55, 0.8, 0.95, 1.0):
        points += [(radius * math.cos(t), radius * math.sin(t)) for t in np.linspace(0, 2 * math.pi, 73)]
    for angle in (0, 100, 190, 280):
        points += [(r * math.cos(math.radians(angle)), r * math.sin(math.radians(angle))) for r in (0.2, 0.7, 1.0)]
    return points


@needs_native
def test_wheel_weights_equal_native_at_many_points(rigs):
    ours, theirs = both(rigs["full 42x30 f4"])
    worst = 0.0
    for x, y in wheel_points():
        mine, native = ours.wheel_weights(x, y), theirs.wheel_weights(x, y)
        assert list(mine) == list(native) and native["exercise"] == 0.0
        worst = max(worst, assert_equal_within_rounding(list(mine.values()), list(native.values()), f"({x}, {y})"))
    print(f"wheel weights: worst relative difference {worst:.3g}")


# ---- every graph output ----

@needs_native
def test_every_graph_output_equals_native(rigs):
    rng = np.random.default_rng(2)
    worst = 0.0
    for name, path in rigs.items():
        ours, theirs = both(path)
        texels = smooth_field(rng, theirs.width, theirs.height, 0.2).astype(np.float32) - 0.2
        divergence = {"numpy": _numpy.Map.from_array(texels, ["divergence"]),
                      "native": perfuse.Map.from_array(texels, ["divergence"])}
        for output in theirs.outputs:
            geometric = output.startswith("geometric")
            for weights in WEIGHT_SETS + NEGATIVE_SETS:
                mine = ours.evaluate_output(output, weights, divergence["numpy"] if geometric else None)
                native = theirs.evaluate_output(output, weights, divergence["native"] if geometric else None)
                worst = max(worst, assert_same_map(mine, native, f"{name} {output} {weights}"))
    print(f"graph outputs: worst max|numpy - native| / max|native| = {worst:.3g}")


# ---- surface divergence ----

def read_obj(path):
    """Vertex positions, face sizes and face vertex indices of an OBJ (v and f lines)."""
    positions, sizes, corners = [], [], []
    with open(path) as file:
        for line in file:
            if line.startswith("v "):
                positions.append([float(t) for t in line.split()[1:4]])
            elif line.startswith("f "):
                indices = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
                sizes.append(len(indices))
                corners += indices
    return np.array(positions), np.array(sizes), np.array(corners)


def mixed_mesh():
    """A wavy 9 × 7 grid whose cells are quads, triangle pairs, and (pairs of cells) hexagons, plus one
    degenerate triangle (a repeated vertex) and an unused vertex."""
    n, m = 9, 7
    y, x = np.mgrid[0:m, 0:n]
    positions = np.stack([x.ravel(), y.ravel(), 0.3 * np.sin(x.ravel()) * np.cos(0.7 * y.ravel())], axis=1) / 4.0
    vertex = lambda i, j: j * n + i  # noqa: E731
    sizes, corners = [], []
    for j in range(m - 1):
        i = 0
        while i < n - 1:
            kind = (i + 2 * j) % 3
            if kind == 0 and i + 2 < n:  # a hexagon over two cells
                corners += [vertex(i, j), vertex(i + 1, j), vertex(i + 2, j), vertex(i + 2, j + 1),
                            vertex(i + 1, j + 1), vertex(i, j + 1)]
                sizes.append(6)
                i += 2
                continue
            if kind == 1:
                corners += [vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1),
                            vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1)]
                sizes += [3, 3]
            else:
                corners += [vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1), vertex(i, j + 1)]
                sizes.append(4)
            i += 1
    corners += [0, 0, 1]  # degenerate: skipped by both
    sizes.append(3)
    positions = np.vstack([positions, [[5.0, 5.0, 5.0]]])  # unused: 0 in both
    return positions, np.array(sizes), np.array(corners)


def deformations(positions):
    rng = np.random.default_rng(9)
    angle = 0.6
    rotation = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]])
    extent = np.ptp(positions, axis=0).max()
    return {"rigid": positions @ rotation.T + [1.0, -2.0, 0.5],
            "uniform scale": positions * 1.07,
            "smooth": positions + 0.05 * extent * np.sin(positions[:, [1, 2, 0]] / extent * 3.0),
            "noisy": positions + 0.01 * extent * rng.standard_normal(positions.shape)}


@needs_native
def test_divergence_per_vertex_equals_native_on_a_mixed_polygon_mesh():
    positions, sizes, corners = mixed_mesh()
    assert {3, 4, 6} <= set(sizes.tolist())
    ours, theirs = _numpy.Divergence(positions, sizes, corners), perfuse.Divergence(positions, sizes, corners)
    assert ours._degenerate_triangle_count == 1  # the repeated-vertex triangle
    for name, frame in deformations(positions).items():
        native = theirs.per_vertex(frame)
        assert_equal_within_rounding(ours.per_vertex(frame), native, name)
    out = np.empty(len(positions), np.float32)
    assert ours.per_vertex(positions * 1.07, out=out) is out


@needs_native
def test_divergence_per_vertex_equals_native_on_the_ict_face():
    if not (ICT_FACE / "neutral.obj").is_file():
        pytest.skip(f"the ICT face is not at {ICT_FACE} (set PERFUSE_ICT_FACE to its folder)")
    rest, sizes, corners = read_obj(ICT_FACE / "neutral.obj")
    ours, theirs = _numpy.Divergence(rest, sizes, corners), perfuse.Divergence(rest, sizes, corners)
    targets = [ICT_FACE / f"{name}.obj" for name in ("jawOpen", "mouthSmile_L", "browInnerUp_L", "cheekPuff_L")]
    frames = {target.stem: read_obj(target)[0] for target in targets if target.is_file()}
    assert len(frames) == 4, f"expected the four targets in {ICT_FACE}"
    frames.update({f"ICT {name}": frame for name, frame in deformations(rest).items()})
    worst = max(assert_equal_within_rounding(ours.per_vertex(frame), theirs.per_vertex(frame), name)
                for name, frame in frames.items())
    print(f"ICT divergence: worst max|numpy - native| / max|native| = {worst:.3g}")


@needs_native
def test_divergence_errors_are_the_native_ones():
    positions, sizes, corners = mixed_mesh()
    cases = {"corner out of range": (positions, sizes, np.where(corners == 5, 500, corners)),
             "two-corner face": (positions, np.concatenate([[2], sizes]), np.concatenate([[0, 1], corners])),
             "NaN rest": (np.where(np.arange(len(positions))[:, None] == 3, np.nan, positions), sizes, corners)}
    for name, arguments in cases.items():
        mine, native = failure(lambda: _numpy.Divergence(*arguments)), failure(lambda: perfuse.Divergence(*arguments))
        assert (type(mine), str(mine)) == (type(native), str(native)), name
    ours, theirs = _numpy.Divergence(positions, sizes, corners), perfuse.Divergence(positions, sizes, corners)
    broken = positions.copy()
    broken[7] = np.inf
    for frame in (positions[:-2], broken):
        mine, native = failure(lambda: ours.per_vertex(frame)), failure(lambda: theirs.per_vertex(frame))
        assert (type(mine), str(mine)) == (type(native), str(native))
    with pytest.raises(ValueError, match="face_sizes"):
        _numpy.Divergence(positions, sizes, corners[:-1])


# ---- per-texel divergence (the `perfuse geo divergence --per texel` mesh method) ----

def read_obj_with_uvs(path):
    """Positions, UVs, face sizes, face vertices and face UV indices (-1: none) of an OBJ."""
    positions, uvs, sizes, corners, corner_uvs = [], [], [], [], []
    with open(path) as file:
        for line in file:
            tokens = line.split()
            if tokens and tokens[0] == "v":
                positions.append([float(t) for t in tokens[1:4]])
            elif tokens and tokens[0] == "vt":
                uvs.append([float(t) for t in tokens[1:3]])
            elif tokens and tokens[0] == "f":
                sizes.append(len(tokens) - 1)
                for corner in tokens[1:]:
                    parts = corner.split("/")
                    corners.append(int(parts[0]) - 1)
                    corner_uvs.append(int(parts[1]) - 1 if len(parts) > 1 and parts[1] else -1)
    return np.array(positions), np.array(uvs), np.array(sizes), np.array(corners), np.array(corner_uvs)


def write_obj(path, positions, uvs, sizes, corners, corner_uvs):
    """An OBJ whose positions and UVs are float32 values written exactly: the CLI (double) then sees what
    the binding (float32, as perfuse.h takes them) sees."""
    lines = ["v " + " ".join(repr(float(np.float32(c))) for c in p) for p in positions]
    lines += ["vt " + " ".join(repr(float(np.float32(c))) for c in uv) for uv in uvs]
    at = 0
    for size in sizes:
        lines.append("f " + " ".join(f"{corners[k] + 1}/{corner_uvs[k] + 1}" if corner_uvs[k] >= 0 else
                                     f"{corners[k] + 1}" for k in range(at, at + size)))
        at += size
    path.write_text("\n".join(lines) + "\n")


def cli_texels(tmp_path, rest_obj, frame_obj, size, padding):
    """The CLI's texel map and its --json report."""
    out = tmp_path / f"texels_{rest_obj.stem}_{size}_{padding}.exr"
    result = subprocess.run([CLI, "geo", "divergence", "--rest", rest_obj, "--mesh", frame_obj, "--per", "texel",
                             "--size", str(size), "--padding", str(padding), "--out", out, "--json"],
                            check=True, capture_output=True, text=True)
    return perfuse.load(out), json.loads(result.stdout)


def assert_same_texels(ours, cli, what):
    assert (ours.channel_names, ours.unit, ours.color_space) == (cli.channel_names, cli.unit, cli.color_space), what
    mine, theirs = ours.array, cli.array
    np.testing.assert_array_equal(np.isnan(mine), np.isnan(theirs), err_msg=f"{what}: which texels are covered")
    covered = ~np.isnan(theirs)
    assert covered.any(), what
    assert_equal_within_rounding(mine[covered], theirs[covered], what)


def uv_mesh():
    """mixed_mesh() with UVs: two charts (a seam down the middle, the right chart moved and mirrored), a
    face without UVs, a face with collinear UVs, and a chart overlapping another."""
    positions, sizes, corners = mixed_mesh()
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    uvs, corner_uvs = [], []
    for f in range(len(sizes)):
        face = corners[offsets[f]:offsets[f + 1]]
        right = positions[face, 0].mean() > 1.0
        centre_x, centre_y = positions[face, 0].mean(), positions[face, 1].mean()
        for k, v in enumerate(face):
            x, y = positions[v, 0], positions[v, 1]
            if f == 3:
                corner_uvs.append(-1)  # no UVs: left out of the texture
                continue
            if f == 5:
                uvs.append((0.3 + 0.05 * k, 0.3 + 0.05 * k))  # collinear: a degenerate UV triangle fan
            elif f in (20, 21):  # inside the first chart: overlapping texels
                uvs.append((0.12 + (x - centre_x) / 5.0, 0.4 + (y - centre_y) / 2.0))
            else:
                uvs.append((0.52 + (2.0 - x) / 5.0, 0.05 + y / 2.0) if right else (0.02 + x / 5.0, 0.05 + y / 2.0))
            corner_uvs.append(len(uvs) - 1)
    return positions, np.array(uvs), sizes, corners, np.array(corner_uvs)


@needs_native
@pytest.mark.parametrize("size, padding", [(64, 2), (97, 0), (128, 4)])
def test_per_texel_divergence_equals_the_cli_on_a_mesh_with_seams(tmp_path, size, padding):
    positions, uvs, sizes, corners, corner_uvs = uv_mesh()
    frame = deformations(positions)["smooth"]
    write_obj(tmp_path / "rest.obj", positions, uvs, sizes, corners, corner_uvs)
    write_obj(tmp_path / "frame.obj", frame, uvs, sizes, corners, corner_uvs)
    cli, report = cli_texels(tmp_path, tmp_path / "rest.obj", tmp_path / "frame.obj", size, padding)
    warnings = " ".join(report["warnings"])  # the mesh exercises what it is meant to
    assert "overlapping UV charts" in warnings and "faces without UVs left out" in warnings
    rest32 = positions.astype(np.float32)
    texels = {}
    for backend in (_numpy, perfuse):
        divergence = backend.Divergence(rest32, sizes, corners)
        texels[backend] = divergence.per_texel(frame.astype(np.float32), uvs, corner_uvs, size, padding)
        assert_same_texels(texels[backend], cli, f"{backend.__name__} {size} {padding}")
    assert_same_texels(texels[_numpy], texels[perfuse], f"numpy against native {size} {padding}")


@needs_native
def test_per_texel_divergence_equals_the_cli_on_the_ict_face(tmp_path):
    if not (ICT_FACE / "neutral.obj").is_file():
        pytest.skip(f"the ICT face is not at {ICT_FACE} (set PERFUSE_ICT_FACE to its folder)")
    rest, uvs, sizes, corners, corner_uvs = read_obj_with_uvs(ICT_FACE / "neutral.obj")
    frame = read_obj_with_uvs(ICT_FACE / "jawOpen.obj")[0]
    write_obj(tmp_path / "neutral.obj", rest, uvs, sizes, corners, corner_uvs)
    write_obj(tmp_path / "jawOpen.obj", frame, uvs, sizes, corners, corner_uvs)
    cli, _ = cli_texels(tmp_path, tmp_path / "neutral.obj", tmp_path / "jawOpen.obj", 256, 2)
    ours = _numpy.Divergence(rest.astype(np.float32), sizes, corners).per_texel(frame, uvs, corner_uvs, 256, 2)
    assert_same_texels(ours, cli, "ICT face")
    native = perfuse.Divergence(rest.astype(np.float32), sizes, corners).per_texel(frame, uvs, corner_uvs, 256, 2)
    assert_same_texels(ours, native, "ICT face, numpy against native")


@needs_native
def test_per_texel_keeps_its_layout_and_checks_it_as_the_native_library_does():
    positions, uvs, sizes, corners, corner_uvs = uv_mesh()
    ours, theirs = _numpy.Divergence(positions, sizes, corners), perfuse.Divergence(positions, sizes, corners)
    frames = deformations(positions)
    first = ours.per_texel(frames["smooth"], uvs, corner_uvs, (40, 24), 1)
    assert first.shape == (1, 24, 40)
    assert_same_texels(ours.per_texel(frames["noisy"], uvs, corner_uvs, (40, 24), 1),
                       theirs.per_texel(frames["noisy"], uvs, corner_uvs, (40, 24), 1), "second frame, same layout")
    cases = {"no UVs": (uvs[:0], corner_uvs, 32, 2), "too large": (uvs, corner_uvs, 20000, 2),
             "negative padding": (uvs, corner_uvs, 32, -1), "corner count": (uvs, corner_uvs[:-1], 32, 2),
             "UV out of range": (uvs, np.where(corner_uvs == 2, len(uvs) + 4, corner_uvs), 32, 2)}
    for name, (layout_uvs, layout_corners, size, padding) in cases.items():
        mine = failure(lambda: ours.per_texel(positions, layout_uvs, layout_corners, size, padding))
        native = failure(lambda: theirs.per_texel(positions, layout_uvs, layout_corners, size, padding))
        assert (type(mine), str(mine)) == (type(native), str(native)), name
    assert ours.per_texel(frames["smooth"], uvs, corner_uvs, (40, 24), 1).array.tobytes() == first.array.tobytes()


@needs_native
def test_rig_maps_and_the_geometric_haemoglobin_equal_native(rigs):
    ours, theirs = both(rigs["full 42x30 f4"])
    for name in ("neutral_haemoglobin", "neutral_melanin", "h0", "beta", "albedo_lut"):
        mine, native = ours.map(name), theirs.map(name)
        assert (mine.channel_names, mine.color_space, mine.unit) == \
            (native.channel_names, native.color_space, native.unit), name
        np.testing.assert_array_equal(mine.array, native.array, err_msg=name)
    plain_ours, plain_theirs = both(rigs["f1 20x16"])
    for name in ("beta", "albedo_lut", "frown"):
        mine, native = failure(lambda: plain_ours.map(name)), failure(lambda: plain_theirs.map(name))
        assert (type(mine), str(mine)) == (type(native), str(native)), name
    rng = np.random.default_rng(12)
    texels = (smooth_field(rng, 42, 30, 0.1) - 0.1).astype(np.float32)
    texels[:3] = np.nan  # outside the charts: the neutral stays
    inputs = {"numpy": (ours.map("neutral_haemoglobin"), ours.map("beta"), _numpy.Map.from_array(texels, ["d"])),
              "native": (theirs.map("neutral_haemoglobin"), theirs.map("beta"), perfuse.Map.from_array(texels, ["d"]))}
    mine, native = _numpy.geometric_haemoglobin(*inputs["numpy"]), perfuse.geometric_haemoglobin(*inputs["native"])
    assert_same_map(mine, native, "geometric haemoglobin")
    np.testing.assert_array_equal(mine.array[0, :3], theirs.map("neutral_haemoglobin").array[0, :3])
    small = {"numpy": _numpy.Map.create(5, 5, 1), "native": perfuse.Map.create(5, 5, 1)}
    mine = failure(lambda: _numpy.geometric_haemoglobin(inputs["numpy"][0], small["numpy"], inputs["numpy"][2]))
    native = failure(lambda: perfuse.geometric_haemoglobin(inputs["native"][0], small["native"], inputs["native"][2]))
    assert (type(mine), str(mine)) == (type(native), str(native))


# ---- the binding without the library ----

CHILD = r"""
import json, sys
import numpy as np
import perfuse
report = {"backend": perfuse.backend(), "version": perfuse.version(), "version_info": perfuse.version_info()}
rig = perfuse.Rig.load(sys.argv[1])
report["expressions"] = rig.expressions
np.save(sys.argv[2] + "/evaluate.npy", rig.evaluate({"joy": 0.6, "anger": -0.2}, clamp_negative=True).array)
np.save(sys.argv[2] + "/albedo.npy", rig.evaluate_output("albedo", {"joy": 0.6}).array)
report["wheel"] = rig.wheel_weights(0.3, 0.4)
h0 = perfuse.load(rig.file_path("h0.exr"), ["h0"])
np.save(sys.argv[2] + "/h0.npy", h0.array)
positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
report["divergence"] = perfuse.Divergence(positions, [4], [0, 1, 2, 3]).per_vertex(positions * 1.1).tolist()
from perfuse import host
baked = host.bake_sequence(rig, [1, 2], lambda frame: {"joy": 0.3 * frame}, sys.argv[2] + "/bake")
report["baked"] = [str(path) for path in baked.written]
for name, call in {"save": lambda: h0.save(sys.argv[2] + "/x.png"), "transform": lambda: h0.transform("ACEScg"),
                   "color_spaces": perfuse.color_spaces}.items():
    try:
        call()
        report[name] = "no error"
    except perfuse.NativeLibraryRequired as error:
        report[name] = str(error)
seen = []
perfuse.set_error_callback(lambda code, message: seen.append((int(code), message)))
try:
    perfuse.load(sys.argv[2] + "/absent.exr")
except perfuse.MissingFileError:
    pass
report["callback"] = seen
print(json.dumps(report))
"""


def run_child(environment, *arguments, package_root=REPO / "core" / "python"):
    env = {k: v for k, v in os.environ.items() if k not in ("PERFUSE_LIBRARY", "PERFUSE_BACKEND")}
    env.update(environment, PYTHONPATH=str(package_root))
    return subprocess.run([sys.executable, "-c", CHILD, *map(str, arguments)], env=env, capture_output=True,
                          text=True, timeout=120)


@needs_native
def test_the_binding_works_with_the_numpy_backend_and_no_library(rigs, tmp_path):
    rig = rigs["full 42x30 f4"]
    result = run_child({"PERFUSE_BACKEND": "numpy", "PERFUSE_LIBRARY": str(tmp_path / "nowhere" / "libperfuse.so")},
                       rig, tmp_path)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["backend"] == "numpy ($PERFUSE_BACKEND=numpy)"
    assert tuple(report["version_info"]) == perfuse.version_info() and report["version"] == perfuse.version()
    native = perfuse.Rig.load(rig)
    assert report["expressions"] == native.expressions
    assert_equal_within_rounding(np.load(tmp_path / "evaluate.npy"),
                                 native.evaluate({"joy": 0.6, "anger": -0.2}, clamp_negative=True).array, "evaluate")
    assert_equal_within_rounding(np.load(tmp_path / "albedo.npy"), native.evaluate_output("albedo", {"joy": 0.6}).array,
                                 "albedo")
    assert_equal_within_rounding(list(report["wheel"].values()), list(native.wheel_weights(0.3, 0.4).values()), "wheel")
    np.testing.assert_array_equal(np.load(tmp_path / "h0.npy"), perfuse.load(native.file_path("h0.exr"), ["h0"]).array)
    np.testing.assert_allclose(report["divergence"], 0.2, atol=1e-6)  # a uniform scale s: 2 (s - 1)
    for name in ("save", "transform", "color_spaces"):
        assert "needs the native library" in report[name] and "PERFUSE_BACKEND=numpy" in report[name], name
    # The bake writes its EXR sequence on the numpy backend too (its own OpenEXR writer).
    assert [os.path.basename(path) for path in report["baked"]] == ["haemoglobin.0001.exr", "haemoglobin.0002.exr"]
    for frame, path in zip((1, 2), report["baked"]):
        assert_equal_within_rounding(perfuse.load(path).array, native.evaluate({"joy": 0.3 * frame}).array,
                                     f"baked frame {frame}")
    assert report["callback"] == [[int(perfuse.ErrorCode.FILE_NOT_FOUND), f"{tmp_path}/absent.exr: no such file"]]


@needs_native
def test_without_a_findable_library_the_binding_falls_back_to_numpy_and_says_why(rigs, tmp_path):
    """A copy of the package outside the repository (no build/lib beside it), no PERFUSE_LIBRARY: auto."""
    copy = tmp_path / "site"
    shutil.copytree(REPO / "core" / "python" / "perfuse", copy / "perfuse")
    result = run_child({}, rigs["full 42x30 f4"], tmp_path, package_root=copy)
    assert result.returncode == 0, result.stderr
    backend = json.loads(result.stdout)["backend"]
    assert backend.startswith("numpy (libperfuse.so / libperfuse_runtime.so did not load (") and \
        "PERFUSE_LIBRARY: not set" in backend


@needs_native
def test_an_explicit_library_or_backend_that_cannot_load_is_an_error(rigs, tmp_path):
    missing = str(tmp_path / "nowhere" / "libperfuse.so")
    for environment in ({"PERFUSE_LIBRARY": missing}, {"PERFUSE_BACKEND": "native", "PERFUSE_LIBRARY": missing}):
        result = run_child(environment, rigs["f1 20x16"], tmp_path)
        assert result.returncode != 0 and "PerfuseLibraryNotFound" in result.stderr and missing in result.stderr
    result = run_child({"PERFUSE_BACKEND": "fortran"}, rigs["f1 20x16"], tmp_path)
    assert result.returncode != 0 and "PERFUSE_BACKEND='fortran'" in result.stderr


RUNTIME_CHILD = r"""
import json, sys
import numpy as np
import perfuse
rig = perfuse.Rig.load(sys.argv[1])
np.save(sys.argv[2] + "/runtime.npy", rig.evaluate({"joy": 0.6, "fear": 0.3}).array)
report = {"backend": perfuse.backend()}
image = perfuse.Map.from_array(np.ones((3, 2, 2), np.float32), ["R", "G", "B"])
for name, call in {"transform": lambda: image.transform("ACEScg"), "color_spaces": perfuse.color_spaces}.items():
    try:
        call()
        report[name] = "no error"
    except perfuse.NativeLibraryRequired as error:
        report[name] = str(error)
print(json.dumps(report))
"""


@needs_native
def test_the_binding_loads_the_host_runtime_which_has_no_colour(rigs, tmp_path):
    """libperfuse_runtime.so (docs/host_runtime.md) exports perfuse.h but the colour functions: the binding
    loads it as the native backend, its evaluation equals the numpy backend's, colour says what is missing."""
    runtime = Path(perfuse._native.lib._name).resolve().parent / "libperfuse_runtime.so"
    if not runtime.is_file():
        pytest.skip(f"no host runtime beside {perfuse._native.lib._name}")
    env = {k: v for k, v in os.environ.items() if k != "PERFUSE_BACKEND"}
    env.update(PERFUSE_LIBRARY=str(runtime), PYTHONPATH=str(REPO / "core" / "python"))
    result = subprocess.run([sys.executable, "-c", RUNTIME_CHILD, str(rigs["full 42x30 f4"]), str(tmp_path)],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["backend"] == f"native ({runtime})"
    for name in ("transform", "color_spaces"):
        assert "host runtime" in report[name] and "libperfuse.so" in report[name], report[name]
    ours = _numpy.Rig.load(rigs["full 42x30 f4"]).evaluate({"joy": 0.6, "fear": 0.3}).array
    assert_equal_within_rounding(ours, np.load(tmp_path / "runtime.npy"), "numpy against the host runtime")


def test_backend_names_the_native_library_or_why_not():
    if perfuse._native is not None:
        assert perfuse.backend() == f"native ({perfuse._native.lib._name})"
    else:
        assert perfuse.backend().startswith("numpy (")


def test_the_numpy_backends_version_is_the_projects():
    project = re.search(r"project\(perfuse VERSION (\d+)\.(\d+)\.(\d+)", (REPO / "CMakeLists.txt").read_text())
    from perfuse import _version
    assert _version.VERSION_INFO == tuple(int(part) for part in project.groups())
