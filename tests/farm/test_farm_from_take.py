"""perfuse-farm's from-take kind on a real Dask cluster (a scheduler and two workers on 127.0.0.1):
frame-range chunk tasks (`session from-take --chunk`), then one merge task (`--merge`) that depends on
every chunk in Dask's task graph.

Independent expectation: the one-process `session from-take` of the same take, every file of the session
(developed EXRs, meshes, rig copy, contact sheet, manifest) byte for byte; and the frames, chunks and
attempts the batch must report. The take is recorded with Aravis' in-process fake cameras (as
tests/integration/test_take_session_cli.py and bench/capture_day.py do).

Environment (set by ctest): PERFUSE_CLI (the built command), PYTHONPATH (core/python).
"""
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="Dask distributed (Debian's python3-distributed) is not installed")

from farm_helpers import EPOCH, DaskCluster, farm_command, perfuse, run_farm

pytestmark = pytest.mark.filterwarnings("ignore:make_current is deprecated:DeprecationWarning")

SIZE = 192      # sensor region side: a developed frame is a few tens of ms, a task a process start
GROUPS = 10     # frames recorded per camera


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with DaskCluster(tmp_path_factory.mktemp("cluster"), workers=2) as running:
        yield running


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A take of two fake cameras, an OpenCV rig whose camera names hold the serials, a mesh per group."""
    root = tmp_path_factory.mktemp("take")
    perfuse("capture", "record", "--camera", "fake:L", "--camera", "fake:R", "--frames", GROUPS, "--fps", 10,
            "--region", f"0,0,{SIZE},{SIZE}", "--pixel-format", "BayerRG8", "--out-dir", root / "take")
    perfuse("session", "simulate", "--out-dir", root / "simulated", "--frames", 1, "--cameras", 2, "--image-size",
            f"{SIZE}x{SIZE}", "--uv-size", 32, "--rig", "opencv")
    rig_text = (root / "simulated" / "rig.yml").read_text()
    (root / "rig.yml").write_text(rig_text.replace("cam0", "rig_L").replace("cam1", "rig_R"))
    (root / "meshes").mkdir()
    mesh = json.loads((root / "simulated" / "perfuse_session.json").read_text())["frames"][0]["mesh"]
    manifest = json.loads((root / "take" / "session.json").read_text())
    for group in manifest["frames"]:
        shutil.copy(root / "simulated" / mesh, root / "meshes" / f"head_{group['index']:04d}.obj")
    ids = [group["index"] for group in manifest["frames"]]
    assert ids == list(range(len(ids))) and len(ids) >= 6, ids
    return {"root": root, "manifest": manifest, "frames": f"0-{len(ids) - 1}", "ids": ids}


def copy_take(recorded, folder):
    """The take, rig and meshes in `folder` (each test its own, so a corrupted raw frame stays there)."""
    for name in ("take", "meshes"):
        shutil.copytree(recorded["root"] / name, folder / name)
    shutil.copy(recorded["root"] / "rig.yml", folder / "rig.yml")
    return ["take", "--rig", "rig.yml", "--meshes", "meshes/head_####.obj"]


def session_bytes(folder):
    """Every file of a session folder but the chunk records, by relative path."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in Path(folder).rglob("*")
            if p.is_file() and "chunks" not in p.relative_to(folder).parts}


def one_process(folder, common, out, check=True):
    return perfuse("session", "from-take", *common, "--uv-size", 32, "--out-dir", out, cwd=folder, check=check)


def test_from_take_on_two_workers_matches_one_process(cluster, recorded, tmp_path):
    """Chunks of 3 frame groups on two workers, then the merge: exit 0, every chunk record there, the
    merge done after the last chunk, and the session the one-process run's bytes."""
    common = copy_take(recorded, tmp_path)
    result = run_farm("--scheduler", cluster.address, "--frames", recorded["frames"], "--chunk", 3, "--json",
                      "from-take", *common, "--out-dir", "farm", "--", "--uv-size", 32, cwd=tmp_path)
    assert result.returncode == 0, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    groups = len(recorded["ids"])
    chunk_ranges = [(a, min(a + 2, groups - 1)) for a in range(0, groups, 3)]
    assert [(t["first"], t["last"]) for t in report["tasks"] if not t["merge"]] == chunk_ranges
    assert report["merge"] == "done" and report["written"] == groups and report["failed_frames"] == []
    records = sorted(p.name for p in (tmp_path / "farm" / "chunks").iterdir())
    assert records == [f"from_take_{a:04d}-{b:04d}.json" for a, b in chunk_ranges]
    one_process(tmp_path, common, "one")
    expected = session_bytes(tmp_path / "one")
    assert "perfuse_session.json" in expected and "previews/contact_sheet.png" in expected
    assert sum(name.startswith("images/") for name in expected) == 2 * groups
    assert session_bytes(tmp_path / "farm") == expected


