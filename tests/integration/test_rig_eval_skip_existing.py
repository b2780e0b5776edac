"""`perfuse rig eval --skip-existing` (reruns and farm retries) and SOURCE_DATE_EPOCH (reproducible files).

Independent expectations: the files a plain run writes (byte for byte), their modification times (a
skipped frame is not touched), the counts the verb prints, and the DateTime oiiotool reads back.

Environment (set by ctest): PERFUSE_CLI (the built command), PERFUSE_OIIOTOOL (Debian's oiiotool).
"""
import os
import re
import subprocess
import time

import pytest

from cli_helpers import CLI, oiiotool, perfuse  # noqa: F401

EPOCH = "1765500000"  # 2025-12-12 00:40:00 UTC


def perfuse_at(epoch, *args):
    env = dict(os.environ, SOURCE_DATE_EPOCH=epoch) if epoch is not None else \
        {k: v for k, v in os.environ.items() if k != "SOURCE_DATE_EPOCH"}
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL,
                          env=env)


@pytest.fixture
def rig_and_curve(tmp_path):
    for name, mean, seed in (("H", 0.05, 7), ("M", 0.12, 3), ("Hj", 0.04, 7), ("Ha", 0.08, 7)):
        oiiotool("--pattern", f"noise:type=gaussian:mean={mean}:stddev=0.005:seed={seed}", "40x30", "1",
                 "-d", "float", "-o", tmp_path / f"{name}.exr")
    rig = tmp_path / "face.perfuse"
    perfuse("rig", "build", "--neutral", tmp_path / "H.exr", "--melanin", tmp_path / "M.exr", "--expression",
            f"joy={tmp_path / 'Hj.exr'}", "--expression", f"anger={tmp_path / 'Ha.exr'}", "--radius", 4,
            "--out", rig, check_rc=0)
    curve = tmp_path / "curve.csv"
    curve.write_text("frame,joy,anger\n1,0,0\n6,0.6,0.4\n")
    return rig, curve


def test_skip_existing_writes_only_missing_frames(tmp_path, rig_and_curve):
    rig, curve = rig_and_curve
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    perfuse_at(EPOCH, "-q", "rig", "eval", rig, "--curve", curve, "--frames", "1-6", "--out", tmp_path / "a/H.%04d.exr")
    perfuse_at(EPOCH, "-q", "rig", "eval", rig, "--curve", curve, "--frames", "2-3", "--out", tmp_path / "b/H.%04d.exr")
    before = {f: (tmp_path / f"b/H.{f:04d}.exr").stat().st_mtime_ns for f in (2, 3)}
    time.sleep(0.01)
    result = perfuse_at(EPOCH, "-q", "rig", "eval", rig, "--curve", curve, "--frames", "1-6", "--out",
                        tmp_path / "b/H.%04d.exr", "--skip-existing")
    assert result.returncode == 0, result.stderr
    assert re.search(r"H\.%04d\.exr: 4 written, 2 skipped \(already there\)", result.stdout), result.stdout
    assert before == {f: (tmp_path / f"b/H.{f:04d}.exr").stat().st_mtime_ns for f in (2, 3)}
    for frame in range(1, 7):
        assert (tmp_path / f"a/H.{frame:04d}.exr").read_bytes() == (tmp_path / f"b/H.{frame:04d}.exr").read_bytes()
    # All there: nothing written, exit 0.
    again = perfuse_at(EPOCH, "-q", "rig", "eval", rig, "--curve", curve, "--frames", "1-6", "--out",
                       tmp_path / "b/H.%04d.exr", "--skip-existing")
    assert again.returncode == 0 and "0 written, 6 skipped" in again.stdout, (again.stdout, again.stderr)
    # Without the flag an existing output is still an error naming it and both ways out.
    plain = perfuse_at(EPOCH, "rig", "eval", rig, "--curve", curve, "--frames", "1-6", "--out",
                       tmp_path / "b/H.%04d.exr")
    assert plain.returncode == 1 and "H.0001.exr already exists (and 5 more outputs of this run)" in plain.stderr and \
        "--overwrite" in plain.stderr and "--skip-existing" in plain.stderr, plain.stderr
    # --skip-existing and --overwrite contradict each other: a usage error.
    both = perfuse_at(EPOCH, "rig", "eval", rig, "--curve", curve, "--out", tmp_path / "b/H.%04d.exr",
                      "--skip-existing", "--overwrite")
    assert both.returncode == 2 and "--overwrite excludes --skip-existing" in both.stderr, both.stderr


def test_source_date_epoch_makes_outputs_reproducible(tmp_path, rig_and_curve):
    rig, curve = rig_and_curve
    perfuse_at(EPOCH, "rig", "eval", rig, "--weights", "joy=0.3", "--out", tmp_path / "x.exr")
    time.sleep(1.1)  # OpenImageIO's own stamp has one-second resolution
    perfuse_at(EPOCH, "rig", "eval", rig, "--weights", "joy=0.3", "--out", tmp_path / "y.exr")
    assert (tmp_path / "x.exr").read_bytes() == (tmp_path / "y.exr").read_bytes()
    assert 'DateTime: "2025:12:12 00:40:00"' in oiiotool("--info", "-v", tmp_path / "x.exr")
    bad = perfuse_at("soon", "rig", "eval", rig, "--weights", "joy=0.3", "--out", tmp_path / "z.exr")
    assert bad.returncode == 1 and 'SOURCE_DATE_EPOCH is "soon"' in bad.stderr, bad.stderr
    assert not (tmp_path / "z.exr").exists()
