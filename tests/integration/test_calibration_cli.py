"""`perfuse simulate chart` → `perfuse chart sample` → `perfuse calibrate` end to end, on 16-bit TIFFs.

Independent expectations: the true camera × light curves are computed here from the camera CSV and the CIE
A table in pure Python (not through Perfuse); the recovered curves, scaled so the green peaks match (as the
thesis scales them), must be close to them. Bad input must fail with one clear line and exit code 1.

Run as a script (`python3 tests/integration/test_calibration_cli.py --accuracy`) it prints the accuracy
table of docs/calibration.md. Environment (set by ctest): PERFUSE_CLI, the built command.
"""
import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

CLI = os.environ.get("PERFUSE_CLI", "build-calib/bin/perfuse")
SOURCE = Path(__file__).resolve().parents[2]
SHARED = SOURCE.parent / "shared" / "data"
CAMERAS = SHARED / "cameras" / "ampas"
LIGHTS = SHARED / "spectra" / "light_sources_incandescent_led_nist_380-780nm_5nm.csv"
GRID = list(range(400, 701, 10))


def perfuse(*args, check_rc=None):
    result = subprocess.run([CLI, "-q", *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL,
                            timeout=120)
    if check_rc is not None:
        assert result.returncode == check_rc, (result.returncode, result.stdout, result.stderr)
    return result


def read_columns(path):
    """{column: {nm: value}} of a CSV with '#' comments and a wavelength_nm column."""
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, data = rows[0], rows[1:]
    return {name: {float(r[0]): float(r[i]) for r in data} for i, name in enumerate(header) if i > 0}


def cie_a(nm):
    """CIE illuminant A from its defining Planck formula (CIE 015:2018), relative."""
    c2 = 1.435e7
    return 100 * (560 / nm) ** 5 * (math.exp(c2 / (2848 * 560)) - 1) / (math.exp(c2 / (2848 * nm)) - 1)


def true_filters(camera, light):
    curves = read_columns(camera)
    if light == "A":
        power = {nm: cie_a(nm) for nm in GRID}
    else:
        column = read_columns(LIGHTS)[light.split(":", 1)[1]]
        power = {nm: column[float(nm)] for nm in GRID}
    return {c: [curves[c][float(nm)] * power[nm] for nm in GRID] for c in "RGB"}


def curve_errors(truth, recovered):
    """Per channel: RMS error relative to the true peak, and peak wavelength error in nm (green peaks matched)."""
    scale = max(truth["G"]) / max(recovered["G"])
    errors = {}
    for c in "RGB":
        t, r = truth[c], [scale * v for v in recovered[c]]
        rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(t, r)) / len(t)) / max(t)
        peak = abs(GRID[t.index(max(t))] - GRID[r.index(max(r))])
        errors[c] = (rms, peak)
    return errors


def calibrate(tmp, camera, light="A", simulate=(), calibrate_args=()):
    tmp = Path(tmp)
    summary = json.loads(perfuse("simulate", "chart", "--camera", camera, "--light", light, "--out", tmp / "chart.tif",
                                 "--json", *simulate, check_rc=0).stdout)
    perfuse("chart", "sample", tmp / "chart.tif", "--points", summary["points"], "--out", tmp / "samples.json",
            "--overlay", tmp / "overlay.png", check_rc=0)
    run = perfuse("calibrate", "--samples", tmp / "samples.json", "--out", tmp / "camera.json", "--free-ends",
                  "R:long,B:short", *calibrate_args, check_rc=0)
    return json.loads((tmp / "camera.json").read_text()), run


REAL = ["Nikon_D850_380_780_5.csv", "Canon_EOS_5D_Mark_III_380_780_5.csv"]


@pytest.mark.parametrize("name", REAL)
def test_recovers_real_cameras_under_cie_a(tmp_path, name):
    camera = CAMERAS / name
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    result, _ = calibrate(tmp_path, camera, simulate=("--illumination-falloff", "0"))
    assert result["format"] == "perfuse camera 1"
    assert result["wavelengths_nm"] == GRID
    errors = curve_errors(true_filters(camera, "A"), result["curves"])
    for c in "RGB":
        assert errors[c][0] < 0.05, (name, c, errors)
        assert errors[c][1] <= 10, (name, c, errors)
    assert (tmp_path / "overlay.png").stat().st_size > 0
    samples = json.loads((tmp_path / "samples.json").read_text())
    assert samples["format"] == "perfuse chart samples 1" and len(samples["patches"]) == 24


