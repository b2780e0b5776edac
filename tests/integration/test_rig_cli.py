"""perfuse rig build / info / validate / eval end to end, on EXR maps made by another tool (oiiotool).

The maps share one noise pattern (same oiiotool seed), so every expression is an affine image of the
neutral, a + b·noise. For such maps the rig is exact at any downsampling factor (Eq 4.15 is linear and
the local scale is constant), which gives independent expectations computed by oiiotool alone:
full weight on an expression gives that expression's map, and a 50/50 blend gives the 50/50 average.

Environment (set by ctest): PERFUSE_CLI (the built command), PERFUSE_OIIOTOOL (Debian's oiiotool).
"""
import json
import os
import re
import subprocess
from pathlib import Path

import pytest

from cli_helpers import CLI, OIIOTOOL, oiiotool, perfuse  # noqa: F401
SIZE = "96x64"



def max_abs_difference(a, b):
    """The largest |a − b| over the pixels, by oiiotool (scaled by 1e6 first: --stats prints 6 decimals)."""
    difference = Path(a).with_name(Path(a).stem + ".diff.exr")
    oiiotool(a, b, "--absdiff", "--mulc", "1e6", "-d", "float", "-o", difference)
    match = re.search(r"Stats Max:\s*([-0-9.e+]+)", oiiotool("--stats", difference))
    difference.unlink()
    return float(match.group(1)) * 1e-6


def noise_map(path, mean, stddev, seed=7, size=SIZE):
    oiiotool("--pattern", f"noise:type=gaussian:mean={mean}:stddev={stddev}:seed={seed}", size, "1",
             "-d", "float", "-o", path)
    return path


@pytest.fixture
def maps(tmp_path):
    return {
        "neutral": noise_map(tmp_path / "H.exr", 0.05, 0.005),
        "melanin": noise_map(tmp_path / "M.exr", 0.12, 0.01, seed=3),
        "joy": noise_map(tmp_path / "Hj.exr", 0.04, 0.003),
        "anger": noise_map(tmp_path / "Ha.exr", 0.08, 0.009),
        "exercise": noise_map(tmp_path / "He.exr", 0.07, 0.006),
    }


def build(tmp_path, maps, *extra, name="face.perfuse"):
    rig = tmp_path / name
    perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
            "--expression", f"joy={maps['joy']}", "--expression", f"anger={maps['anger']}",
            "--expression", f"exercise={maps['exercise']}", "--radius", 6, "--out", rig, *extra, check_rc=0)
    return rig


def test_build_then_eval_reproduces_expressions(tmp_path, maps):
    rig = build(tmp_path, maps, "--angle", "exercise=150")  # a third spoke: the wheel needs gaps under 180°
    info = json.loads(perfuse("rig", "info", "--json", rig, check_rc=0).stdout)
    assert info["schema"] == "perfuse.rig" and info["schema_version"] == 1
    assert info["uv_resolution"] == [96, 64] and info["downsample_factor"] == 4
    by_name = {e["name"]: e for e in info["expressions"]}
    assert by_name["anger"]["gain"] == pytest.approx(1.27) and by_name["exercise"]["wheel_angle_degrees"] == 150
    assert "valid" in perfuse("rig", "validate", rig, check_rc=0).stdout

    # The neutral alone, then full joy: the input maps themselves.
    perfuse("rig", "eval", rig, "--weights", "joy=0", "--out", tmp_path / "n.exr", check_rc=0)
    assert max_abs_difference(tmp_path / "n.exr", maps["neutral"]) < 1e-7
    perfuse("rig", "eval", rig, "--weights", "joy=1", "--out", tmp_path / "j.exr", check_rc=0)
    assert max_abs_difference(tmp_path / "j.exr", maps["joy"]) < 1e-6
    # 50/50 joy and anger with anger's gain set to 1: oiiotool's average of the two maps.
    perfuse("rig", "eval", rig, "--weights", "joy=0.5,anger=0.5", "--gain", "anger=1", "--out",
            tmp_path / "mix.exr", check_rc=0)
    oiiotool(maps["joy"], "--mulc", "0.5", maps["anger"], "--mulc", "0.5", "--add", "-o", tmp_path / "avg.exr")
    assert max_abs_difference(tmp_path / "mix.exr", tmp_path / "avg.exr") < 1e-6
    # Anger's default gain 1.27 multiplies its whole contribution.
    perfuse("rig", "eval", rig, "--weights", "anger=1", "--out", tmp_path / "a.exr", check_rc=0)
    oiiotool(maps["anger"], "--mulc", "1.27", "-o", tmp_path / "a127.exr")
    assert max_abs_difference(tmp_path / "a.exr", tmp_path / "a127.exr") < 1e-6
    # The wheel: on joy's spoke (0°) at the rim, joy alone.
    perfuse("rig", "eval", rig, "--wheel", "1,0", "--out", tmp_path / "w.exr", check_rc=0)
    assert max_abs_difference(tmp_path / "w.exr", maps["joy"]) < 1e-6


