"""`perfuse session from-take` end to end: a take recorded with two in-process Aravis fake cameras
(fake:SERIAL, BayerRG8) made into a session, validated and projected.

Independent expectations: the developed pixels against the raw data numbers parsed here from the TIFFs
with struct (not with Perfuse) and demosaiced here by hand; the take's own files byte for byte unchanged.
The rig and head mesh come from `session simulate --rig opencv` (cameras that see the head), renamed.

Environment (set by ctest): PERFUSE_CLI (the built command), PYTHONPATH with the perfuse binding.
"""
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import perfuse as pf
from cli_helpers import oiiotool, perfuse, read_tiff

PROGRESS = re.compile(r"^progress: (\d+)/(\d+) frame (\d+) (written|skipped) ([\d.]+) s$")
WIDTH, HEIGHT = 40, 30


def read_raw(path):
    """(width, height, data numbers as a numpy array [y, x]) of a recorder frame."""
    width, height, samples, _ = read_tiff(path)
    return width, height, np.array(samples, dtype=np.float64).reshape(height, width)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A take of two fake cameras, a matching OpenCV rig (rig_L, rig_R: names holding the serials) and a
    head mesh per frame id."""
    root = tmp_path_factory.mktemp("take")
    take = root / "take"
    perfuse("capture", "record", "--camera", "fake:L", "--camera", "fake:R", "--frames", 4, "--fps", 5,
            "--region", f"0,0,{WIDTH},{HEIGHT}", "--pixel-format", "BayerRG8", "--out-dir", take, check_rc=0,
            timeout=120)
    simulated = root / "simulated"
    perfuse("session", "simulate", "--out-dir", simulated, "--frames", 1, "--cameras", 2, "--image-size",
            f"{WIDTH}x{HEIGHT}", "--uv-size", 32, "--rig", "opencv", check_rc=0)
    rig_text = (simulated / "rig.yml").read_text()
    rig = root / "rig.yml"
    rig.write_text(rig_text.replace("cam0", "rig_L").replace("cam1", "rig_R"))
    wrong_rig = root / "wrong_rig.yml"
    wrong_rig.write_text(rig_text)  # cam0, cam1: neither the recorder's names nor its serials
    meshes = root / "meshes"
    meshes.mkdir()
    mesh = json.loads((simulated / "perfuse_session.json").read_text())["frames"][0]["mesh"]
    for frame in range(12):
        shutil.copy(simulated / mesh, meshes / f"head_{frame:04d}.obj")
    manifest = json.loads((take / "session.json").read_text())
    # Groups with a written frame from both cameras (on a loaded host one camera may start a tick late).
    complete = [g["index"] for g in manifest["frames"]
                if all((g["cameras"].get(c) or {}).get("image") for c in ("fake_L", "fake_R"))]
    assert complete, manifest["frames"]
    return {"root": root, "take": take, "rig": rig, "wrong_rig": wrong_rig, "meshes": meshes / "head_####.obj",
            "manifest": manifest, "complete": complete}


def take_bytes(take):
    return {str(p.relative_to(take)): p.read_bytes() for p in take.rglob("*")
            if p.is_file() and (p.name == "session.json" or p.parent.name.startswith("fake_"))}


def test_from_take_develops_validates_and_projects(recorded, tmp_path):
    take, manifest = recorded["take"], recorded["manifest"]
    before = take_bytes(take)
    frames = ",".join(map(str, recorded["complete"]))
    result = perfuse("session", "from-take", take, "--rig", recorded["rig"], "--meshes", recorded["meshes"],
                     "--frames", frames, "--uv-size", 32, "--json", check_rc=0)
    summary = json.loads(result.stdout)
    assert summary["cameras"] == {"fake_L": "rig_L", "fake_R": "rig_R"}  # matched by serial
    assert summary["frames"] == len(recorded["complete"])
    assert summary["images_written"] == 2 * len(recorded["complete"])
    assert summary["skipped_frames"] == [] and summary["missing_views"] == []
    # The contact sheet: both cameras' first frames, 240 px high (40 x 30 → 320 x 240), a 4-px gap at the
    # dark grey the sheet is filled with (0.1 of full scale), and the 99.5th percentile of the values at white.
    assert summary["contact_sheet"] == str(take / "previews" / "contact_sheet.png")
    sheet = pf.load(summary["contact_sheet"]).array  # (3, height, width), 0..1
    assert sheet.shape == (3, 240 + 18, 2 * 320 + 4)
    assert np.all(np.abs(sheet[:, :240, 320:324] - 26 / 255) < 1e-6)
    views = sheet[:, :240]
    assert views.max() == 1.0 and views[:, :, :320].mean() > 0.1 and views[:, :, 324:].mean() > 0.1
    # Under each view its camera's name, centred, in the plots' 3 x 5 font at 2x (each lit font cell is
    # 2 x 2 pixels): "RIG_L" lights 10 + 9 + 11 + 3 + 7 cells, "RIG_R" 10 + 9 + 11 + 3 + 10; the rest of the
    # band is the gap's grey.
    band = sheet[0, 240:]
    lit = np.abs(band - 230 / 255) < 1e-6
    assert np.all(lit | (np.abs(band - 26 / 255) < 1e-6))
    assert lit[:, :320].sum() == 4 * 40 and lit[:, 324:].sum() == 4 * 43
    columns = np.nonzero(lit[:, :320].any(axis=0))[0]
    assert columns.min() == (320 - 5 * 8) // 2 and columns.max() <= (320 - 5 * 8) // 2 + 4 * 8 + 5
    lines = [PROGRESS.match(line).groups() for line in result.stderr.splitlines() if line.startswith("progress:")]
    assert [(int(f), s) for _, _, f, s, _ in lines] == [(f, "written") for f in recorded["complete"]]
    assert take_bytes(take) == before  # the raw frames, index and session.json are never modified

    session = json.loads((take / "perfuse_session.json").read_text())
    assert session["schema"] == "perfuse.session" and session["uv_resolution"] == [32, 32]
    assert session["camera_rig"] == {"format": "opencv", "path": "rig/rig.yml"}
    first = recorded["complete"][0]
    assert session["frames"][0] == {"id": first, "mesh": f"meshes/{first:04d}.obj",
                                    "images": {"rig_L": f"images/rig_L/{first:04d}.exr",
                                               "rig_R": f"images/rig_R/{first:04d}.exr"}}

    # A developed pixel against the raw data numbers: BayerRG8, so R at (even, even), 1 = 255 DN.
    raw_path = take / manifest["frames"][first]["cameras"]["fake_L"]["image"]
    width, height, dn = read_raw(raw_path)
    assert (width, height) == (WIDTH, HEIGHT)
    developed = pf.load(str(take / "images" / "rig_L" / f"{first:04d}.exr"))
    assert list(developed.channel_names) == ["R", "G", "B"]
    rgb = developed.array  # (channels, height, width)
    x, y = 6, 4  # an R site in the interior
    assert rgb[0, y, x] == np.float32(dn[y, x] / 255)
    assert rgb[1, y, x] == np.float32((dn[y - 1, x] + dn[y + 1, x] + dn[y, x - 1] + dn[y, x + 1]) / 4 / 255)
    assert rgb[2, y, x] == np.float32(
        (dn[y - 1, x - 1] + dn[y - 1, x + 1] + dn[y + 1, x - 1] + dn[y + 1, x + 1]) / 4 / 255)
    x, y = 7, 4  # a G site on an R row: R left and right, B above and below
    assert rgb[1, y, x] == np.float32(dn[y, x] / 255)
    assert rgb[0, y, x] == np.float32((dn[y, x - 1] + dn[y, x + 1]) / 2 / 255)
    assert rgb[2, y, x] == np.float32((dn[y - 1, x] + dn[y + 1, x]) / 2 / 255)
    # Over the whole interior, every R site equals its data number / 255.
    np.testing.assert_array_equal(rgb[0, 2:-2:2, 2:-2:2], (dn[2:-2:2, 2:-2:2] / 255).astype(np.float32))

    perfuse("session", "validate", take, check_rc=0)
    out = tmp_path / "uv"
    projected = perfuse("session", "project", take, "--frames", first, "--out-dir", out, check_rc=0)
    assert f"frame {first} written" in projected.stdout
    frame = pf.load(str(out / f"frame_{first:04d}.exr"))
    views = frame.array[frame.channel_names.index("views")]
    assert views.max() >= 1  # the cameras see the head

    # Again without --overwrite: refused, naming the manifest; with it, written again.
    again = perfuse("session", "from-take", take, "--rig", recorded["rig"], "--meshes", recorded["meshes"],
                    "--frames", frames, check_rc=1)
    assert str(take / "perfuse_session.json") in again.stderr and "--overwrite" in again.stderr
    perfuse("session", "from-take", take, "--rig", recorded["rig"], "--meshes", recorded["meshes"], "--frames",
            frames, "--uv-size", 32, "--overwrite", check_rc=0)
    assert take_bytes(take) == before


def test_lost_frames_are_left_out_and_listed(recorded, tmp_path):
    if len(recorded["complete"]) < 2:
        pytest.skip("the take has fewer than two complete frame groups to edit")
    take = tmp_path / "take"
    # The raw take only (another test may have made the module's take a session already).
    shutil.copytree(recorded["take"], take, ignore=shutil.ignore_patterns("perfuse_session.json", "images", "meshes",
                                                                          "rig", "previews"))
    doc = json.loads((take / "session.json").read_text())
    partial, lost = recorded["complete"][0], recorded["complete"][-1]
    doc["frames"][partial]["cameras"]["fake_R"].update(image=None, lost="buffer_full")  # one camera lost
    for entry in doc["frames"][lost]["cameras"].values():  # every camera lost
        entry.update(image=None, lost="network")
    (take / "session.json").write_text(json.dumps(doc))
    out = tmp_path / "session"
    result = perfuse("session", "from-take", take, "--rig", recorded["rig"], "--meshes", recorded["meshes"],
                     "--out-dir", out, "--uv-size", 32, "--json", check_rc=0)
    summary = json.loads(result.stdout)
    assert {"frame": partial, "cameras": ["fake_R"]} in summary["missing_views"]
    assert lost in summary["skipped_frames"]
    assert f"frame {lost} skipped" in result.stderr
    session = json.loads((out / "perfuse_session.json").read_text())
    ids = [f["id"] for f in session["frames"]]
    assert lost not in ids and len(ids) == len(doc["frames"]) - len(summary["skipped_frames"])
    assert list(next(f for f in session["frames"] if f["id"] == partial)["images"]) == ["rig_L"]
    # validate lists the lost view as a problem, or with --allow-missing-views as allowed.
    check = perfuse("session", "validate", out, check_rc=1)
    assert f"frame {partial}: camera rig_R: no image for this camera in the manifest" in check.stdout
    allowed = json.loads(perfuse("session", "validate", out, "--allow-missing-views", "--json", check_rc=0).stdout)
    assert allowed["missing_views"] == [{"frame": partial, "camera": "rig_R"}] and allowed["valid"]
    perfuse("session", "project", out, "--frames", partial, "--out-dir", tmp_path / "uv", "--allow-missing-views",
            check_rc=0)
    # The take folder got nothing: the session went to --out-dir.
    assert not (take / "perfuse_session.json").exists() and not (take / "images").exists()


def test_a_truncated_raw_frame_is_left_out_reported_and_fails_the_run(recorded, tmp_path):
    """Bad input on disk: one raw TIFF the recorder listed as written is cut short. The view is left out of
    its frame (like a lost one), every other frame is developed, the summary names the frame, camera and
    file, and the exit code is 1."""
    take = tmp_path / "take"
    shutil.copytree(recorded["take"], take, ignore=shutil.ignore_patterns("perfuse_session.json", "images", "meshes",
                                                                          "rig", "previews"))
    bad = recorded["complete"][0]
    raw = take / recorded["manifest"]["frames"][bad]["cameras"]["fake_R"]["image"]
    raw.write_bytes(raw.read_bytes()[:100])
    frames = ",".join(map(str, recorded["complete"]))
    result = perfuse("session", "from-take", take, "--rig", recorded["rig"], "--meshes", recorded["meshes"],
                     "--frames", frames, "--uv-size", 32, "--json", check_rc=1)
    summary = json.loads(result.stdout)
    [failed] = summary["failed_views"]
    assert failed["frame"] == bad and failed["camera"] == "fake_R" and raw.name in failed["error"]
    assert summary["images_written"] == 2 * len(recorded["complete"]) - 1
    assert "1 raw frame(s) could not be developed" in result.stderr
    session = json.loads((take / "perfuse_session.json").read_text())
    assert list(next(f for f in session["frames"] if f["id"] == bad)["images"]) == ["rig_L"]
    assert len(session["frames"]) == len(recorded["complete"])
    assert not (take / "images" / "rig_R" / f"{bad:04d}.exr").exists()


def test_dark_model_is_subtracted(recorded, tmp_path):
    # A dark series of the same region; without temperatures (the fake camera has none), one level: the
    # model's scale is zero, so frames without a temperature can be developed.
    dark_take = tmp_path / "dark"
    perfuse("capture", "dark", "--camera", "fake:L", "--frames", 2, "--fps", 5, "--region", f"0,0,{WIDTH},{HEIGHT}",
            "--pixel-format", "BayerRG8", "--out-dir", dark_take, check_rc=0, timeout=120)
    frames = sorted((dark_take / "fake_L").glob("*.tif"))
    model = tmp_path / "dark.exr"
    perfuse("dark", "fit", *frames, "--temperatures", ",".join(["30"] * len(frames)), "--out", model, check_rc=0)
    bias = pf.load(str(model)).array[1]  # (scale, bias) in DN / 65535
    out = tmp_path / "session"
    first = recorded["complete"][0]
    perfuse("session", "from-take", recorded["take"], "--rig", recorded["rig"], "--meshes", recorded["meshes"],
            "--out-dir", out, "--frames", first, "--dark", f"fake_L={model}", "--uv-size", 32, check_rc=0)
    _, _, dn = read_raw(recorded["take"] / recorded["manifest"]["frames"][first]["cameras"]["fake_L"]["image"])
    red = pf.load(str(out / "images" / "rig_L" / f"{first:04d}.exr")).array[0]
    expected = np.maximum(dn / 65535 - bias, 0) * 65535 / 255
    np.testing.assert_allclose(red[2:-2:2, 2:-2:2], expected[2:-2:2, 2:-2:2], atol=1e-5)
    # The dark series itself is refused as a take.
    refused = perfuse("session", "from-take", dark_take, "--rig", recorded["rig"], "--meshes", recorded["meshes"],
                      "--out-dir", tmp_path / "x", check_rc=1)
    assert "dark series" in refused.stderr and "perfuse dark fit" in refused.stderr


def test_calibration_and_lut_are_copied_in(recorded, tmp_path):
    calibration = tmp_path / "camera.json"
    calibration.write_text('{"stand-in": true}\n')
    lut = tmp_path / "skin_lut.exr"
    shutil.copy(recorded["take"] / recorded["manifest"]["frames"][0]["cameras"]["fake_L"]["image"], lut)  # any file
    out = tmp_path / "session"
    perfuse("session", "from-take", recorded["take"], "--rig", recorded["rig"], "--meshes", recorded["meshes"],
            "--out-dir", out, "--frames", recorded["complete"][0], "--calibration", calibration, "--lut", lut,
            "--uv-size", "48x24", check_rc=0)
    doc = json.loads((out / "perfuse_session.json").read_text())
    assert doc["calibration"] == "calibration/camera.json" and doc["lookup_table"] == "lookup_table/skin_lut.exr"
    assert doc["uv_resolution"] == [48, 24]
    assert (out / doc["calibration"]).read_bytes() == calibration.read_bytes()
    assert (out / doc["lookup_table"]).read_bytes() == lut.read_bytes()
    perfuse("session", "validate", out, check_rc=0)


def test_unmatched_cameras_list_both_sets(recorded, tmp_path):
    result = perfuse("session", "from-take", recorded["take"], "--rig", recorded["wrong_rig"], "--meshes",
                     recorded["meshes"], "--out-dir", tmp_path / "s", check_rc=1)
    assert "the take's cameras: fake_L, fake_R; the rig's: cam0, cam1" in result.stderr, result.stderr
    # Named explicitly, they match.
    perfuse("session", "from-take", recorded["take"], "--rig", recorded["wrong_rig"], "--meshes", recorded["meshes"],
            "--out-dir", tmp_path / "s", "--frames", recorded["complete"][0], "--camera", "fake_L=cam1", "--camera",
            "fake_R=cam0", "--uv-size", 32, check_rc=0)
    doc = json.loads((tmp_path / "s" / "perfuse_session.json").read_text())
    assert sorted(doc["frames"][0]["images"]) == ["cam0", "cam1"]
    assert doc["frames"][0]["images"]["cam1"] == f"images/cam1/{recorded['complete'][0]:04d}.exr"
    raw = recorded["manifest"]["frames"][recorded["complete"][0]]["cameras"]["fake_L"]["image"]
    # fake_L's frame went to cam1, as named (its metadata names the raw frame).
    info = oiiotool("--info", "-v", tmp_path / "s" / doc["frames"][0]["images"]["cam1"])
    assert f'perfuse:RawFrame: "{raw}"' in info and 'perfuse:Camera: "fake_L"' in info, info
    # A missing mesh names the pattern and the file.
    result = perfuse("session", "from-take", recorded["take"], "--rig", recorded["rig"], "--meshes",
                     tmp_path / "none_####.obj", "--out-dir", tmp_path / "t", check_rc=1)
    assert re.search(r"--meshes \S+none_####\.obj: frame \d+: \S+none_\d{4}\.obj: no such file", result.stderr), \
        result.stderr


def session_bytes(folder):
    """Every file of a session folder but the chunk records, by relative path."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and "chunks" not in p.relative_to(folder).parts}


