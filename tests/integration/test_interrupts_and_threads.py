"""Interrupted runs and thread counts (issue 26).

SIGKILL in the middle of `perfuse invert` and `perfuse rig eval --frames` leaves no partial file under a
final name, and a rerun with --skip-existing completes the work; SIGINT ends a run with exit 1, a message
and no temporary left beside the outputs. `mc run`, `simulate skin`, `invert` and `rig eval` give the same
bytes for --threads 1, 2 and 8.

Independent expectation: an uninterrupted run of the same command, byte for byte (SOURCE_DATE_EPOCH fixes
the one time stamp a file carries).
Environment (set by ctest): PERFUSE_CLI, PERFUSE_OIIOTOOL, PYTHONPATH with the binding.
"""
import json
import math
import os
import signal
import subprocess
import time

import numpy
import pytest

import perfuse as pf
from cli_helpers import CLI, oiiotool, perfuse

ENV = dict(os.environ, SOURCE_DATE_EPOCH="1765500000")


def run(*args, threads=None):
    prefix = ["--threads", str(threads)] if threads else []
    result = subprocess.run([CLI, *prefix, *map(str, args)], capture_output=True, text=True,
                            stdin=subprocess.DEVNULL, env=ENV)
    assert result.returncode == 0, (args, result.stdout, result.stderr)
    return result


