"""The Blender add-on end to end in one Blender: each check is one headless Blender session
(addon_checks.py) on a rig built here by `perfuse rig build` from synthetic maps, with the add-on installed
the way a user installs it, from the zips the build made, into temporary user folders (nothing in $HOME):

  Blender 3.x    the legacy zip (perfuse_blender-VERSION.zip) by bpy.ops.preferences.addon_install;
                 the add-on is the module perfuse_blender
  Blender 4.2+   the extension zip (perfuse-VERSION-extension.zip) by bpy.ops.extensions.package_install_files
                 into the user repository user_default; the add-on is bl_ext.user_default.perfuse

Which Blender (ctest sets one; tests/blender/CMakeLists.txt registers one test per Blender):
  PERFUSE_BLENDER=PATH          a Blender program (Debian's): blender -b --factory-startup -P addon_checks.py
  PERFUSE_BPY_PYTHON=PATH       the python of a venv holding the bpy module (scripts/install_blender_wheels.sh):
                                bpy_launcher.py runs addon_checks.py in it
  PERFUSE_BLENDER_VERSION       the version that must answer (bpy.app.version_string starts with it)
Also PERFUSE_ADDON_ZIP, PERFUSE_EXTENSION_ZIP, PERFUSE_CLI, PERFUSE_LIBRARY, PYTHONPATH.
"""
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import perfuse

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
BLENDER = os.environ.get("PERFUSE_BLENDER", "")
BPY_PYTHON = os.environ.get("PERFUSE_BPY_PYTHON", "")
EXPECTED_VERSION = os.environ.get("PERFUSE_BLENDER_VERSION", "")
ZIP = os.environ.get("PERFUSE_ADDON_ZIP", str(REPO / "build" / "blender_addon" / "perfuse_blender-0.1.0.zip"))
EXTENSION_ZIP = os.environ.get("PERFUSE_EXTENSION_ZIP",
                               str(REPO / "build" / "blender_addon" / "perfuse-0.1.0-extension.zip"))
CLI = os.environ.get("PERFUSE_CLI", str(REPO / "build" / "bin" / "perfuse"))
FACE = REPO.parent / "shared" / "data" / "faces" / "ict-facekit"
SIZE = 32


def smooth(rng, size, scale):
    y, x = np.mgrid[0:size, 0:size] / size
    return (scale * (1 + 0.4 * np.sin(5 * x + 6 * rng.random()) * np.cos(4 * y + 6 * rng.random())) +
            0.1 * scale * rng.standard_normal((size, size))).astype(np.float32)


def make_rig(folder, size=SIZE, states=False):
    """The session's rig; with states=True another one, state_subject.perfuse, that also has two states
    (gain maps exercise about 1.5, alcohol about 1.3, varying over the texture)."""
    rng = np.random.default_rng(5)
    for name, scale in [("neutral", 0.03), ("melanin", 0.05), ("joy", 0.05), ("anger", 0.06), ("fear", 0.015)]:
        perfuse.Map.from_array(smooth(rng, size, scale), ["Y"]).save(folder / f"{name}.exr")
    rig = folder / ("state_subject.perfuse" if states else "subject.perfuse")
    command = [CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
               "--expression", f"joy={folder / 'joy.exr'}", "--expression", f"anger={folder / 'anger.exr'}",
               "--expression", f"fear={folder / 'fear.exr'}", "--angle", "joy=0", "--angle", "fear=120",
               "--angle", "anger=240", "--radius", "3", "--out", rig]
    if states:
        for name, level in (("exercise", 1.5), ("alcohol", 1.3)):
            perfuse.Map.from_array(smooth(rng, size, level), ["gain"]).save(folder / f"{name}_gain.exr")
            command += ["--state", f"{name}={folder / f'{name}_gain.exr'}"]
    subprocess.run(command, check=True, capture_output=True)
    return rig