def test_parallel_and_chunked_runs_write_the_same_bytes_as_one_run(recorded, tmp_path):
    """The independent expectation is the one-process run, frames one after another: frames developed in
    parallel, and two farm chunks (--chunk) merged by a final step (--merge), must write every file of
    the session byte for byte the same — the developed EXRs, copies, contact sheet and manifest — with a
    raw frame that cannot be developed carried through the chunk records like in one run."""
    take = tmp_path / "take"
    shutil.copytree(recorded["take"], take, ignore=shutil.ignore_patterns("perfuse_session.json", "images", "meshes",
                                                                          "rig", "previews", "chunks"))
    bad = recorded["complete"][0]
    raw = take / recorded["manifest"]["frames"][bad]["cameras"]["fake_R"]["image"]
    raw.write_bytes(raw.read_bytes()[:100])
    groups = len(recorded["manifest"]["frames"])
    assert groups >= 2
    common = ["--rig", recorded["rig"], "--meshes", recorded["meshes"], "--uv-size", 32, "--json"]
    one = perfuse("session", "from-take", take, *common, "--out-dir", tmp_path / "one", "--frames-in-flight", 1,
                  check_rc=1)
    parallel = perfuse("session", "from-take", take, *common, "--out-dir", tmp_path / "parallel",
                       "--frames-in-flight", 3, check_rc=1)
    lines = [PROGRESS.match(line).groups() for line in parallel.stderr.splitlines() if line.startswith("progress:")]
    assert [int(f) for _, _, f, _, _ in lines] == list(range(groups))  # in id order, whatever ran first

    chunked = tmp_path / "chunked"
    half = groups // 2
    for frames in (f"0-{half - 1}", f"{half}-{groups - 1}"):
        first, last = map(int, frames.split("-"))
        result = perfuse("session", "from-take", take, *common, "--out-dir", chunked, "--frames", frames, "--chunk",
                         check_rc=1 if first <= bad <= last else 0)
        assert json.loads(result.stdout)["chunk_record"] == str(chunked / "chunks" /
                                                                 f"from_take_{first:04d}-{last:04d}.json")
        assert not (chunked / "perfuse_session.json").exists()  # only the merge writes the manifest
    merged = perfuse("session", "from-take", take, *common, "--out-dir", chunked, "--merge", check_rc=1)

    expected = session_bytes(tmp_path / "one")
    assert {"perfuse_session.json", "previews/contact_sheet.png", "rig/rig.yml", f"images/rig_L/{bad:04d}.exr"} <= \
        set(expected) and f"images/rig_R/{bad:04d}.exr" not in expected
    assert session_bytes(tmp_path / "parallel") == expected
    assert session_bytes(chunked) == expected
    summary, merged_summary = json.loads(one.stdout), json.loads(merged.stdout)
    for key in ("frames", "images_written", "failed_views", "missing_views", "skipped_frames"):
        assert merged_summary[key] == summary[key], key
    assert [v["frame"] for v in merged_summary["failed_views"]] == [bad]
    assert len(merged_summary["chunks_merged"]) == 2