def test_sequence_frames_equal_single_frame_evaluations(tmp_path, maps):
    rig = build(tmp_path, maps)
    assert json.loads((rig / "rig.json").read_text())["expressions"][2]["wheel_angle_degrees"] is None  # a state
    curve = tmp_path / "curve.csv"
    curve.write_text("frame,joy,anger\n1,0,0\n3,0.8,0.2\n")
    perfuse("-q", "rig", "eval", rig, "--curve", curve, "--frames", "1-3", "--out", tmp_path / "H.%04d.exr",
            check_rc=0)
    for frame, weights in [(1, "joy=0,anger=0"), (2, "joy=0.4,anger=0.1"), (3, "joy=0.8,anger=0.2")]:
        single = tmp_path / f"single{frame}.exr"
        perfuse("rig", "eval", rig, "--weights", weights, "--out", single, check_rc=0)
        assert max_abs_difference(tmp_path / f"H.{frame:04d}.exr", single) == 0.0
    curve_json = tmp_path / "curve.json"
    curve_json.write_text(json.dumps([{"frame": 10, "joy": 1.0}, {"frame": 11, "joy": 0.5}]))
    perfuse("rig", "eval", rig, "--curve", curve_json, "--out", tmp_path / "J.%d.exr", check_rc=0)
    assert max_abs_difference(tmp_path / "J.10.exr", maps["joy"]) < 1e-6
    assert (tmp_path / "J.11.exr").exists()