def blender_kind():
    """'program' or 'module', with a clear failure when ctest set neither (or the venv is missing)."""
    if BPY_PYTHON:
        assert Path(BPY_PYTHON).is_file(), (
            f"PERFUSE_BPY_PYTHON={BPY_PYTHON}: no such file: the venv with this Blender's bpy module is missing; "
            f"make it with: bash scripts/install_blender_wheels.sh")
        return "module"
    assert BLENDER and shutil.which(BLENDER), f"PERFUSE_BLENDER={BLENDER!r} is not a program: set PERFUSE_BLENDER " \
                                              f"or PERFUSE_BPY_PYTHON (ctest does)"
    return "program"


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A scratch folder, the rig, the temporary user folders the add-on is installed into (by the check
    install), and which Blender answered."""
    root = tmp_path_factory.mktemp("blender")
    user = root / "user"
    for name in ("scripts", "config", "extensions", "cache"):
        (user / name).mkdir(parents=True)
    result = {"root": root, "rig": make_rig(root), "user": user, "kind": blender_kind()}
    result["install"] = blender(result, "install", {})  # every later session enables it
    result["addon"] = re.search(r"^PASS install: (\S+)", result["install"], re.M).group(1)
    result["version"] = re.search(r"^Blender (\d+\.\d+\.\d+)", result["install"], re.M).group(1)
    return result


def environment(session):
    """The Blender session's environment: every user folder in the session's temporary tree (Blender 3.4
    reads BLENDER_USER_SCRIPTS / _CONFIG; 4.2+ and the bpy module also BLENDER_USER_RESOURCES /
    _EXTENSIONS; XDG_CACHE_HOME holds EEVEE's and Mesa's shader caches). No $PYTHONPATH and no
    $PERFUSE_LIBRARY: the add-on runs on what its zip bundles (the binding and the host runtime), as a
    user's does; the harness's own perfuse (the rig, the expectations) uses the build's library."""
    user = session["user"]
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user), BLENDER_USER_SCRIPTS=str(user / "scripts"),
               BLENDER_USER_CONFIG=str(user / "config"), BLENDER_USER_EXTENSIONS=str(user / "extensions"),
               XDG_CACHE_HOME=str(user / "cache"), PYTHONDONTWRITEBYTECODE="1",
               PYTHONWARNINGS="default::DeprecationWarning")  # the bpy module's Python reads it; see blender()
    env.pop("PYTHONPATH", None)
    env.pop("PERFUSE_LIBRARY", None)
    return env


def blender_command(session, script, script_args, *, open_file=None, wrapper=(), background=True):
    if session["kind"] == "module":  # no program, no window: the launcher does what the options below do
        return [BPY_PYTHON, str(HERE / "bpy_launcher.py"), *(["--open", str(open_file)] if open_file else []),
                str(script), "--", *script_args]
    return [*wrapper, BLENDER, *(["-b"] if background else []), "--factory-startup", "--python-exit-code", "1",
            *([str(open_file)] if open_file else []), "-P", str(script), "--", *script_args]


def blender(session, check, args, *, timeout=240, wrapper=(), background=True, open_file=None):
    """Runs one check in a fresh Blender session; returns its output. It must exit 0 and print `PASS check`."""
    scratch = session["root"] / check
    scratch.mkdir(exist_ok=True)
    args = {"rig": str(session["rig"]), "zip": ZIP, "extension_zip": EXTENSION_ZIP, "scratch": str(scratch),
            "size": SIZE, **args}
    args_file = scratch / "args.json"
    args_file.write_text(json.dumps(args))
    command = blender_command(session, HERE / "addon_checks.py", [check, str(args_file)], open_file=open_file,
                              wrapper=wrapper, background=background)
    result = subprocess.run(command, env=environment(session), capture_output=True, text=True,
                            timeout=timeout)
    out = result.stdout + result.stderr
    (scratch / "output.log").write_text(out)
    assert result.returncode == 0 and f"PASS {check}" in out, \
        f"{check} failed (rc {result.returncode}) in {' '.join(command)}:\n{out[-6000:]}"
    # A Blender API the add-on uses that this Blender deprecates (Python warns once per place; the
    # Blender program ignores PYTHONWARNINGS, so this is the bpy module's check).
    deprecated = [line for line in out.splitlines() if "DeprecationWarning" in line and str(session["user"]) in line]
    assert not deprecated, f"{check}: the add-on uses deprecated Blender API:\n" + "\n".join(deprecated)
    print(next(line for line in out.splitlines() if line.startswith(f"PASS {check}")))
    return out


def test_install(session):
    """The Blender that answered is the one ctest named; the add-on installed and its bundled core loaded."""
    assert "PASS install" in session["install"]
    print(f"Blender {session['version']} ({session['kind']}), add-on module {session['addon']}")
    if EXPECTED_VERSION:
        assert session["version"].startswith(EXPECTED_VERSION), \
            f"Blender {session['version']} answered; this test is for {EXPECTED_VERSION}"


