"""`perfuse calibrate` → `perfuse lut build --camera camera.json`: the lookup table from a calibration.

Independent expectation: the chart photo is simulated from a real camera's curves under CIE A, so the
lookup table built from the recovered camera.json (whose curves hold camera × A) must show the same
normalised colours (docs/science.md §3: only the direction of RGB matters) as the table built from the true camera
CSV with `--light A`, to within the calibration's error. Bad camera.json files fail with one line naming
the file and exit code 1.

Environment (set by ctest): PERFUSE_CLI (the built command), PERFUSE_OIIOTOOL (Debian's oiiotool).
"""
import json
import math
import re
from pathlib import Path

import pytest

from cli_helpers import oiiotool, perfuse

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
CAMERA = SHARED / "cameras" / "ampas" / "Nikon_D850_380_780_5.csv"


def lut_pixels(path):
    """{(x, y): (R, G, B)} of a lookup table EXR, as oiiotool reads it."""
    dump = oiiotool("--dumpdata", path)
    return {(int(m.group(1)), int(m.group(2))): tuple(float(v) for v in m.group(3).split())
            for m in re.finditer(r"Pixel \((\d+), (\d+)\):((?: \S+)+)", dump)}


def angle_degrees(a, b):
    dot = sum(x * y for x, y in zip(a, b))
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(y * y for y in b))
    return math.degrees(math.acos(max(-1.0, min(1.0, dot / (na * nb)))))


def calibrated_camera(tmp):
    summary = json.loads(perfuse("-q", "simulate", "chart", "--camera", CAMERA, "--light", "A", "--out",
                                 tmp / "chart.tif", "--illumination-falloff", "0", "--json", check_rc=0,
                                 timeout=120).stdout)
    perfuse("-q", "chart", "sample", tmp / "chart.tif", "--points", summary["points"], "--out",
            tmp / "samples.json", check_rc=0, timeout=120)
    perfuse("-q", "calibrate", "--samples", tmp / "samples.json", "--out", tmp / "camera.json", "--free-ends",
            "R:long,B:short", check_rc=0, timeout=120)
    return tmp / "camera.json"


def test_lut_from_calibrated_camera_matches_true_camera(tmp_path):
    if not CAMERA.exists():
        pytest.skip(f"camera curves {CAMERA} absent")
    camera_json = calibrated_camera(tmp_path)
    common = ("--model", "km", "--grid", "12")
    perfuse("-q", "lut", "build", "--camera", camera_json, "--out", tmp_path / "calibrated.exr", *common,
            check_rc=0, timeout=120)
    perfuse("-q", "lut", "build", "--camera", CAMERA, "--light", "A", "--out", tmp_path / "true.exr", *common,
            check_rc=0, timeout=120)
    calibrated, true = lut_pixels(tmp_path / "calibrated.exr"), lut_pixels(tmp_path / "true.exr")
    assert len(calibrated) == len(true) == 144
    angles = [angle_degrees(calibrated[k], true[k]) for k in true]
    # From a noise-free simulated chart the calibration recovers the curves closely (docs/calibration.md):
    # the colour directions of skin agree to about 0.02 degrees (measured); a camera read wrongly (channels
    # swapped, the light counted twice or not at all) is off by 15 degrees or more (below).
    assert max(angles) < 0.5, max(angles)
    info = oiiotool("--info", "-v", tmp_path / "calibrated.exr")
    assert "none (in the calibrated camera curves)" in info
    assert str(camera_json) in info

    # The light counted twice (A again on top of the calibrated camera × A) moves the colours visibly:
    # the comparison above can fail.
    twice = perfuse("-q", "lut", "build", "--camera", camera_json, "--light", "A", "--out",
                    tmp_path / "twice.exr", *common, check_rc=0, timeout=120)
    assert "multiplies it again" in twice.stderr
    doubled = lut_pixels(tmp_path / "twice.exr")
    assert max(angle_degrees(doubled[k], true[k]) for k in true) > 5.0


def test_bad_camera_json_fails_with_one_line(tmp_path):
    out = tmp_path / "lut.exr"
    cases = {
        "not_json.json": ("{ this is not json", "not valid JSON"),
        "other.json": (json.dumps({"format": "something else"}), "perfuse camera 1"),
        "short.json": (json.dumps({"format": "perfuse camera 1", "wavelengths_nm": [400, 500, 600, 700],
                                   "curves": {"R": [1, 1, 1, 1], "G": [1, 1, 1], "B": [1, 1, 1, 1]}}),
                       "curve G has 3 values for 4 wavelengths"),
        "narrow.json": (json.dumps({"format": "perfuse camera 1", "wavelengths_nm": [450, 700],
                                    "curves": {"R": [1, 1], "G": [1, 1], "B": [1, 1]}}), "400"),
        "negative.json": (json.dumps({"format": "perfuse camera 1", "wavelengths_nm": [400, 700],
                                      "curves": {"R": [1, -1], "G": [1, 1], "B": [1, 1]}}), ">= 0"),
    }
    for name, (text, expected) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        result = perfuse("-q", "lut", "build", "--camera", path, "--out", out, "--grid", "4", timeout=60)
        assert result.returncode == 1, (name, result.stdout, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and name in lines[0] and expected in lines[0], (name, result.stderr)
        assert not out.exists()
    # A camera CSV still needs a light.
    result = perfuse("-q", "lut", "build", "--camera", tmp_path / "whatever.csv", "--out", out, "--grid", "4",
                     timeout=60)
    assert result.returncode == 1 and "--light is required" in result.stderr, result.stderr
