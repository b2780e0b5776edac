"""`perfuse capture` end to end with Aravis' simulated cameras: in-process (fake:SERIAL) and, over the
loopback network, the GigE Vision simulator arv-fake-gv-camera-0.8 on 127.0.0.1 only.

Independent expectations: the simulators number their frames themselves (consecutive 16-bit ids, 0
skipped) and fill Mono8 frames with the ramp (x + y + frame id) mod 255; the TIFFs are parsed here with
struct, not with Perfuse.

Environment (set by ctest): PERFUSE_CLI (the built command).
"""
import csv
import json
import os
import shutil
import signal
import subprocess
import time

import pytest

from cli_helpers import read_tiff

CLI = os.environ.get("PERFUSE_CLI", "build/bin/perfuse")
GV_SIMULATOR = shutil.which("arv-fake-gv-camera-0.8")


def perfuse(*args, check_rc=None, timeout=60):
    result = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL,
                            timeout=timeout)
    if check_rc is not None:
        assert result.returncode == check_rc, (result.returncode, result.stdout, result.stderr)
    return result


def expect_ramp(path, frame_id):
    width, height, samples, description = read_tiff(path)
    assert description["frame_id"] == frame_id
    for y in range(0, height, max(1, height // 4)):
        for x in range(0, width, max(1, width // 8)):
            assert samples[y * width + x] == (x + y + frame_id) % 255, (path, x, y)


def next_id(frame_id):
    return 1 if frame_id == 0xFFFF else frame_id + 1


def index_rows(folder, camera):
    with open(folder / camera / "index.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_list_finds_the_simulated_camera():
    cameras = json.loads(perfuse("capture", "list", "--fake-interface", "--json", check_rc=0).stdout)
    assert any(c["id"] == "Fake_1" and c["protocol"] == "Fake" for c in cameras), cameras


def test_record_two_in_process_cameras(tmp_path):
    out = tmp_path / "take"
    # 5 fps: a period (200 ms) well above the arrival jitter of a loaded CI host (seen up to 50 ms).
    result = perfuse("capture", "record", "--camera", "fake:L", "--camera", "fake:R", "--frames", 20, "--fps", 5,
                     "--region", "0,0,40,10", "--pixel-format", "Mono8", "--out-dir", out, "--json", check_rc=0)
    report = json.loads(result.stdout)
    assert report["summary"]["frames_written"] == 40
    assert report["summary"]["frames_lost"] == 0
    manifest = json.loads((out / "session.json").read_text())
    assert manifest["schema"] == "perfuse.capture.session" and manifest["schema_version"] == 1
    assert [c["name"] for c in manifest["cameras"]] == ["fake_L", "fake_R"]
    # The fake cameras share one trigger clock and number its ticks alike, but one may start a tick
    # after the other (on a loaded machine): the groups are then the union of the ticks recorded.
    ticks = {name: {e["frame_id"] for g in manifest["frames"] for n, e in (g["cameras"] or {}).items()
                    if e is not None and n == name and e.get("image")}
             for name in ("fake_L", "fake_R")}
    assert all(len(t) == 20 for t in ticks.values()), ticks
    assert len(manifest["frames"]) == len(ticks["fake_L"] | ticks["fake_R"])
    for group in manifest["frames"]:
        ids = {entry["frame_id"] for entry in group["cameras"].values() if entry is not None and entry.get("image")}
        assert len(ids) == 1  # one trigger per group
        for entry in group["cameras"].values():
            expect_ramp(out / entry["image"], entry["frame_id"])
    rows = index_rows(out, "fake_L")
    assert len(rows) == 20 and all(r["status"] == "written" for r in rows)


def test_bad_input_is_named(tmp_path):
    unknown = perfuse("capture", "record", "--camera", "nope", "--frames", 1, "--out-dir", tmp_path / "x",
                      "--fake-interface", check_rc=1)
    assert "unknown camera nope" in unknown.stderr and "Fake_1" in unknown.stderr
    twice = perfuse("capture", "record", "--camera", "fake:A", "--camera", "fake:A", "--frames", 1, "--out-dir",
                    tmp_path / "y", check_rc=1)
    assert "given twice" in twice.stderr
    pixel = perfuse("capture", "record", "--camera", "fake:A", "--frames", 1, "--pixel-format", "RGB8", "--out-dir",
                    tmp_path / "z", check_rc=1)
    assert "--pixel-format RGB8 is not supported" in pixel.stderr and "Mono16" in pixel.stderr
    region = perfuse("capture", "record", "--camera", "fake:A", "--frames", 1, "--region", "0,0,9000,10",
                     "--out-dir", tmp_path / "w", check_rc=1)
    assert "the sensor is 2048 x 2048" in region.stderr
    perfuse("capture", "record", "--camera", "fake:A", "--out-dir", tmp_path / "v", check_rc=2)  # no length
    perfuse("capture", "record", "--camera", "fake:A", "--frames", 2, "--seconds", 1, "--out-dir", tmp_path / "u",
            check_rc=2)


def test_sigint_stops_cleanly_and_keeps_what_was_recorded(tmp_path):
    out = tmp_path / "interrupted"
    process = subprocess.Popen([CLI, "-q", "capture", "record", "--camera", "fake:S", "--seconds", "60", "--fps", "20",
                                "--region", "0,0,16,4", "--pixel-format", "Mono8", "--out-dir", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Interrupt once frames are on disk (on a loaded host start-up alone can take seconds).
        deadline = time.monotonic() + 30
        while not list((out / "fake_S").glob("*.tif")) and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.1)
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, (stdout, stderr)
    manifest = json.loads((out / "session.json").read_text())
    assert manifest["summary"]["stop_reason"] == "stopped"
    rows = index_rows(out, "fake_S")
    written = [r for r in rows if r["status"] == "written"]
    assert len(written) == manifest["summary"]["frames_written"] > 0
    assert len(list((out / "fake_S").glob("*.tif"))) == len(written)
    for row in written[:3]:
        expect_ramp(out / row["image"], int(row["frame_id"]))


def test_dark_series_writes_a_sidecar(tmp_path):
    out = tmp_path / "dark"
    perfuse("-q", "capture", "dark", "--camera", "fake:D", "--frames", 4, "--fps", 20, "--region", "0,0,16,4",
            "--pixel-format", "Mono16", "--out-dir", out, check_rc=0)
    manifest = json.loads((out / "session.json").read_text())
    assert manifest["kind"] == "dark"
    with open(out / "dark_series.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    assert all((out / r["image"]).exists() for r in rows)


def test_dark_fit_reads_the_series_capture_dark_writes(tmp_path):
    """`dark fit --series` on a recorded dark series equals `dark fit FRAMES --temperatures`, value for value.
    The fake camera reports no temperature, so the test writes temperatures into the sidecar."""
    out = tmp_path / "dark01"
    perfuse("-q", "capture", "dark", "--camera", "fake:D", "--frames", 3, "--fps", 20, "--region", "0,0,16,4",
            "--pixel-format", "Mono16", "--out-dir", out, check_rc=0)
    series = out / "dark_series.csv"
    empty = perfuse("-q", "dark", "fit", "--series", series, "--out", tmp_path / "none.exr", check_rc=1)
    assert "fake_D/frame_000000.tif has no sensor temperature" in empty.stderr, empty.stderr
    with open(series, newline="") as f:
        rows = list(csv.DictReader(f))
    for row, t in zip(rows, (30, 35, 41)):
        row["temperature_c"] = t
    with open(series, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    perfuse("-q", "dark", "fit", "--series", series, "--out", tmp_path / "series.exr", check_rc=0)
    perfuse("-q", "dark", "fit", *[out / r["image"] for r in rows], "--temperatures", "30,35,41", "--out",
            tmp_path / "frames.exr", check_rc=0)
    import perfuse as pf

    def values(path):
        m = pf.load(str(path))
        return list(m.channel_names), m.array.tolist()
    assert values(tmp_path / "series.exr") == values(tmp_path / "frames.exr")
    # Two cameras in one series: choose one.
    with open(series, "a", newline="") as f:
        f.write(f"other,{rows[0]['image']},30,10000,0\n")
    both = perfuse("-q", "dark", "fit", "--series", series, "--out", tmp_path / "both.exr", check_rc=1)
    assert "holds 2 cameras: fake_D (3 frames), other (1 frames); choose one with --camera" in both.stderr
    perfuse("-q", "dark", "fit", "--series", series, "--camera", "fake_D", "--out", tmp_path / "one.exr", check_rc=0)
    assert values(tmp_path / "one.exr") == values(tmp_path / "frames.exr")


@pytest.mark.skipif(GV_SIMULATOR is None, reason="aravis-tools (arv-fake-gv-camera-0.8) is not installed")
@pytest.mark.parametrize("lost_per_thousand", [0, 30])
def test_gige_vision_simulator_on_loopback(tmp_path, lost_per_thousand):
    serial = f"PF{os.getpid() % 10000}{lost_per_thousand}"
    # 127.0.0.1 only, bounded in time: the simulator stops by itself after 90 s at the latest.
    simulator = subprocess.Popen(["timeout", "90", GV_SIMULATOR, "-i", "127.0.0.1", "-s", serial,
                                  "-r", str(lost_per_thousand)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = tmp_path / "gige"
        # Wait until discovery sees it: on a loaded CI host the simulator can take seconds to answer.
        deadline = time.monotonic() + 30
        while True:
            listed = json.loads(perfuse("capture", "list", "--json", check_rc=0).stdout)
            if any(c["serial"] == serial for c in listed):
                break
            assert time.monotonic() < deadline, f"the GigE Vision simulator {serial} was not discovered in 30 s"
            time.sleep(0.25)
        result = perfuse("capture", "record", "--camera", serial, "--no-packet-socket", "--frames", 30, "--fps", 10,
                         "--trigger", "free", "--region", "0,0,320,64", "--pixel-format", "Mono8", "--out-dir", out,
                         "--json", timeout=60)
        assert result.returncode in (0, 1), result.stderr
        assert (out / "session.json").exists(), result.stderr
        manifest = json.loads((out / "session.json").read_text())
        camera = manifest["cameras"][0]
        assert camera["address"] == "127.0.0.1"
        rows = index_rows(out, camera["name"])
        # Every frame the simulator numbered is in the index exactly once: written or lost with a reason.
        # Rows without an id (frames that arrived broken with their leader packet, and id, lost; ids that
        # never arrived) sit in the gap of ids they stand for: one row per missing id.
        previous, pending = None, 0
        for row in rows:
            if not row["frame_id"]:
                assert row["status"] == "lost"
                pending += 1
                continue
            frame_id = int(row["frame_id"])
            if previous is not None:
                gap = (frame_id - previous) % 0xFFFF if frame_id < previous else frame_id - previous
                assert gap == 1 + pending, (previous, frame_id, pending)
            previous, pending = frame_id, 0
        assert len(rows) == camera["frames_produced"] == camera["frames_written"] + camera["frames_lost"]
        assert len(rows) >= 30
        for row in rows:
            if row["status"] == "written":
                expect_ramp(out / row["image"], int(row["frame_id"]))
            else:
                assert row["reason"] == "network", row
        # Aravis' own transport statistics agree with what the index says arrived.
        assert camera["transport"]["completed"] >= sum(r["status"] == "written" for r in rows)
        assert (result.returncode == 0) == (camera["frames_lost"] == 0)
        if lost_per_thousand == 0:
            assert camera["frames_lost"] == 0
    finally:
        simulator.send_signal(signal.SIGTERM)
        try:
            simulator.wait(timeout=10)
        except subprocess.TimeoutExpired:
            simulator.kill()
            simulator.wait()