def test_render_follows_shape_keys_and_keys(session):
    blender(session, "render", {})


def test_state_inputs_driven_by_custom_properties(session):
    folder = session["root"] / "state_rig"
    folder.mkdir(exist_ok=True)
    blender(session, "states", {"state_rig": str(make_rig(folder, states=True))})


def test_wheel_drivers(session):
    blender(session, "wheel", {})


def test_geometric_mode_in_final_renders(session):
    blender(session, "geometric_plane", {})
    # A farm's render of the saved file (at frame 1) at frame 3, the add-on enabled on the command line;
    # frame_change_post must update the attribute before the renderer reads it.
    scratch = session["root"] / "geometric_plane"
    if session["kind"] == "program":
        command = [BLENDER, "-b", "--factory-startup", "--addons", session["addon"], str(scratch / "geometric.blend"),
                   "-F", "OPEN_EXR", "-f", "3"]
    else:
        # The bpy module has no `blender -f`: a fresh process opens the saved file, enables the add-on and
        # renders frames 3..3 as an animation (addon_checks.py check_farm says what differs).
        (scratch / "farm.json").write_text(json.dumps({"addon": session["addon"], "frame": 3}))
        command = blender_command(session, HERE / "addon_checks.py", ["farm", str(scratch / "farm.json")],
                                  open_file=scratch / "geometric.blend")
    result = subprocess.run(command, env=environment(session), capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    frame = perfuse.load(scratch / "farm_0003.exr", ["R"]).array[0]
    np.testing.assert_allclose(frame, 1.0, atol=1e-5)  # 2(s - 1) for s = 1.5


def test_geometric_mode_on_the_ict_face(session):
    if not (FACE / "neutral.obj").is_file():
        pytest.skip(f"ICT face not found at {FACE} (../shared/data/faces/ict-facekit)")
    blender(session, "geometric_face", {"face": str(FACE), "shape": "jawOpen"})


def read_obj(path):
    """Vertex positions (#V by 3) and triangles (#F by 3, zero-based) of an OBJ of triangles."""
    positions, triangles = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("v "):
            positions.append([float(v) for v in line.split()[1:4]])
        elif line.startswith("f "):
            face = [int(item.split("/")[0]) - 1 for item in line.split()[1:]]
            assert len(face) == 3, f"{path}: a face of {len(face)} corners; the check exports triangles"
            triangles.append(face)
    return np.array(positions), np.array(triangles)


def interpolate_at(points, positions, triangles, values):
    """Per-vertex `values` interpolated linearly over the triangles (in x, y) at `points` (#P by 2); NaN
    where no triangle holds the point (or it lies within 1e-4 of the mesh's outline)."""
    result = np.full(len(points), np.nan)
    a, b, c = (positions[triangles[:, k], :2] for k in range(3))
    for i, p in enumerate(points):
        v0, v1, v2 = b - a, c - a, p - a
        det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
        s = (v2[:, 0] * v1[:, 1] - v2[:, 1] * v1[:, 0]) / det
        t = (v0[:, 0] * v2[:, 1] - v0[:, 1] * v2[:, 0]) / det
        inside = np.flatnonzero((s >= -1e-9) & (t >= -1e-9) & (s + t <= 1 + 1e-9))
        if len(inside) == 0:
            continue
        k = inside[0]
        if min(s[k], t[k], 1 - s[k] - t[k]) < 1e-4 and len(inside) == 1:
            continue  # on the outline: Cycles may or may not hit the mesh there
        tri = triangles[k]
        result[i] = (1 - s[k] - t[k]) * values[tri[0]] + s[k] * values[tri[1]] + t[k] * values[tri[2]]
    return result


def test_geometric_mode_with_an_armature_in_animation_renders(session):
    """Geometric mode in an animation render (bpy.ops.render.render(animation=True), frames 1..3): a
    triangulated grid deformed by an ARMATURE modifier and one by shape keys, an Emission of the
    perfuse_divergence attribute, written as EXR. Each frame's render equals, pixel by pixel, the per-vertex
    divergence of that frame's evaluated mesh (exported as OBJ by Blender's exporter) computed by the CLI
    (`perfuse geo divergence`) and interpolated over the triangles at the pixel centres."""
    out = blender(session, "geometric_armature", {"resolution": [96, 44]})
    scratch = session["root"] / "geometric_armature"
    layout = json.loads((scratch / "layout.json").read_text())
    (width, height), scale, centre = layout["resolution"], layout["ortho_scale"], layout["camera_xy"]
    pixel = scale / width  # the orthographic width spans the wider side; pixels are square
    xs, ys = np.meshgrid(centre[0] + (np.arange(width) + 0.5 - width / 2) * pixel,
                         centre[1] - (np.arange(height) + 0.5 - height / 2) * pixel)  # row 0 at the top
    points = np.stack([xs.ravel(), ys.ravel()], axis=1)
    per_frame = {}
    for frame in layout["frames"]:
        expected = np.full(len(points), np.nan)
        for name in layout["objects"]:
            rest = scratch / f"{name}_rest.obj"
            mesh = scratch / f"{name}_{frame:04d}.obj"
            csv = scratch / f"{name}_{frame:04d}.csv"
            subprocess.run([CLI, "-q", "geo", "divergence", "--rest", rest, "--mesh", mesh, "--per", "vertex",
                            "--out", csv], check=True, capture_output=True)
            values = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=-1, ndmin=1)
            positions, triangles = read_obj(mesh)
            assert len(values) == len(positions), f"{csv}: {len(values)} values for {len(positions)} vertices"
            here = interpolate_at(points, positions, triangles, values)
            expected = np.where(np.isnan(here), expected, here)
            per_frame[(name, frame)] = values
        got = perfuse.load(scratch / f"render_{frame:04d}.exr", ["R"]).array[0].ravel()
        covered = ~np.isnan(expected)
        assert covered.sum() > 0.25 * len(points), f"frame {frame}: only {covered.sum()} pixels on the meshes"
        difference = np.abs(got[covered] - expected[covered])
        assert difference.max() < 1e-4, (
            f"frame {frame}: the rendered perfuse_divergence differs from the CLI's divergence of the evaluated "
            f"mesh by up to {difference.max():.3g} ({np.count_nonzero(difference > 1e-4)} of {covered.sum()} pixels)")
        print(f"frame {frame}: {covered.sum()} pixels, render vs CLI max |diff| {difference.max():.2e}, divergence "
              f"{expected[covered].min():.3f}..{expected[covered].max():.3f}")
    for name in layout["objects"]:  # the three frames' divergence really differs (else the test shows nothing)
        frames = layout["frames"]
        for f, g in zip(frames, frames[1:]):
            change = np.abs(per_frame[(name, f)] - per_frame[(name, g)]).max()
            assert change > 0.05, f"{name}: frames {f} and {g} have the same divergence (max change {change})"
    assert "PASS geometric_armature" in out