def test_bad_input_is_a_clear_error_and_writes_nothing(tmp_path, maps):
    small = noise_map(tmp_path / "small.exr", 0.05, 0.005, size="95x64")
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={small}", "--out", tmp_path / "bad.perfuse", check_rc=1)
    assert "small.exr" in result.stderr and "95 x 64" in result.stderr
    assert not (tmp_path / "bad.perfuse").exists()
    # A file with channels but none called haemoglobin: the wrong channel.
    oiiotool("--pattern", "constant:color=0.1,0.2,0.3", SIZE, "3", "-d", "float", "-o", tmp_path / "rgb.exr")
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={tmp_path / 'rgb.exr'}", "--out", tmp_path / "bad.perfuse", check_rc=1)
    assert "haemoglobin" in result.stderr and "rgb.exr" in result.stderr
    # Usage: a malformed --expression exits 2.
    perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"], "--expression", "joy",
            "--out", tmp_path / "bad.perfuse", check_rc=2)
    assert not (tmp_path / "bad.perfuse").exists()

    rig = build(tmp_path, maps)
    result = perfuse("rig", "eval", rig, "--weights", "contempt=1", "--out", tmp_path / "x.exr", check_rc=1)
    assert "contempt" in result.stderr
    result = perfuse("rig", "eval", rig, "--weights", "joy=-0.5", "--out", tmp_path / "x.exr", check_rc=1)
    assert "joy" in result.stderr
    # In a curve, the bad frame is named (a shot has hundreds), and nothing is written.
    curve = tmp_path / "bad_curve.csv"
    curve.write_text("frame,joy\n1,0.2\n2,-0.7\n3,0.4\n")
    result = perfuse("rig", "eval", rig, "--curve", curve, "--out", tmp_path / "c.%04d.exr", check_rc=1)
    assert "frame 2" in result.stderr and "bad_curve.csv" in result.stderr, result.stderr
    assert not list(tmp_path.glob("c.*.exr"))
    perfuse("rig", "eval", rig, "--weights", "joy=1", "--wheel", "0,0", "--out", tmp_path / "x.exr", check_rc=2)
    perfuse("rig", "eval", rig, "--wheel", "1.5,0", "--out", tmp_path / "x.exr", check_rc=1)
    assert not (tmp_path / "x.exr").exists()

    manifest = rig / "rig.json"
    good = manifest.read_text()
    manifest.write_text(good[: len(good) // 3])
    assert "not valid JSON" in perfuse("rig", "validate", rig, check_rc=1).stderr
    doc = json.loads(good)
    doc["maps"]["h0"]["file"] = "../../etc/passwd"
    manifest.write_text(json.dumps(doc))
    assert "leaves the rig folder" in perfuse("rig", "validate", rig, check_rc=1).stderr
    doc["maps"]["h0"]["file"] = "h0.exr"
    doc["maps"]["h0"]["channel"] = "Y"
    manifest.write_text(json.dumps(doc))
    assert 'no channel "Y"' in perfuse("rig", "eval", rig, "--weights", "joy=1", "--out", tmp_path / "x.exr",
                                       check_rc=1).stderr
    manifest.write_text(good)
    (rig / "expression_joy.exr").unlink()
    assert "expression_joy.exr" in perfuse("rig", "info", rig, check_rc=1).stderr
    assert not (tmp_path / "x.exr").exists()


def test_non_finite_input_is_counted_reported_and_masked(tmp_path, maps):
    nan_joy = tmp_path / "nan_joy.exr"
    oiiotool("--pattern", "constant:color=nan", "2x2", "1", maps["joy"], "--paste", "+10+10", "-d", "float",
             "-o", nan_joy)
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={nan_joy}", "--radius", 6, "--out", tmp_path / "nan.perfuse", check_rc=0)
    assert re.search(r"joy: 4 NaN or Inf values, masked", result.stderr)
    perfuse("rig", "eval", tmp_path / "nan.perfuse", "--weights", "joy=1", "--out", tmp_path / "j.exr", check_rc=0)
    stats = oiiotool("--stats", tmp_path / "j.exr")
    assert re.search(r"NanCount:\s*0\b", stats) and re.search(r"InfCount:\s*0\b", stats)


def test_existing_rig_is_not_overwritten_unless_asked(tmp_path, maps):
    rig = build(tmp_path, maps)
    before = (rig / "rig.json").read_text()
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={maps['joy']}", "--out", rig, check_rc=1)
    assert "already exists" in result.stderr and (rig / "rig.json").read_text() == before
    build(tmp_path, maps, "--overwrite", "--factor", "2")
    assert json.loads((rig / "rig.json").read_text())["downsample_factor"] == 2
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_states_build_eval_info_and_their_errors(tmp_path, maps):
    """rig build --state NAME=GAIN.exr and rig eval --state NAME=W (docs/rig.md "States"): a constant gain G
    at intensity w multiplies the map by 1 + w (G − 1) (the expectation by oiiotool)."""
    gain = tmp_path / "flush_gain.exr"
    oiiotool("--pattern", "constant:color=1.5", SIZE, "1", "--chnames", "gain", "-d", "float", "-o", gain)
    rig = build(tmp_path, maps, "--state", f"flush={gain}")
    info = perfuse("rig", "info", rig, check_rc=0).stdout
    assert re.search(r"flush\s+\(state map\)\s+gain 1\.5 … 1\.5", info), info
    doc = json.loads(perfuse("rig", "info", "--json", rig, check_rc=0).stdout)
    assert doc["states"][0]["name"] == "flush" and doc["states"][0]["gain"]["file"] == "state_flush.exr"
    assert any(op["op"] == "state_input" and op["state"] == "flush" for op in doc["graph"]["ops"])
    perfuse("rig", "eval", rig, "--weights", "joy=1", "--state", "flush=0.6", "--out", tmp_path / "s.exr", check_rc=0)
    oiiotool(maps["joy"], "--mulc", "1.3", "-o", tmp_path / "s_expected.exr")
    assert max_abs_difference(tmp_path / "s.exr", tmp_path / "s_expected.exr") < 1e-6
    # --state alone is the neutral face in that state.
    perfuse("rig", "eval", rig, "--state", "flush=0.6", "--out", tmp_path / "n.exr", check_rc=0)
    oiiotool(maps["neutral"], "--mulc", "1.3", "-o", tmp_path / "n_expected.exr")
    assert max_abs_difference(tmp_path / "n.exr", tmp_path / "n_expected.exr") < 1e-6
    perfuse("rig", "eval", rig, "--weights", "joy=1", "--state", "flush=0.6", "--output", "melanin",
            "--out", tmp_path / "m.exr", check_rc=0)  # the graph path: melanin does not change
    assert max_abs_difference(tmp_path / "m.exr", maps["melanin"]) < 1e-7
    # A misspelt state: exit 1, the nearest name; out of range: a usage error; nothing written.
    result = perfuse("rig", "eval", rig, "--weights", "joy=1", "--state", "flsh=0.5", "--out", tmp_path / "x.exr",
                     check_rc=1)
    assert 'no state "flsh"; did you mean flush?' in result.stderr, result.stderr
    result = perfuse("rig", "eval", rig, "--weights", "joy=1", "--state", "flush=1.5", "--out", tmp_path / "x.exr",
                     check_rc=2)
    assert "0 … 1" in result.stderr
    # A state named like an expression, or a haemoglobin map given as the gain: clear errors, no rig.
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={maps['joy']}", "--state", f"joy={gain}", "--out", tmp_path / "bad.perfuse",
                     check_rc=1)
    assert "already has" in result.stderr
    oiiotool(maps["joy"], "--chnames", "haemoglobin", "-o", tmp_path / "h_named.exr")
    result = perfuse("rig", "build", "--neutral", maps["neutral"], "--melanin", maps["melanin"],
                     "--expression", f"joy={maps['joy']}", "--state", f"flush={tmp_path / 'h_named.exr'}",
                     "--out", tmp_path / "bad.perfuse", check_rc=1)
    assert "h_named.exr" in result.stderr and "gain map" in result.stderr, result.stderr
    assert not (tmp_path / "bad.perfuse").exists() and not (tmp_path / "x.exr").exists()
