"""perfuse-farm on a real Dask cluster: a scheduler and two workers on 127.0.0.1, started here.

Independent expectations: the single-machine run of the same verb (every output byte-identical, with
the same SOURCE_DATE_EPOCH), the analytic divergence of a uniformly scaled grid, and the counts the
batch must report (frames, retries + 1 attempts, the frame that was made corrupt).

Environment (set by ctest): PERFUSE_CLI (the built command), PYTHONPATH (core/python).
"""
import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="Dask distributed (Debian's python3-distributed) is not installed")

from farm_helpers import (CLI, EPOCH, DaskCluster, farm_command, grid_obj, make_rig, perfuse, run_farm,
                          write_curve)

from perfuse import farm

FRAMES = list(range(1, 21))  # 20 frames
# Tornado (under Dask 2022.12) warns about its own event-loop API on Python 3.11.
pytestmark = pytest.mark.filterwarnings("ignore:make_current is deprecated:DeprecationWarning")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with DaskCluster(tmp_path_factory.mktemp("cluster"), workers=2) as running:
        yield running


@pytest.fixture(scope="module")
def small_shot(tmp_path_factory):
    folder = tmp_path_factory.mktemp("shot")
    rig = make_rig(folder, 48)
    return folder, rig


def same_bytes(folder_a, pattern_a, folder_b, pattern_b, frames):
    different = [f for f in frames
                 if (Path(folder_a) / (pattern_a % f)).read_bytes() != (Path(folder_b) / (pattern_b % f)).read_bytes()]
    return different


def test_frames_and_chunks():
    assert farm.parse_frames("1-5,3,9-10") == [1, 2, 3, 4, 5, 9, 10]
    assert farm.chunks([1, 2, 3, 4, 5, 9, 10], 2) == [(1, 2), (3, 4), (5, 5), (9, 10)]
    with pytest.raises(farm.FarmError, match="empty range"):
        farm.parse_frames("9-3")
    # Refused before any scheduler is reached: a retry must never rewrite a finished frame.
    with pytest.raises(farm.FarmError, match="--overwrite contradicts"):
        farm.run_batch(farm.Batch("rig-eval", {"rig": "r", "curve": "c", "out": "H.%04d.exr",
                                               "extra": ["--overwrite"]}, [1]), perfuse=CLI)
    with pytest.raises(farm.FarmError, match="expected a frame pattern"):
        farm.run_batch(farm.Batch("rig-eval", {"rig": "r", "curve": "c", "out": "H.exr"}, [1]), perfuse=CLI)