def test_geometric_mode_speed_on_100k_vertices(session):
    """Geometric mode on a 100k-vertex grid (armature-deformed): the attribute equals the core's
    divergence of the evaluated positions; the per-frame cost is printed (measured, not asserted)."""
    blender(session, "geometric_speed", {"grid": 316}, timeout=400)


def test_bake_and_skip_existing(session):
    blender(session, "bake", {})


def test_bad_input_is_reported_and_nothing_is_left(session):
    root = session["root"]
    missing = root / "missing.perfuse"
    shutil.copytree(session["rig"], missing)
    (missing / "expression_joy.exr").unlink()
    schema = root / "schema.perfuse"
    shutil.copytree(session["rig"], schema)
    doc = json.loads((schema / "rig.json").read_text())
    doc["schema_version"] = 99
    (schema / "rig.json").write_text(json.dumps(doc))
    blender(session, "bad_input", {"rig_missing": str(missing), "missing_file": "expression_joy.exr",
                                   "rig_schema": str(schema)})


def test_capture_import(session):
    root = session["root"] / "capture_maps"
    root.mkdir()
    rng = np.random.default_rng(1)
    for quantity in ("melanin", "haemoglobin"):
        perfuse.Map.from_array(smooth(rng, 24, 0.04), [quantity]).save(root / f"{quantity}.exr")
    perfuse.Map.from_array(np.zeros((3, 24, 24), np.float32), ["R", "G", "B"]).save(root / "rgb.exr")
    (root / "calibration.json").write_text(json.dumps({"camera": "simulated", "light": "D65"}))
    blender(session, "capture", {"melanin": str(root / "melanin.exr"), "haemoglobin": str(root / "haemoglobin.exr"),
                                 "rgb": str(root / "rgb.exr")})


