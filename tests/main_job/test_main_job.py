"""The main job (make demo) end to end on the bundled sample (without the Blender stage, which the job
checks itself): every stage runs and its ground-truth errors stay within the figures the README states;
bad input is named and leaves nothing behind."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "samples"))
import ict_face  # noqa: E402

pytestmark = pytest.mark.skipif("PERFUSE_CLI" not in os.environ, reason="needs the built CLI (PERFUSE_CLI)")


def main_job(build, out, *extra):
    return subprocess.run([sys.executable, ROOT / "scripts" / "main_job.py", "--build", build, "--out", out,
                           "--frames", "6", "--no-blender", *map(str, extra)], capture_output=True, text=True,
                          timeout=900)


def test_main_job_runs_and_its_errors_are_the_documented_ones(tmp_path):
    build = Path(os.environ["PERFUSE_CLI"]).parent.parent
    out = tmp_path / "demo"
    result = main_job(build, out)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    errors = summary["ground_truth_errors"]
    # README, "Ground-truth errors" (the figures of one run; the bounds leave room for the noise seeds).
    # The worst channel is R: 2.9 % since σ is chosen by the Bayesian evidence (docs/calibration.md,
    # "Choosing σ"; it was 22 % with cross-validation and GCV, 14 % with cross-validation alone).
    assert max(errors["calibration_curve_rms_relative"].values()) < 0.06
    assert errors["inversion_melanin_relative"]["median"] < 0.05
    assert errors["inversion_haemoglobin_relative"]["median"] < 0.15
    noiseless = errors["inversion_without_sensor_noise"]
    # Noise-free, the calibration's error is what remains: 0.15 % (melanin), 0.24 % (haemoglobin).
    assert noiseless["melanin_median"] < 0.005 and noiseless["haemoglobin_median"] < 0.006
    beta = errors["beta_absolute"]
    assert beta["median"] < 0.003 and beta["median"] < 0.2 * beta["truth_median_magnitude"]
    assert beta["share_of_face"] > 0.35
    assert errors["rig_emotion_vs_truth_median_relative"] < 0.15
    assert errors["rig_arkit_vs_truth_median_relative"] < 0.15
    assert errors["rig_arkit_change_vs_truth_median_relative"]["median"] < 0.25
    assert errors["rig_arkit_change_vs_truth_median_relative"]["targets"] == 41
    # Each emotion driven by its ARKit keys (they sum to 3.6 … 5.0) against the emotion's truth, on the
    # change from the neutral: the sample rig blends additively, as a FACS rig's keys do (12 % at 512²);
    # Eq 5.1's normalised weights would dilute each key by the sum (81 %).
    keys = errors["rig_arkit_keys_vs_emotion_truth_median_relative"]
    assert keys["additive"] < 0.25 and keys["normalised"] > 2 * keys["additive"]
    assert rig_json_blending(out) == "additive"
    assert errors["albedo_lut_params_file_vs_default_max"] < 1e-6
    assert errors["albedo_lut_saturation_interpolation_max"] < 0.002
    assert errors["wheel_walk_weights_vs_core_max"] < 1e-9
    # The states at intensity 1 against their closed form, the rig's neutral × the painted gain (docs/rig.md
    # "States"; 0.2 % median measured at --size 128: the gain map's downsampling by the rig's factor).
    for state in ("exercise", "alcohol"):
        assert errors[f"rig_state_{state}_vs_gain_median_relative"] < 0.01
    for made in ("contact_sheet.png", "sample.perfuse/rig.json", "frames/albedo.0005.exr", "lut.exr",
                 "albedo_lut.exr", "beta.exr", "arkit/jawOpen.exr"):
        assert (out / made).exists(), made
    rig = json.loads((out / "sample.perfuse" / "rig.json").read_text())
    assert "albedo" in rig["graph"]["outputs"] and "geometric_haemoglobin" in rig["graph"]["outputs"]
    assert [state["name"] for state in rig["states"]] == ["exercise", "alcohol"]
    # The rig: a map per ARKit target (no wheel angle) and the six emotions on the default wheel.
    angles = {e["name"]: e["wheel_angle_degrees"] for e in rig["expressions"]}
    targets = json.loads((ROOT / "samples" / "face" / "ict_facekit.json").read_text())["targets"]
    assert sorted(angles) == sorted(targets + ["joy", "surprise", "fear", "sadness", "disgust", "anger"])
    assert {n: a for n, a in angles.items() if a is not None} == \
        {"joy": 0, "fear": 60, "surprise": 120, "sadness": 180, "disgust": 240, "anger": 300}
    assert rig["uv_resolution"] == [512, 512]
    # Stage times are printed and written (no thresholds: the machine decides them).
    assert len(summary["stages_seconds"]) == 7 and "stage times:" in result.stdout
    # A second run replaces the first (an earlier main job's output), and no staging folder is left.
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]


def test_a_damaged_face_stops_the_job_before_anything_is_written(tmp_path):
    build = Path(os.environ["PERFUSE_CLI"]).parent.parent
    face = tmp_path / "face"
    shutil.copytree(ict_face.FACE_DIR, face)
    data = face / "ict_facekit.npz"
    data.write_bytes(data.read_bytes()[:-10])
    result = main_job(build, tmp_path / "demo", "--face", face)
    assert result.returncode == 1
    assert "ict_facekit.npz" in result.stderr and "git checkout samples/" in result.stderr, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["face"]


def test_the_job_does_not_replace_a_folder_it_did_not_make(tmp_path):
    build = Path(os.environ["PERFUSE_CLI"]).parent.parent
    mine = tmp_path / "results"
    mine.mkdir()
    (mine / "notes.txt").write_text("the user's")
    result = main_job(build, mine)
    assert result.returncode == 1 and "--overwrite" in result.stderr, result.stderr
    assert (mine / "notes.txt").read_text() == "the user's" and sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def rig_json_blending(out):
    return json.loads((out / "sample.perfuse" / "rig.json").read_text()).get("blending", "normalised")