def test_batch_with_a_worker_killed_matches_single_machine(tmp_path):
    """20 frames, one task each, on two workers; worker1 is SIGKILLed after two tasks finished. Its tasks
    run again on worker0, the batch completes, the summary names them, and every output is the
    single-machine run's, byte for byte."""
    with DaskCluster(tmp_path / "cluster", workers=2) as cluster:
        rig = make_rig(tmp_path, 128)  # a task is a `perfuse` process: tens of ms at least
        curve = write_curve(tmp_path / "curve.csv", FRAMES)
        (tmp_path / "farm").mkdir()
        (tmp_path / "single").mkdir()
        env = dict(os.environ, SOURCE_DATE_EPOCH=EPOCH)
        batch = subprocess.Popen(
            farm_command("--scheduler", cluster.address, "--frames", "1-20", "--chunk", 1, "rig-eval", rig,
                         "--curve", curve, "--out", "farm/H.%04d.exr"),
            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        lines = []
        for line in batch.stderr:
            lines.append(line)
            if len([l for l in lines if " done on " in l]) == 2:
                cluster.kill("worker1")
                break
        stderr = "".join(lines) + batch.stderr.read()
        stdout = batch.stdout.read()
        assert batch.wait(timeout=240) == 0, (stdout, stderr)

    perfuse("rig", "eval", rig, "--curve", curve, "--frames", "1-20", "--out", "single/H.%04d.exr", cwd=tmp_path)
    assert same_bytes(tmp_path / "farm", "H.%04d.exr", tmp_path / "single", "H.%04d.exr", FRAMES) == []
    lost = cluster.addresses["worker1"]
    retried = [line for line in stdout.splitlines() if f"worker {lost} lost while it held the task" in line]
    assert retried, stdout
    # A killed worker's verb may still finish its frame (an orphan), or its finished result may be lost
    # with it: the task that runs again then skips the frame.
    counts = re.search(r"(\d+) written, (\d+) skipped, 0 failed", stdout)
    assert counts and int(counts[1]) + int(counts[2]) == 20, stdout
    # Each retried task was finished by the worker that survived.
    assert all(f"done on {cluster.addresses['worker0']}" in line for line in retried), stdout


def test_corrupt_curve_frame_is_reported_and_the_rest_complete(cluster, small_shot, tmp_path):
    folder, rig = small_shot
    curve = write_curve(tmp_path / "curve.csv", FRAMES, bad_frame=13)
    (tmp_path / "out").mkdir()
    result = run_farm("--scheduler", cluster.address, "--frames", "1-20", "--chunk", 4, "--retries", 1,
                      "--json", "rig-eval", rig, "--curve", curve, "--out", "out/H.%04d.exr", cwd=tmp_path)
    assert result.returncode == 1, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    assert report["failed_frames"] == [13]
    assert report["written"] == 19 and report["skipped"] == 0
    failed = [t for t in report["tasks"] if t["state"] == "failed"]
    assert len(failed) == 1 and failed[0]["first"] == failed[0]["last"] == 13
    assert "joy" in failed[0]["error"] and "perfuse exited 1" in failed[0]["error"]
    assert len(failed[0]["failed_attempts"]) == 2  # --retries 1: two attempts
    # The chunk 13-16 failed whole (rig eval checks every frame first), then ran frame by frame.
    assert [(t["first"], t["last"]) for t in report["tasks"] if t["state"] == "split"] == [(13, 16)]

    (tmp_path / "single").mkdir()
    good = [f for f in FRAMES if f != 13]
    for frames in ("1-12", "14-20"):
        perfuse("rig", "eval", rig, "--curve", curve, "--frames", frames, "--out", "single/H.%04d.exr",
                cwd=tmp_path)
    assert same_bytes(tmp_path / "out", "H.%04d.exr", tmp_path / "single", "H.%04d.exr", good) == []
    assert not (tmp_path / "out" / "H.0013.exr").exists()

    # The rerun writes nothing again: every good frame is skipped, and frame 13 still fails.
    stamps = {f: (tmp_path / "out" / f"H.{f:04d}.exr").stat().st_mtime_ns for f in good}
    rerun = run_farm("--scheduler", cluster.address, "--frames", "1-20", "--chunk", 4, "--retries", 0,
                     "rig-eval", rig, "--curve", curve, "--out", "out/H.%04d.exr", cwd=tmp_path)
    assert rerun.returncode == 1, (rerun.stdout, rerun.stderr)
    assert "0 written, 19 skipped, 1 failed" in rerun.stdout, rerun.stdout
    assert re.search(r"frame 13: perfuse exited 1 on tcp://127\.0\.0\.1:\d+: .*joy", rerun.stdout), rerun.stdout
    assert stamps == {f: (tmp_path / "out" / f"H.{f:04d}.exr").stat().st_mtime_ns for f in good}


def test_per_frame_verb_with_a_corrupt_mesh(cluster, tmp_path):
    """`geo divergence` once per frame (the `each` kind) on meshes scaled by s = 1 + 0.01·frame; frame 7's
    OBJ is corrupt. Divergence of a uniform planar scale s is 2(s − 1) at every vertex."""
    grid_obj(tmp_path / "rest.obj", 6, 1.0)
    for frame in range(1, 13):
        grid_obj(tmp_path / f"mesh.{frame:04d}.obj", 6, 1 + 0.01 * frame)
    (tmp_path / "mesh.0007.obj").write_text("v 0.0 0.0\nf 1 2 3\n")
    (tmp_path / "div").mkdir()
    result = run_farm("--scheduler", cluster.address, "--frames", "1-12", "--chunk", 4, "--retries", 1, "each",
                      "--output", "div/d.%04d.csv", "--", "geo", "divergence", "--rest", "rest.obj",
                      "--mesh", "mesh.%04d.obj", "--out", "div/d.%04d.csv", cwd=tmp_path)
    assert result.returncode == 1, (result.stdout, result.stderr)
    # Frames 5 and 6 were written before frame 7 failed their chunk; the frame-by-frame rerun skips them.
    assert "9 written, 2 skipped, 1 failed" in result.stdout, result.stdout
    assert re.search(r"frame 7: perfuse exited 1 on \S+: perfuse: error: mesh\.0007\.obj:1:", result.stdout), \
        result.stdout
    for frame in range(1, 13):
        if frame == 7:
            assert not (tmp_path / "div" / "d.0007.csv").exists()
            continue
        with open(tmp_path / "div" / f"d.{frame:04d}.csv") as table:
            values = [float(row["divergence"]) for row in csv.DictReader(table)]
        assert len(values) == 49
        assert max(abs(v - 2 * 0.01 * frame) for v in values) < 1e-4 * (1 + frame)
    for frame in (1, 8, 12):  # one per task
        single = perfuse("geo", "divergence", "--rest", "rest.obj", "--mesh", f"mesh.{frame:04d}.obj",
                         "--out", f"single.{frame:04d}.csv", cwd=tmp_path)
        assert (tmp_path / f"single.{frame:04d}.csv").read_bytes() == \
            (tmp_path / "div" / f"d.{frame:04d}.csv").read_bytes(), single.stderr


def test_local_cluster_from_python_matches_single_machine(small_shot, tmp_path, monkeypatch):
    """No --scheduler: a LocalCluster in the calling process, through the Python API."""
    _, rig = small_shot
    curve = write_curve(tmp_path / "curve.csv", FRAMES)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", EPOCH)
    lines = []
    report = farm.run_batch(farm.Batch("rig-eval", {"rig": str(rig), "curve": str(curve), "out": "L.%04d.exr"},
                                       FRAMES, chunk=5),
                            workers=2, perfuse=CLI, cwd=str(tmp_path),
                            on_task=lambda task, done, total: lines.append((task.frames, done, total)))
    assert report.ok and report.count("written") == 20 and report.source_date_epoch == EPOCH
    assert [total for _, _, total in lines] == [4] * 4 and sorted(done for _, done, _ in lines) == [1, 2, 3, 4]
    perfuse("rig", "eval", rig, "--curve", curve, "--frames", "1-20", "--out", "S.%04d.exr", cwd=tmp_path)
    assert same_bytes(tmp_path, "L.%04d.exr", tmp_path, "S.%04d.exr", FRAMES) == []


def gaussian_camera(path):
    """Analytic camera curves (CSV wavelength_nm,R,G,B): Gaussians at 600, 540 and 460 nm."""
    with open(path, "w") as f:
        f.write("wavelength_nm,R,G,B\n")
        for nm in range(380, 781, 5):
            r, g, b = (np.exp(-0.5 * ((nm - peak) / width) ** 2) for peak, width in ((600, 30), (540, 30), (460, 25)))
            f.write(f"{nm},{r:.6f},{g:.6f},{b:.6f}\n")


def test_invert_batch_with_a_corrupt_photo_matches_single_machine(cluster, tmp_path):
    """`perfuse invert` over 20 photos (the LUT itself under a shading that changes per frame: the thesis'
    §3.5 test image) in chunks of 5; photo 7 is a truncated TIFF. The batch reports frame 7 and the
    verb's error, writes the other 19, byte-identical to `perfuse invert` on one machine; a rerun
    writes nothing."""
    import perfuse as pf

    gaussian_camera(tmp_path / "camera.csv")
    perfuse("lut", "build", "--model", "km", "--camera", "camera.csv", "--light", "A", "--out", "lut.exr",
            "--grid", 24, cwd=tmp_path)
    rgb = pf.load(str(tmp_path / "lut.exr")).array.copy()
    for frame in FRAMES:
        pf.Map.from_array(rgb * (0.3 + 0.02 * frame), ["R", "G", "B"], color_space="Raw").save(
            str(tmp_path / f"photo.{frame:04d}.tif"), pixel_type="uint16")
    whole = (tmp_path / "photo.0007.tif").read_bytes()
    (tmp_path / "photo.0007.tif").write_bytes(whole[: len(whole) // 3])
    result = run_farm("--scheduler", cluster.address, "--frames", "1-20", "--chunk", 5, "--retries", 1,
                      "--json", "invert", "photo.%04d.tif", "--lut", "lut.exr", "--out-dir", "farm", cwd=tmp_path)
    assert result.returncode == 1, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    assert report["failed_frames"] == [7], report
    # `invert` goes on past a failed frame (perfuse/base/sequence.h): frames 6, 8, 9 and 10 are written by
    # the chunk that fails on frame 7; the frame-by-frame rerun then skips them.
    assert report["written"] + report["skipped"] == 19 and report["skipped"] <= 4, report
    [failed] = [t for t in report["tasks"] if t["state"] == "failed"]
    assert "photo.0007.tif" in failed["error"], failed["error"]

    good = [f for f in FRAMES if f != 7]
    for frames in ("1-6", "8-20"):
        perfuse("invert", "photo.%04d.tif", "--lut", "lut.exr", "--frames", frames, "--out-dir", "single",
                cwd=tmp_path)
    for name in ("melanin", "haemoglobin", "shading", "confidence"):
        assert same_bytes(tmp_path / "farm", f"{name}.%04d.exr", tmp_path / "single", f"{name}.%04d.exr",
                          good) == [], name
        assert not (tmp_path / "farm" / f"{name}.0007.exr").exists()
    # The answer itself: shading d = |o| / |k| is the factor the frame applied.
    d = pf.load(str(tmp_path / "farm" / "shading.0012.exr")).array[0]
    assert abs(np.nanmedian(d) - (0.3 + 0.02 * 12)) < 0.01

    stamps = {f: (tmp_path / "farm" / f"melanin.{f:04d}.exr").stat().st_mtime_ns for f in good}
    rerun = run_farm("--scheduler", cluster.address, "--frames", "1-20", "--chunk", 5, "--retries", 0,
                     "invert", "photo.%04d.tif", "--lut", "lut.exr", "--out-dir", "farm", cwd=tmp_path)
    assert rerun.returncode == 1 and "0 written, 19 skipped, 1 failed" in rerun.stdout, rerun.stdout
    assert stamps == {f: (tmp_path / "farm" / f"melanin.{f:04d}.exr").stat().st_mtime_ns for f in good}


def test_session_project_batch_matches_single_machine(cluster, tmp_path):
    """`perfuse session project` over a synthetic session's frames (`session simulate`), two frames a task,
    on the two workers: every projected frame byte-identical to the single-machine run, and the recovered
    texture close to the simulation's known one."""
    import perfuse as pf

    perfuse("session", "simulate", "--out-dir", "S", "--frames", 6, "--cameras", 3, "--image-size", "96x80",
            "--uv-size", 32, cwd=tmp_path)
    manifest = json.loads((tmp_path / "S" / "perfuse_session.json").read_text())
    ids = [frame["id"] for frame in manifest["frames"]]
    frames = f"{ids[0]}-{ids[-1]}"
    result = run_farm("--scheduler", cluster.address, "--frames", frames, "--chunk", 2, "--json",
                      "session-project", "S", "--out-dir", "farm", cwd=tmp_path)
    assert result.returncode == 0, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    assert report["written"] == 6 and report["failed_frames"] == [], report
    assert len({t["worker"] for t in report["tasks"] if t["state"] == "done"}) >= 1
    perfuse("session", "project", "S", "--frames", frames, "--out-dir", "single", cwd=tmp_path)
    assert same_bytes(tmp_path / "farm", "frame_%04d.exr", tmp_path / "single", "frame_%04d.exr", ids) == []
    projected = pf.load(str(tmp_path / "farm" / f"frame_{ids[0]:04d}.exr"))
    truth = pf.load(str(tmp_path / "S" / "texture.exr")).array
    seen = projected.array[projected.channel_names.index("views")] > 0
    assert seen.mean() > 0.3
    red = projected.array[projected.channel_names.index("R")]
    assert np.median(np.abs(red[seen] - truth[0][seen])) < 0.05


def test_console_script_finds_the_package_from_the_source_tree():
    """core/python/scripts/perfuse-farm (installed beside perfuse) without PYTHONPATH."""
    script = Path(__file__).resolve().parents[2] / "core" / "python" / "scripts" / "perfuse-farm"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run([script, "--help"], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    assert all(name in result.stdout for name in ("rig-eval", "invert", "session-project", "each"))


def test_missing_binary_on_the_workers_fails_each_chunk_once(small_shot, tmp_path):
    """An environment error fails every frame alike: reported per chunk, not rerun frame by frame."""
    _, rig = small_shot
    curve = write_curve(tmp_path / "curve.csv", FRAMES)
    report = farm.run_batch(farm.Batch("rig-eval", {"rig": str(rig), "curve": str(curve), "out": "M.%04d.exr"},
                                       list(range(1, 9)), chunk=4),
                            workers=2, perfuse=str(tmp_path / "no" / "perfuse"), retries=0, cwd=str(tmp_path))
    assert not report.ok and [(t.first, t.last) for t in report.failed] == [(1, 4), (5, 8)]
    assert all("no perfuse binary" in t.error for t in report.failed)
    assert not any(t.state == "split" for t in report.tasks)


def test_frame_tokens_are_the_clis():
    """The farm's copy of the CLI's frame tokens (perfuse/base/sequence.h), against paths written by hand."""
    from perfuse.farm import kinds
    cases = {("H.%04d.exr", 7): "H.0007.exr", ("H.%d.exr", 1001): "H.1001.exr", ("p.####.tif", 7): "p.0007.tif",
             ("p.#.tif", 42): "p.42.tif", ("g.$F4.bgeo", 7): "g.0007.bgeo", ("g.$F.bgeo", 7): "g.7.bgeo",
             ("f##/m#.ply", 12): "f12/m12.ply", ("100%%/H.%04d.exr", 3): "100%/H.0003.exr",
             ("H.%04d.exr", -7): "H.-007.exr", ("plain.exr", 5): "plain.exr", ("$FOO/H.exr", 5): "$FOO/H.exr"}
    for (pattern, frame), path in cases.items():
        assert kinds.frame_path(pattern, frame) == path, pattern
    assert kinds.has_frame_token("H.$F4.exr") and not kinds.has_frame_token("H.%4d.exr")
    assert not kinds.has_frame_token("50%%.exr")


def test_each_replaces_the_remains_of_an_interrupted_frame():
    """`each` runs a frame only when its --output is missing, so it passes --overwrite (the verbs refuse
    existing outputs otherwise) unless the verb's arguments choose a policy themselves."""
    from perfuse.farm import kinds
    each = kinds.kind("each")
    steps = each.steps({"output": "d.%04d.csv", "extra": ["geo", "divergence", "--out", "d.%04d.csv"]}, 3, 4)
    assert [s.argv for s in steps] == [["geo", "divergence", "--out", "d.0003.csv", "--overwrite"],
                                       ["geo", "divergence", "--out", "d.0004.csv", "--overwrite"]]
    assert all(s.farm_skips for s in steps)
    own = each.steps({"output": "d.%04d.csv", "extra": ["x", "--skip-existing"]}, 1, 1)
    assert own[0].argv == ["x", "--skip-existing"]


def test_console_script_needs_no_library_and_finds_the_built_perfuse():
    """From the source tree the script needs neither PERFUSE_LIBRARY nor --perfuse: the farm never loads
    the C library, and the binary built beside it is the default when none is on the PATH."""
    script = Path(__file__).resolve().parents[2] / "core" / "python" / "scripts" / "perfuse-farm"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PERFUSE_CLI")}
    env["PERFUSE_LIBRARY"] = "/nonexistent/libperfuse.so"  # would fail `import perfuse`
    env["PATH"] = "/usr/bin:/bin"
    result = subprocess.run([script, "--help"], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    built = Path(__file__).resolve().parents[2] / "build" / "bin" / "perfuse"
    if built.is_file():
        assert str(built) in " ".join(result.stdout.split()), result.stdout


def test_the_farm_client_reads_frames_as_the_core_without_the_library():
    """perfuse-farm enters the package without its __init__ (no C library on the client): frame lists and
    frame paths then come from the sequence layer's twin, equal to the library's answers here."""
    from perfuse.farm import kinds
    child = r"""
import json, sys, types
package = types.ModuleType("perfuse")
package.__path__ = [sys.argv[1] + "/perfuse"]
sys.modules["perfuse"] = package
from perfuse import farm
from perfuse.farm import kinds
answers = {"frames": farm.parse_frames("1-9x4,3,-2--1"), "paths": [kinds.frame_path(p, 7) for p in sys.argv[2:]]}
try:
    farm.parse_frames("9-3")
except farm.FarmError as error:
    answers["error"] = str(error)
answers["library"] = "perfuse._native" in sys.modules
print(json.dumps(answers))
"""
    patterns = ["H.%04d.exr", "p.####.tif", "g.$F4.bgeo", "100%%/H.%d.exr", "plain.exr", "f##/m#.ply"]
    env = {k: v for k, v in os.environ.items() if k != "PERFUSE_LIBRARY"}
    result = subprocess.run([sys.executable, "-c", child, str(Path(farm.__file__).resolve().parents[2]), *patterns],
                            capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    answers = json.loads(result.stdout)
    assert answers["library"] is False
    assert answers["frames"] == farm.parse_frames("1-9x4,3,-2--1") == [-2, -1, 1, 3, 5, 9]
    assert answers["paths"] == [kinds.frame_path(p, 7) for p in patterns]
    with pytest.raises(farm.FarmError) as error:
        farm.parse_frames("9-3")
    assert answers["error"] == str(error.value)