def test_albedo_lut_and_attribute_nodes(session):
    """A graph in the lead's new form with the ops today's rigs lack: albedo = LUT(u = 10 m, v = 10 h),
    geometric = log(h + 1) + 0.01 · min(divergence, 1)."""
    from perfuse import host

    root = session["root"]
    rig = root / "lut.perfuse"
    shutil.copytree(session["rig"], rig)
    lut = np.random.default_rng(3).random((3, 12, 16)).astype(np.float32)
    perfuse.Map.from_array(lut, ["R", "G", "B"]).save(rig / "lut.exr")
    graph = host.host_graph(perfuse.Rig.load(rig))
    ops = graph["ops"]

    def emit(op):
        ops.append(op)
        return len(ops) - 1

    h, m = graph["outputs"]["haemoglobin"], graph["outputs"]["melanin"]
    ten, one = emit({"op": "constant", "value": 10.0}), emit({"op": "constant", "value": 1.0})
    u = emit({"op": "multiply", "a": m, "b": ten})
    v = emit({"op": "multiply", "a": h, "b": ten})
    graph["outputs"]["albedo"] = emit({"op": "texture_fetch_2d", "texture": "albedo_lut", "file": "lut.exr",
                                       "channels": ["R", "G", "B"], "a": u, "b": v})
    div = emit({"op": "minimum", "a": emit({"op": "attribute_input", "attribute": "perfuse_divergence"}), "b": one})
    log = emit({"op": "log", "a": emit({"op": "add", "a": h, "b": one})})
    scaled = emit({"op": "multiply", "a": div, "b": emit({"op": "constant", "value": 0.01})})
    graph["outputs"]["geometric_haemoglobin"] = emit({"op": "add", "a": log, "b": scaled})
    (root / "graph.json").write_text(json.dumps(graph))
    blender(session, "graph_kinds", {"rig_lut": str(rig), "graph": str(root / "graph.json")})


def display_wrapper(session, what):
    """xvfb-run -a for the Blender program (its EEVEE and its windows need an X display); nothing for the
    bpy module, which has no window and draws EEVEE through EGL (Mesa's software renderer here)."""
    if session["kind"] == "module":
        return ()
    xvfb = shutil.which("xvfb-run")
    assert xvfb, f"{what} needs a display: xvfb-run not found (Debian package xvfb; scripts/install_deps.sh)"
    return (xvfb, "-a")


def test_eevee_render(session):
    blender(session, "eevee", {}, wrapper=display_wrapper(session, "EEVEE"), timeout=500)


def test_albedo_and_geometric_outputs_of_a_rig_with_a_lut_and_beta(session):
    root = session["root"] / "albedo_rig"
    root.mkdir()
    beta = smooth(np.random.default_rng(9), SIZE, 0.02)
    perfuse.Map.from_array(beta[None], ["beta"]).save(root / "beta.exr")
    subprocess.run([CLI, "-q", "albedo", "--melanin", session["root"] / "melanin.exr", "--haemoglobin",
                    session["root"] / "neutral.exr", "--out", root / "albedo.exr", "--lut-out", root / "lut.exr",
                    "--grid", "32"], check=True, capture_output=True)
    rig = root / "albedo.perfuse"
    subprocess.run([CLI, "rig", "build", "--neutral", session["root"] / "neutral.exr", "--melanin",
                    session["root"] / "melanin.exr", "--expression", f"joy={session['root'] / 'joy.exr'}",
                    "--expression", f"anger={session['root'] / 'anger.exr'}", "--radius", "3",
                    "--albedo-lut", root / "lut.exr", "--beta", root / "beta.exr", "--out", rig],
                   check=True, capture_output=True)
    blender(session, "albedo_rig", {"rig_albedo": str(rig)})


def test_undo_restores_what_the_import_built(session):
    out = blender(session, "undo", {}, wrapper=display_wrapper(session, "undo"), background=False)
    assert "Traceback" not in out, out[-4000:]  # the panel drew without errors


def test_uninstall_leaves_nothing_registered(session):
    """Last (it removes the installed add-on): disable and remove it; no Perfuse operator, panel, menu
    entry, handler or property remains."""
    blender(session, "uninstall", {})