def test_camera_json_is_accepted_as_a_camera(tmp_path):
    camera = CAMERAS / REAL[0]
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    result, _ = calibrate(tmp_path, camera)
    # The recovered curves simulate a chart again, with the light already inside them: a flat light.
    perfuse("simulate", "chart", "--camera", tmp_path / "camera.json", "--light", "blackbody:1000000", "--out",
            tmp_path / "again.tif", check_rc=0)


def test_calibrate_with_a_learned_prior(tmp_path):
    """Issue 23: `calibrate --prior-cameras` (the other brands' curves x A) brings an 8-bit Panasonic DC-GX9
    chart within the 7 % target where the smoothness prior alone is not; the choice is in camera.json; a
    prior without its light, or a folder of fewer than three cameras, is refused in one line, nothing written."""
    camera = CAMERAS / "Panasonic_DC-GX9_380_780_5.csv"
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    truth = true_filters(camera, "A")
    flags = ("--assume-linear",)  # as evaluate calibration: linear, the self-calibrated surface under even light
    (tmp_path / "smooth").mkdir(), (tmp_path / "learned").mkdir()
    smooth, _ = calibrate(tmp_path / "smooth", camera, simulate=("--illumination-falloff", "0", "--bits", "8"),
                          calibrate_args=flags)
    learned, _ = calibrate(tmp_path / "learned", camera, simulate=("--illumination-falloff", "0", "--bits", "8"),
                           calibrate_args=(*flags, "--prior-cameras", CAMERAS, "--prior-light", "A",
                                           "--prior-leave-out", "Panasonic_"))
    worst_smooth = max(e[0] for e in curve_errors(truth, smooth["curves"]).values())
    worst_learned = max(e[0] for e in curve_errors(truth, learned["curves"]).values())
    assert worst_learned < 0.07 < worst_smooth, (worst_learned, worst_smooth)
    choice = learned["sigma_choice"]
    assert choice["learned_prior"].endswith("cameras, 8 components"), choice["learned_prior"]
    assert any(choice["channels"][c]["learned_prior"]["chosen"] for c in "RGB")
    assert "learned_prior" not in smooth["sigma_choice"]
    for extra, message in ((("--prior-cameras", CAMERAS), "--prior-light"),
                           (("--prior-cameras", CAMERAS, "--prior-light", "A", "--prior-leave-out",
                             "A,B,C,D,F,H,N,P,S"), "expected at least 3")):
        run = perfuse("calibrate", "--samples", tmp_path / "learned" / "samples.json", "--out", tmp_path / "refused.json",
                      *extra, check_rc=1)
        assert message in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
        assert not (tmp_path / "refused.json").exists()


def test_bad_input_fails_with_one_line(tmp_path):
    camera = CAMERAS / REAL[0]
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    summary = json.loads(perfuse("simulate", "chart", "--camera", camera, "--out", tmp_path / "c.tif", "--json",
                                 check_rc=0).stdout)
    points = [float(v) for v in summary["points"].split(",")]
    outside = points.copy()
    outside[2] = summary["width"] + 10
    run = perfuse("chart", "sample", tmp_path / "c.tif", "--points", ",".join(map(str, outside)), "--out",
                  tmp_path / "s.json", check_rc=1)
    assert "outside" in run.stderr and len(run.stderr.strip().splitlines()) == 1
    swapped = points[2:4] + points[0:2] + points[4:]
    run = perfuse("chart", "sample", tmp_path / "c.tif", "--points", ",".join(map(str, swapped)), "--out",
                  tmp_path / "s.json", check_rc=1)
    assert "order" in run.stderr
    assert not (tmp_path / "s.json").exists()
    perfuse("chart", "sample", tmp_path / "c.tif", "--points", summary["points"], "--out", tmp_path / "s.json",
            check_rc=0)
    run = perfuse("calibrate", "--samples", tmp_path / "s.json", "--out", tmp_path / "cam.json", "--sigma", "0",
                  check_rc=1)
    assert "sigma" in run.stderr
    # Saturated patches: excluded, with a warning naming them.
    perfuse("simulate", "chart", "--camera", camera, "--out", tmp_path / "bright.tif", "--exposure", "1.5",
            check_rc=0)
    perfuse("chart", "sample", tmp_path / "bright.tif", "--points", summary["points"], "--out", tmp_path / "b.json",
            check_rc=0)
    run = perfuse("calibrate", "--samples", tmp_path / "b.json", "--out", tmp_path / "b_cam.json", check_rc=0)
    assert "saturated: excluded" in run.stderr