def test_a_killed_workers_chunk_is_retried_and_the_merge_matches(recorded, tmp_path):
    """One frame group per task; worker1 is SIGKILLed after two tasks finished. The tasks it held run on
    worker0, the summary names them, the merge runs once every chunk is done, and the session is the
    one-process run's bytes."""
    common = copy_take(recorded, tmp_path)
    with DaskCluster(tmp_path / "cluster", workers=2) as cluster:
        batch = subprocess.Popen(
            farm_command("--scheduler", cluster.address, "--frames", recorded["frames"], "--chunk", 1,
                         "from-take", *common, "--out-dir", "farm", "--", "--uv-size", 32),
            cwd=tmp_path, env=dict(os.environ, SOURCE_DATE_EPOCH=EPOCH), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True)
        lines = []
        for line in batch.stderr:
            lines.append(line)
            if len([l for l in lines if " done on " in l]) == 2:
                cluster.kill("worker1")
                break
        stderr = "".join(lines) + batch.stderr.read()
        stdout = batch.stdout.read()
        assert batch.wait(timeout=240) == 0, (stdout, stderr)
        lost, survivor = cluster.addresses["worker1"], cluster.addresses["worker0"]
    retried = [line for line in stdout.splitlines() if f"worker {lost} lost while it held the task" in line]
    assert retried and all(f"done on {survivor}" in line for line in retried), stdout
    assert f"merged on {survivor}" in stdout.splitlines()[0], stdout
    counts = re.search(r"(\d+) written, (\d+) skipped, 0 failed", stdout)
    assert counts and int(counts[1]) + int(counts[2]) == len(recorded["ids"]), stdout
    one_process(tmp_path, common, "one")
    assert session_bytes(tmp_path / "farm") == session_bytes(tmp_path / "one")


def test_a_failing_chunk_is_named_and_the_merge_does_not_run(cluster, recorded, tmp_path):
    """Frame group 4's raw frame of camera R truncated; chunks of 3, --retries 1. The 3-5 chunk fails on
    both attempts (its record lists the failed raw frame, so the retry runs it again), the report names it
    with the verb's error, the merge is not run and no manifest or contact sheet is written. With the raw
    frame restored, a rerun skips the finished chunks (records untouched), reruns 3-5 and merges: the
    one-process bytes."""
    common = copy_take(recorded, tmp_path)
    raw = tmp_path / "take" / recorded["manifest"]["frames"][4]["cameras"]["fake_R"]["image"]
    intact = raw.read_bytes()
    raw.write_bytes(intact[:100])
    farm_args = ["--scheduler", cluster.address, "--frames", recorded["frames"], "--chunk", 3, "--retries", 1,
                 "--json", "from-take", *common, "--out-dir", "farm", "--", "--uv-size", 32]
    result = run_farm(*farm_args, cwd=tmp_path)
    assert result.returncode == 1, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    assert report["merge"] == "not run" and report["failed_frames"] == [3, 4, 5], report
    failed = [t for t in report["tasks"] if t["state"] == "failed"]
    assert [(t["first"], t["last"]) for t in failed] == [(3, 5)]
    error = failed[0]["error"]
    assert "perfuse exited 1" in error and "could not be developed" in error, error
    assert len(failed[0]["failed_attempts"]) == 2  # --retries 1: the retry ran the verb again
    merge = next(t for t in report["tasks"] if t["merge"])
    assert merge["state"] == "not run" and "frames 3-5 failed" in merge["error"], merge
    assert not any(t["state"] == "split" for t in report["tasks"])
    assert not (tmp_path / "farm" / "perfuse_session.json").exists()
    assert not (tmp_path / "farm" / "previews" / "contact_sheet.png").exists()
    text = run_farm(*[a for a in farm_args if a != "--json"], cwd=tmp_path)
    assert text.returncode == 1 and "merge not run: frames 3-5 failed" in text.stdout, text.stdout

    raw.write_bytes(intact)
    records = tmp_path / "farm" / "chunks"
    stamps = {p.name: p.stat().st_mtime_ns for p in records.iterdir() if p.name != "from_take_0003-0005.json"}
    rerun = run_farm(*farm_args, cwd=tmp_path)
    assert rerun.returncode == 0, (rerun.stdout, rerun.stderr)
    report = json.loads(rerun.stdout)
    assert report["merge"] == "done" and report["written"] == 3 and report["skipped"] == len(recorded["ids"]) - 3
    assert stamps == {name: (records / name).stat().st_mtime_ns for name in stamps}
    one_process(tmp_path, common, "one")
    assert session_bytes(tmp_path / "farm") == session_bytes(tmp_path / "one")


def test_from_take_options_the_farm_sets_are_refused():
    from perfuse import farm
    from perfuse.farm import kinds
    with pytest.raises(farm.FarmError, match="--chunk, --merge, --frames and --out-dir"):
        farm.run_batch(farm.Batch("from-take", {"take": "t", "rig": "r", "meshes": "m", "out_dir": "o",
                                                "extra": ["--frames", "1-3"]}, [1]))
    assert kinds.frame_list_text([0, 1, 2, 5, 7, 8]) == "0-2,5,7-8"
    assert kinds.from_take_record({"out_dir": "S"}, 3, 12) == "S/chunks/from_take_0003-0012.json"