def test_a_merge_names_the_frames_no_chunk_developed(recorded, tmp_path):
    common = ["--rig", recorded["rig"], "--meshes", recorded["meshes"], "--uv-size", 32, "--out-dir", tmp_path / "s"]
    groups = len(recorded["manifest"]["frames"])
    perfuse("session", "from-take", recorded["take"], *common, "--frames", 0, "--chunk", check_rc=0)
    result = perfuse("session", "from-take", recorded["take"], *common, "--merge", check_rc=1)
    expected = ", ".join(str(f) for f in range(1, groups)
                         if any((c or {}).get("image") for c in recorded["manifest"]["frames"][f]["cameras"].values()))
    assert f"no chunk record covers frame(s) {expected}" in result.stderr, result.stderr
    assert not (tmp_path / "s" / "perfuse_session.json").exists()
    # A second chunk keeps the rig the first one copied (same bytes), but refuses to redo the first's frames.
    perfuse("session", "from-take", recorded["take"], *common, "--frames", f"1-{groups - 1}", "--chunk", check_rc=0)
    again = perfuse("session", "from-take", recorded["take"], *common, "--frames", 0, "--chunk", check_rc=1)
    assert "from_take_0000-0000.json exists" in again.stderr and "--overwrite" in again.stderr, again.stderr
    perfuse("session", "from-take", recorded["take"], *common, "--merge", check_rc=0)
    perfuse("session", "validate", tmp_path / "s", check_rc=0)