def files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def interrupted(args, out_dir, sig, first_output_glob):
    """Starts `perfuse ARGS`, waits until its first output is in place, sends `sig`; returns (returncode,
    stderr, whether it was still running when signalled)."""
    process = subprocess.Popen([CLI, *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               stdin=subprocess.DEVNULL, env=ENV, text=True)
    deadline = time.monotonic() + 120
    while not list(out_dir.glob(first_output_glob)) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    running = process.poll() is None
    if running:
        process.send_signal(sig)
    _, stderr = process.communicate(timeout=120)
    return process.returncode, stderr, running


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A rig of 256 x 256 maps with two expressions and a 40-frame curve: each frame takes a few ms."""
    folder = tmp_path_factory.mktemp("rig")
    for name, mean, seed in (("H", 0.05, 7), ("M", 0.12, 3), ("Hj", 0.04, 8), ("Ha", 0.08, 9)):
        oiiotool("--pattern", f"noise:type=gaussian:mean={mean}:stddev=0.005:seed={seed}", "256x256", "1",
                 "-d", "float", "-o", folder / f"{name}.exr")
    rig = folder / "face.perfuse"
    perfuse("-q", "rig", "build", "--neutral", folder / "H.exr", "--melanin", folder / "M.exr", "--expression",
            f"joy={folder / 'Hj.exr'}", "--expression", f"anger={folder / 'Ha.exr'}", "--radius", 4,
            "--out", rig, check_rc=0)
    curve = folder / "curve.csv"
    curve.write_text("frame,joy,anger\n1,0,0\n20,0.6,0.4\n40,0,1\n")
    return rig, curve


@pytest.fixture(scope="module")
def lut_and_photos(tmp_path_factory):
    """A Kubelka–Munk LUT (Gaussian camera curves) and 12 photos of 128 x 128 made from it."""
    folder = tmp_path_factory.mktemp("invert")
    camera = folder / "camera.csv"
    with open(camera, "w") as f:
        f.write("wavelength_nm,R,G,B\n")
        for nm in range(380, 781, 5):
            f.write(",".join([str(nm)] + [f"{math.exp(-0.5 * ((nm - p) / w) ** 2):.6f}"
                                           for p, w in ((600, 30), (540, 30), (460, 25))]) + "\n")
    lut = folder / "lut.exr"
    perfuse("-q", "lut", "build", "--model", "km", "--camera", camera, "--light", "A", "--out", lut, "--grid", 32,
            check_rc=0)
    rgb = pf.load(str(lut)).array.copy()  # 3 x 32 x 32
    tiled = numpy.tile(rgb, (1, 4, 4))
    for frame in range(1, 13):
        pf.Map.from_array(tiled * (0.3 + 0.05 * frame), ["R", "G", "B"], color_space="Raw").save(
            str(folder / f"take.{frame:04d}.exr"), pixel_type="float")
    return lut, camera, folder


def rig_eval_args(rig_folder, curve, out):
    return ["-q", "rig", "eval", rig_folder, "--curve", curve, "--frames", "1-40", "--out", out / "H.%04d.exr"]


def test_sigkill_mid_rig_eval_then_rerun_completes(rig, tmp_path):
    rig_folder, curve = rig
    (tmp_path / "reference").mkdir()
    (tmp_path / "killed").mkdir()
    run(*rig_eval_args(rig_folder, curve, tmp_path / "reference"))
    reference = files(tmp_path / "reference")
    assert len(reference) == 40
    rc, _, running = interrupted(rig_eval_args(rig_folder, curve, tmp_path / "killed"), tmp_path / "killed",
                                 signal.SIGKILL, "H.*.exr")
    assert running and rc == -signal.SIGKILL
    written = {name: data for name, data in files(tmp_path / "killed").items() if not name.startswith(".")}
    assert 0 < len(written) < 40, sorted(written)
    for name, data in written.items():  # every file under a final name is whole
        assert data == reference[name], name
    rerun = run(*rig_eval_args(rig_folder, curve, tmp_path / "killed"), "--skip-existing")
    assert f"{40 - len(written)} written, {len(written)} skipped" in rerun.stdout, rerun.stdout
    finished = {name: data for name, data in files(tmp_path / "killed").items() if not name.startswith(".")}
    assert finished == reference


def test_sigint_mid_rig_eval_exits_1_with_a_message_and_no_temporary(rig, tmp_path):
    rig_folder, curve = rig
    (tmp_path / "reference").mkdir()
    (tmp_path / "stopped").mkdir()
    run(*rig_eval_args(rig_folder, curve, tmp_path / "reference"))
    reference = files(tmp_path / "reference")
    rc, stderr, running = interrupted(rig_eval_args(rig_folder, curve, tmp_path / "stopped"),
                                      tmp_path / "stopped", signal.SIGINT, "H.*.exr")
    assert running
    assert rc == 1 and "perfuse: error: interrupted (SIGINT)" in stderr, (rc, stderr)
    left = files(tmp_path / "stopped")
    assert not [name for name in left if name.startswith(".")], sorted(left)  # no temporary beside them
    assert 0 < len(left) < 40 and all(data == reference[name] for name, data in left.items())


def test_sigkill_mid_invert_then_rerun_completes(lut_and_photos, tmp_path):
    lut, _, folder = lut_and_photos
    args = ["-q", "invert", folder / "take.%04d.exr", "--lut", lut, "--frames", "1-12", "--grid", 128]
    run(*args, "--out-dir", tmp_path / "reference")
    reference = files(tmp_path / "reference")
    assert len([n for n in reference if n.endswith(".exr")]) == 4 * 12
    (tmp_path / "killed").mkdir()
    rc, _, running = interrupted([*args, "--out-dir", tmp_path / "killed"], tmp_path / "killed", signal.SIGKILL,
                                 "melanin.*.exr")
    assert running and rc == -signal.SIGKILL
    written = {name: data for name, data in files(tmp_path / "killed").items() if not name.startswith(".")}
    assert 0 < len(written) < len(reference), sorted(written)
    for name, data in written.items():
        assert data == reference[name], name
    run(*args, "--out-dir", tmp_path / "killed", "--skip-existing")
    finished = {name: data for name, data in files(tmp_path / "killed").items() if not name.startswith(".")}
    # A frame is skipped when all its outputs are there; one the kill cut short is written again, whole.
    assert finished == reference


def test_thread_counts_give_identical_bytes(rig, lut_and_photos, tmp_path):
    rig_folder, curve = rig
    lut, camera, folder = lut_and_photos
    m = numpy.full((48, 64), 0.01, numpy.float32) * (1 + numpy.arange(64, dtype=numpy.float32) / 64)
    h = numpy.full((48, 64), 0.02, numpy.float32) * (1 + numpy.arange(48, dtype=numpy.float32)[:, None] / 48)
    pf.Map.from_array(m, ["melanin"]).save(str(tmp_path / "m.exr"))
    pf.Map.from_array(h, ["haemoglobin"]).save(str(tmp_path / "h.exr"))
    outputs = {}
    for threads in (1, 2, 8):
        out = tmp_path / f"t{threads}"
        out.mkdir()
        mc = run("mc", "run", "--layers", "1.4;1;100;0.9;0.1 | 1.4;0.2;80;0.8;2", "--photons", 20000, "--seed", 5,
                 "--json", threads=threads)
        report = json.loads(mc.stdout)
        report.pop("seconds")  # the run's wall time: the one field that may differ
        (out / "mc.json").write_text(json.dumps(report, sort_keys=True))
        run("-q", "simulate", "skin", "--melanin", tmp_path / "m.exr", "--haemoglobin", tmp_path / "h.exr",
            "--camera", camera, "--light", "A", "--seed", 3, "--out", out / "skin.exr", threads=threads)
        run("-q", "invert", folder / "take.0001.exr", "--lut", lut, "--grid", 128, "--out-dir", out / "invert",
            threads=threads)
        run("-q", "rig", "eval", rig_folder, "--curve", curve, "--frames", "1-3", "--out", out / "H.%04d.exr",
            threads=threads)
        outputs[threads] = {**files(out), **{f"invert/{k}": v for k, v in files(out / "invert").items()}}
    assert json.loads(outputs[1]["mc.json"])["photons"] == 20000  # a report, not an empty file
    for threads in (2, 8):
        assert outputs[threads].keys() == outputs[1].keys()
        different = [name for name in outputs[1] if outputs[threads][name] != outputs[1][name]]
        assert not different, (threads, different)


def test_mc_run_names_the_kernel_that_ran():
    """`mc run --json` says which Monte Carlo kernel ran: the AVX2 photon lanes where the CPU has AVX2 and
    FMA (read here from /proc/cpuinfo, a second source), the scalar reference under PERFUSE_SIMD=sse."""
    slab = ["mc", "run", "--layers", "1.4;2.19;18.7;0.8;0.25 | 1.4;0.505;9.35;0.8;20", "--photons", "5000",
            "--json"]
    flags = open("/proc/cpuinfo").read().split()
    expected = "lanes" if "avx2" in flags and "fma" in flags else "scalar"
    environment = {k: v for k, v in os.environ.items() if k != "PERFUSE_SIMD"}
    auto = subprocess.run([CLI, *slab], capture_output=True, text=True, env=environment, timeout=300)
    assert auto.returncode == 0, auto.stderr
    assert json.loads(auto.stdout)["kernel"] == expected
    scalar = subprocess.run([CLI, *slab], capture_output=True, text=True, env={**environment, "PERFUSE_SIMD": "sse"},
                            timeout=300)
    assert scalar.returncode == 0, scalar.stderr
    assert json.loads(scalar.stdout)["kernel"] == "scalar"
