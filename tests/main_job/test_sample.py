"""The bundled sample (samples/): the ICT face's compact form against its published shape and the OBJ files
it came from, its bad-input messages, the subject's maps against the facial anatomy and the measured skin
ranges, and the divergence the sample bakes against the core's `geo divergence`."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "samples"))
import ict_face  # noqa: E402
import subject  # noqa: E402

SHARED_FACE = ROOT.parent / "shared" / "data" / "faces" / "ict-facekit"
# The ICT FaceKit's 41 ARKit-named targets (its README; the eye targets are left out).
ARKIT_TARGETS = sorted(
    [f"{name}_{side}" for name in ("browDown", "browInnerUp", "browOuterUp", "cheekPuff", "cheekRaiser",
                                   "cheekSquint", "mouthDimple", "mouthFrown", "mouthLowerDown", "mouthPress",
                                   "mouthSmile", "mouthStretch", "mouthUpperUp", "noseSneer") for side in "LR"]
    + ["jawForward", "jawLeft", "jawOpen", "jawRight", "mouthClose", "mouthFunnel", "mouthLeft", "mouthPucker",
       "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper"])


@pytest.fixture(scope="module")
def face():
    return ict_face.load_face()


def read_obj(path):
    """An independent OBJ reader: (positions, uvs, polygon vertex indices, polygon uv indices)."""
    v, vt, f, ft = [], [], [], []
    for line in open(path):
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("vt "):
            vt.append([float(x) for x in line.split()[1:3]])
        elif line.startswith("f "):
            corners = [c.split("/") for c in line.split()[1:]]
            f.append([int(c[0]) - 1 for c in corners])
            ft.append([int(c[1]) - 1 for c in corners])
    return np.array(v), np.array(vt), np.array(f), np.array(ft)


def test_the_face_has_the_facekits_shape(face):
    assert face.neutral.shape == (11248, 3)
    assert face.polygon_vertices.shape == (11144, 4) and face.uvs.shape == (11657, 2)
    assert sorted(face.target_names) == ARKIT_TARGETS and len(face.target_names) == 41
    assert face.identity_names == ["identity000", "identity001"]
    assert face.polygon_vertices.max() == 11247 and face.polygon_uvs.max() == 11656
    # Centimetres, looking down +z: a head about 25 cm wide and 34 cm tall, the nose tip in front.
    extent = face.neutral.max(axis=0) - face.neutral.min(axis=0)
    assert 20 < extent[0] < 30 and 30 < extent[1] < 38
    assert abs(face.neutral[np.argmax(face.neutral[:, 2]), 0]) < 0.1
    # One UV set, two tiles: no polygon spans both; the sample's layout halves u into the unit square.
    u = face.uvs[face.polygon_uvs][..., 0]
    assert ((u.max(axis=1) <= 1) | (u.min(axis=1) >= 1)).all()
    assert 0 <= face.uvs.min() and face.uvs[:, 0].max() <= 2 and face.uvs[:, 1].max() <= 1
    s = face.sample_uvs
    assert 0 <= s.min() and s.max() <= 1 and np.allclose(s[:, 0] * 2, face.uvs[:, 0])
    # The _L targets move the subject's left (+x), the _R ones its right.
    for name in ("mouthSmile", "browDown", "noseSneer"):
        left = np.linalg.norm(face.target_deltas[face.target_names.index(name + "_L")], axis=1)
        assert face.neutral[np.argmax(left), 0] > 0, name


@pytest.mark.skipif(not SHARED_FACE.is_dir(), reason=f"no {SHARED_FACE} (the face's source) beside the project")
def test_the_compact_form_is_exact_to_the_obj_files(face):
    v, vt, f, ft = read_obj(SHARED_FACE / "neutral.obj")
    assert np.abs(face.neutral - v).max() < 1e-9 and np.abs(face.uvs - vt).max() < 1e-12
    assert (face.polygon_vertices == f).all() and (face.polygon_uvs == ft).all()
    for name in ("jawOpen", "mouthSmile_L", "noseSneer_R"):
        assert np.abs(face.target(name) - read_obj(SHARED_FACE / f"{name}.obj")[0]).max() < 1e-9, name
    identity = face.neutral + face.identity_deltas[1]
    assert np.abs(identity - read_obj(SHARED_FACE / "identity001.obj")[0]).max() < 1e-9


def damaged_copy(tmp_path, how):
    folder = tmp_path / "face"
    shutil.copytree(ict_face.FACE_DIR, folder)
    data = folder / "ict_facekit.npz"
    if how == "missing":
        data.unlink()
    elif how == "flipped byte":
        raw = bytearray(data.read_bytes())
        raw[len(raw) // 2] ^= 0xFF
        data.write_bytes(bytes(raw))
    elif how == "truncated":
        data.write_bytes(data.read_bytes()[:1000])
    elif how == "no manifest":
        (folder / "ict_facekit.json").unlink()
    return folder


@pytest.mark.parametrize("how, names, says", [
    ("missing", "ict_facekit.npz", "missing"),
    ("flipped byte", "ict_facekit.npz", "sha256"),
    ("truncated", "ict_facekit.npz", "bytes"),
    ("no manifest", "ict_facekit.json", "missing"),
])
def test_a_missing_or_damaged_face_is_named_with_its_fix(tmp_path, how, names, says):
    folder = damaged_copy(tmp_path, how)
    with pytest.raises(ict_face.FaceDataError) as error:
        ict_face.load_face(folder)
    message = str(error.value)
    assert names in message and says in message and "git checkout samples/" in message, message


def test_make_sample_refuses_a_damaged_face_and_writes_nothing(tmp_path):
    folder = damaged_copy(tmp_path, "flipped byte")
    out = tmp_path / "sample"
    result = subprocess.run([sys.executable, ROOT / "samples" / "make_sample.py", out, "--face", folder],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert "ict_facekit.npz" in result.stderr and "git checkout samples/" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["face"]


@pytest.fixture(scope="module")
def maps(face):
    raster = subject.rasterize(face, 256)
    melanin, haemoglobin, beta, covered = subject.subject_maps(face, raster)
    points = raster.interpolate(face.neutral)
    return {"melanin": melanin, "haemoglobin": haemoglobin, "beta": beta, "covered": covered, "points": points}


def near(points, covered, centre, radius_cm):
    return covered & (np.linalg.norm(np.nan_to_num(points) - np.array(centre), axis=-1) < radius_cm)


def test_the_maps_follow_the_anatomy_and_the_measured_ranges(maps):
    h, m, covered, p = maps["haemoglobin"], maps["melanin"], maps["covered"], maps["points"]
    face_front = covered & (np.nan_to_num(p)[..., 2] > 6)
    median = np.median(h[face_front])
    # Landmarks of the neutral face (cm), independent of the bumps that paint the maps: the cheek below
    # the eye, the nose tip, the middle of the lower lip, the ear's helix, the forehead, the chin.
    regions = {"cheek": (4.4, 0.0, 9.6), "nose": (0.0, 0.1, 13.0), "lip": (0.0, -4.0, 11.5),
               "ear": (8.2, 1.5, 0.0), "forehead": (0.0, 8.5, 10.0), "chin": (0.0, -7.3, 10.8)}
    mean = {name: h[near(p, covered, centre, 1.2)].mean() for name, centre in regions.items()}
    for name in ("cheek", "nose", "lip", "ear"):
        assert mean[name] > 1.3 * median, (name, mean[name], median)
    for name in ("forehead", "chin"):
        assert mean[name] < median, (name, mean[name], median)
    assert mean["lip"] > mean["cheek"] and mean["lip"] > 2.5 * median
    # Inside the ranges `perfuse skin fit` reports for the 50 NIST subjects (docs/skin_fit.md).
    assert 0.045 <= m[covered].min() and m[covered].max() <= 0.219
    assert 0.0054 <= h[covered].min() and h[covered].max() <= 0.0453
    # The lips carry less melanin than the skin round them, the eyelids more.
    assert m[near(p, covered, regions["lip"], 0.8)].mean() < 0.85 * np.median(m[face_front])
    assert m[near(p, covered, (3.2, 3.4, 9.3), 1.0)].mean() > np.median(m[face_front])


def test_the_states_rise_by_region_as_their_presets_say(face, maps):
    """Exercise and alcohol (samples/subject.py STATES, docs/rig.md "States"): gain maps >= 1, finite, filled
    outside the charts, that differ by region — at the same landmarks as above, read at the texels: after
    exercise the cheeks and forehead rise most, the nose and chin least; after alcohol the nose and cheeks
    rise most, the forehead and chin least — not one scalar across the face."""
    gains = subject.state_gains(face, subject.rasterize(face, 256))
    covered, p = maps["covered"], maps["points"]
    assert sorted(gains) == ["alcohol", "exercise"]
    regions = {"cheek": (4.4, 0.0, 9.6), "nose": (0.0, 0.1, 13.0), "forehead": (0.0, 8.5, 10.0),
               "chin": (0.0, -7.3, 10.8), "ear": (8.2, 1.5, 0.0)}
    rise = {}
    for name, gain in gains.items():
        assert gain.shape == covered.shape and np.isfinite(gain).all() and gain.min() >= 1.0
        base = subject.STATES[name][0]
        assert gain[covered].min() == pytest.approx(1 + base, abs=0.02)  # the base rise where no region reaches
        # The regional part of the rise (above the base).
        rise[name] = {r: gain[near(p, covered, centre, 1.2)].mean() - 1 - base for r, centre in regions.items()}
    e, a = rise["exercise"], rise["alcohol"]
    assert min(e["cheek"], e["forehead"]) > 2 * max(e["nose"], e["chin"]), e
    assert min(a["nose"], a["cheek"]) > 2 * max(a["forehead"], a["chin"]), a
    assert a["nose"] > 2 * e["nose"] and e["forehead"] > 2 * a["forehead"]  # the two states differ in shape


def test_melanin_varies_finely_without_tiling(maps):
    m, covered = maps["melanin"], maps["covered"]
    tile = m[32:224, 16:112]  # inside the face tile
    detail = tile - 0.25 * (np.roll(tile, 1, 0) + np.roll(tile, -1, 0) + np.roll(tile, 1, 1) + np.roll(tile, -1, 1))
    assert detail[2:-2, 2:-2].std() > 2e-4  # texel-scale variation
    # No repetition: the autocorrelation of the detail has no second peak anywhere near its centre's.
    d = detail[2:-2, 2:-2] - detail[2:-2, 2:-2].mean()
    spectrum = np.fft.fft2(d)
    correlation = np.real(np.fft.ifft2(spectrum * np.conj(spectrum)))
    correlation /= correlation[0, 0]
    correlation[:3, :3] = correlation[-3:, :3] = correlation[:3, -3:] = correlation[-3:, -3:] = 0
    assert correlation.max() < 0.3


def test_beta_fills_where_the_skin_bunches_and_drains_where_it_compresses(maps):
    b, h, covered, p = maps["beta"], maps["haemoglobin"], maps["covered"], maps["points"]
    cheek = near(p, covered, (4.0, -1.2, 9.3), 0.8)
    forehead = near(p, covered, (0.0, 8.5, 10.0), 1.5)
    assert (b[cheek] < 0).mean() > 0.95  # bunched cheeks fill (β < 0 with negative divergence)
    assert (b[forehead] > 0).mean() > 0.95
    relative = b[forehead] / h[forehead]
    assert np.allclose(np.median(relative), subject.BETA_STRETCH, rtol=0.15)


def test_the_emotions_are_arkit_combinations_and_the_readme_lists_them(face):
    assert sorted(subject.EMOTIONS) == sorted(subject.WHEEL_DEGREES) == \
        sorted(["joy", "surprise", "fear", "sadness", "disgust", "anger"])
    readme = (ROOT / "samples" / "README.md").read_text()
    for emotion, recipe in subject.EMOTIONS.items():
        assert set(recipe) <= set(face.target_names), emotion
        row = next(line for line in readme.splitlines() if line.startswith(f"| {emotion} |"))
        for target, weight in recipe.items():
            assert f"{target} {weight:g}" in row, (emotion, target, row)
    # A combination is the sum of its targets' deltas (Blender's relative shape keys).
    joy = face.pose(subject.EMOTIONS["joy"])
    expected = face.neutral + sum(w * face.target_deltas[face.target_names.index(t)]
                                  for t, w in subject.EMOTIONS["joy"].items())
    assert np.abs(joy - expected).max() < 1e-12


def test_the_wheel_mirror_is_barycentric():
    spokes = sorted(subject.WHEEL_DEGREES.items(), key=lambda kv: kv[1])
    assert subject.wheel_weights(spokes, 1.0, 0.0)["joy"] == pytest.approx(1.0)
    # Halfway along the chord between joy (0°) and fear (60°): one half each.
    w = subject.wheel_weights(spokes, 0.75, np.sqrt(3) / 4)
    assert w["joy"] == pytest.approx(0.5) and w["fear"] == pytest.approx(0.5)
    w = subject.wheel_weights(spokes, 0.25, 0.0)  # a quarter of the way to joy: the neutral keeps 0.75
    assert w["joy"] == pytest.approx(0.25) and sum(w.values()) == pytest.approx(0.25)


@pytest.mark.skipif("PERFUSE_CLI" not in os.environ, reason="needs the built CLI and library (PERFUSE_CLI)")
def test_the_sample_divergence_is_the_cores_geo_divergence(face, tmp_path):
    import perfuse
    import make_sample
    raster = subject.rasterize(face, 256)
    pose = face.target("jawOpen")
    ours = make_sample.divergence_maps(perfuse, face, raster, {"jawOpen": pose})["jawOpen"]
    (tmp_path / "rest.obj").write_text(face.obj_text(face.neutral, "rest"))
    (tmp_path / "jaw.obj").write_text(face.obj_text(pose, "jawOpen"))
    subprocess.run([os.environ["PERFUSE_CLI"], "-q", "geo", "divergence", "--rest", tmp_path / "rest.obj",
                    "--mesh", tmp_path / "jaw.obj", "--out", tmp_path / "div.exr", "--size", "256"], check=True)
    core = perfuse.load(tmp_path / "div.exr").array[0]
    both = raster.covered & np.isfinite(core) & np.isfinite(ours)
    assert both.sum() > 0.95 * raster.covered.sum()
    # The OBJ's 5 decimals (1e-5 cm) are the only difference: far below the divergences that matter.
    assert np.abs(core - ours)[both].max() < 2e-3
    assert np.abs(ours[both]).max() > 0.5