def test_gamma_estimated_and_irradiance_map(tmp_path):
    """A photo encoded v -> v^(1/2.2) by oiiotool under light falling off both ways: calibrate finds γ from the
    neutral patches, the self-calibrated irradiance matches the simulation's, and the map is a PNG."""
    camera = CAMERAS / REAL[0]
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    if subprocess.run(["sh", "-c", "command -v oiiotool"], capture_output=True).returncode != 0:
        pytest.skip("oiiotool absent")
    summary = json.loads(perfuse("simulate", "chart", "--camera", camera, "--light", "A", "--out", tmp_path / "c.tif",
                                 "--illumination-falloff", "0.1", "--illumination-falloff-vertical", "0.1", "--json",
                                 check_rc=0).stdout)
    subprocess.run(["oiiotool", tmp_path / "c.tif", "--powc", f"{1 / 2.2:.9g}", "-d", "uint16", "-o",
                    tmp_path / "encoded.tif"], check=True, capture_output=True)
    perfuse("chart", "sample", tmp_path / "encoded.tif", "--points", summary["points"], "--out", tmp_path / "s.json",
            check_rc=0)
    run = perfuse("calibrate", "--samples", tmp_path / "s.json", "--out", tmp_path / "cam.json", "--free-ends",
                  "R:long,B:short", "--irradiance-png", tmp_path / "irradiance.png", "--json", check_rc=0)
    out = json.loads(run.stdout)
    assert out["gamma_estimated"] and abs(out["gamma"] - 2.2) < 0.01 * 2.2, out["gamma"]
    assert out["illumination_model"] == "surface"
    truth, recovered = summary["irradiance"], out["irradiance"]
    t_mean, r_mean = sum(truth[18:24]) / 6, sum(recovered[18:24]) / 6
    worst = max(abs(r / r_mean - t / t_mean) for r, t in zip(recovered, truth))
    assert worst < 0.01, worst
    assert (tmp_path / "irradiance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    camera_json = json.loads((tmp_path / "cam.json").read_text())
    assert camera_json["gamma"] == out["gamma"] and len(camera_json["irradiance_surface"]) == 6
    # Told linear, the same samples give a different (wrong) γ of 1 and fit worse.
    linear = json.loads(perfuse("calibrate", "--samples", tmp_path / "s.json", "--out", tmp_path / "lin.json",
                                "--assume-linear", "--json", check_rc=0).stdout)
    assert linear["gamma"] == 1 and not linear["gamma_estimated"]
    assert max(linear["residual_rms_relative"]) > max(out["residual_rms_relative"])
    # Bad input: one line each, nothing written.
    for bad, word in [(("--assume-linear", "--gamma", "2.2"), "--assume-linear"), (("--gamma", "0"), "--gamma"),
                      (("--irradiance-png", tmp_path / "map.jpg"), "--irradiance-png"),
                      (("--illumination-model", "flat"), "--illumination-model")]:
        run = perfuse("calibrate", "--samples", tmp_path / "s.json", "--out", tmp_path / "bad.json", *bad, check_rc=1)
        assert word in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
        assert not (tmp_path / "bad.json").exists()


def accuracy_table():
    """The figures of docs/calibration.md."""
    import tempfile
    cameras = ["Nikon_D850_380_780_5.csv", "Canon_EOS_5D_Mark_III_380_780_5.csv", "Sony_ILCE-7M3_380_780_5.csv",
               "Fujifilm_X-T3_380_780_5.csv", "Panasonic_DC-GX9_380_780_5.csv"]
    lights = ["A", f"{LIGHTS}:4-LED Yellow"]
    conditions = [("ideal (even light, 16 bit)", ("--illumination-falloff", "0")),
                  ("8 bit", ("--illumination-falloff", "0", "--bits", "8")),
                  ("falloff 0.1 (corrected)", ("--illumination-falloff", "0.1")),
                  ("noise σp 0.01, σt 0.01", ("--illumination-falloff", "0", "--noise", "0.01,0.01")),
                  ("noise σp 0.01, σt 0.015", ("--illumination-falloff", "0", "--noise", "0.01,0.015")),
                  ("noise σp 0.01, σt 0.03", ("--illumination-falloff", "0", "--noise", "0.01,0.03"))]
    print("| camera | light | condition | RMS R | RMS G | RMS B | peak error R/G/B nm | held-out patch RMS R/G/B | σ R/G/B |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in cameras:
        for light in lights:
            for label, args in conditions:
                with tempfile.TemporaryDirectory() as tmp:
                    result, _ = calibrate(tmp, CAMERAS / name, light, args)
                e = curve_errors(true_filters(CAMERAS / name, light), result["curves"])
                cv = result["cross_validation_rms_relative"]
                print(f"| {name.split('_380')[0]} | {'A' if light == 'A' else '4-LED Yellow'} | {label} | "
                      + " | ".join(f"{e[c][0]:.3f}" for c in "RGB")
                      + f" | {e['R'][1]:.0f}/{e['G'][1]:.0f}/{e['B'][1]:.0f} | "
                      + "/".join(f"{cv[c]:.3f}" for c in "RGB") + " | "
                      + "/".join(f"{result['sigma'][c]:.2g}" for c in "RGB") + " |")


if __name__ == "__main__" and "--accuracy" in sys.argv:
    accuracy_table()


def test_dark_fit_and_subtract(tmp_path):
    camera = CAMERAS / REAL[0]
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    # Two identical "lens-cap" frames at different temperatures: S = 0, B = the frame, so the frame minus
    # N(T) is black; frames of another size are refused, naming the frame.
    perfuse("simulate", "chart", "--camera", camera, "--out", tmp_path / "f.tif", check_rc=0)
    perfuse("simulate", "chart", "--camera", camera, "--out", tmp_path / "small.tif", "--pitch", "24", check_rc=0)
    perfuse("dark", "fit", tmp_path / "f.tif", tmp_path / "f.tif", "--temperatures", "20,30", "--out",
            tmp_path / "dark.exr", check_rc=0)
    perfuse("dark", "subtract", tmp_path / "f.tif", "--dark", tmp_path / "dark.exr", "--temperature", "25", "--out",
            tmp_path / "clean.exr", check_rc=0)
    info = json.loads(perfuse("info", tmp_path / "clean.exr", "--json", check_rc=0).stdout)
    assert all(abs(channel["max"]) < 1e-6 for channel in info["channels"]), info
    run = perfuse("dark", "fit", tmp_path / "f.tif", tmp_path / "small.tif", "--temperatures", "20,30", "--out",
                  tmp_path / "bad.exr", check_rc=1)
    assert "frame 2" in run.stderr


def test_evaluate_calibration_summary(tmp_path):
    camera = CAMERAS / REAL[0]
    if not camera.exists():
        pytest.skip(f"camera curves {camera} absent")
    summary = json.loads(perfuse("evaluate", "calibration", "--camera", camera, "--light", "A", "--out-dir", tmp_path,
                                 "--json", check_rc=0).stdout)
    expected = {"ideal", "bits8", "gamma-0.10", "gamma+0.10", "noise0.010", "noise0.045"} | {
        f"jpeg{q}" for q in range(50, 101, 10)}
    assert expected <= set(summary)
    assert set(summary["ideal"]) == {"R", "G", "B"}
    # The thesis' findings: the ideal fit is best; gamma errors and strong noise degrade it.
    assert max(summary["ideal"].values()) < 0.05
    assert max(summary["gamma-0.10"].values()) > max(summary["ideal"].values())
    assert max(summary["noise0.045"].values()) > max(summary["ideal"].values())
    assert (tmp_path / "calibration_errors.csv").exists()
