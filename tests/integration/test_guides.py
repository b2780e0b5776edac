"""The guide runner: every shell command printed in README.md and docs/guides/*.md, run as printed, in
order, in a scratch folder per document, on the bundled sample (samples/make_sample.py). Each must exit 0
and leave the files it names (--out, --out-dir, --lut-out, --overlay).

What a reader is told to bring (a chart photo, the camera's curves, a photo, maps) is put in the scratch
folder first under the names the guide uses, made from the sample; the one value a guide leaves to the
reader (the chart's four patch centres) is the sample's. Commands that cannot run here are listed in
NOT_RUN with the reason; a new command in a guide runs unless it matches one of them, so a guide cannot
drift from the tools unnoticed.

Environment (set by ctest): PERFUSE_CLI, PERFUSE_LIBRARY, PYTHONPATH with the perfuse binding.
"""
import csv
import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perfuse as pf
from cli_helpers import CLI, perfuse

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = ["README.md"] + sorted(f"docs/guides/{p.name}" for p in (ROOT / "docs" / "guides").glob("*.md"))

NOT_RUN = [
    (r"^make (demo|test)$", "builds everything and runs every test (what .ci/run does)"),
    (r"\s\|\s|^\[|^build/bin/perfuse (info FILE|convert IN OUT)| KIND \.\.\.$", "a synopsis, not a command"),
    (r"perfuse capture (list|record|dark)\b", "needs a GigE Vision / USB3 Vision camera"),
    (r"perfuse session \S+ take01\b", "needs a take recorded with real cameras and a stereo mesh per frame"),
    (r"^dask-(scheduler|worker)\b", "starts a Dask cluster (tests/farm starts one on 127.0.0.1)"),
    (r"--scheduler tcp://farm:8786", "needs the cluster at tcp://farm:8786 (tests/farm runs the farm)"),
]
OUTPUT_OPTIONS = ("--out", "--out-dir", "--lut-out", "--overlay")


def shell_blocks(text):
    """(line number, lines) of each shell block: fenced blocks that are not another language, and blocks
    indented by four spaces after a blank line."""
    lines = text.splitlines()
    blocks, i = [], 0
    while i < len(lines):
        fence = re.match(r"^```\s*(\w*)", lines[i])
        if fence:
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            if fence.group(1) in ("", "sh", "bash", "shell"):
                blocks.append((i + 2, lines[i + 1:j]))
            i = j + 1
        elif lines[i].startswith("    ") and (i == 0 or not lines[i - 1].strip()):
            j = i
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                j += 1
            body = [line[4:] for line in lines[i:j]]
            while body and not body[-1].strip():
                body.pop()
            blocks.append((i + 1, body))
            i = j
        else:
            i += 1
    return blocks


def commands(document):
    """(line number, command) in order: continuation lines joined, trailing comments dropped."""
    found = []
    for start, body in shell_blocks((ROOT / document).read_text()):
        k = 0
        while k < len(body):
            line, number = body[k], start + k
            while line.rstrip().endswith("\\") and k + 1 < len(body):
                k += 1
                line = line.rstrip()[:-1] + " " + body[k].strip()
            k += 1
            line = re.sub(r"\s+#\s.*$", "", line).strip()
            if line:
                found.append((number, line))
    return found


def not_run(command):
    for pattern, reason in NOT_RUN:
        if re.search(pattern, command):
            return reason
    return None


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    folder = tmp_path_factory.mktemp("guide_sample") / "sample"
    subprocess.run([sys.executable, str(ROOT / "samples" / "make_sample.py"), str(folder), "--perfuse", CLI,
                    "--size", "64"], check=True, stdout=subprocess.DEVNULL)
    return folder


def bring(document, sample, scratch):
    """What the reader of `document` brings, under the guide's names, made from the sample; and the values
    the guide leaves to the reader."""
    meta = json.loads((sample / "sample.json").read_text())
    truth = sample / "truth"
    values = {}
    if document.endswith("capture_technician.md"):
        shutil.copy(sample / "chart.tif", scratch / "chart.tif")
        shutil.copy(sample / "camera.csv", scratch / "CAM.csv")
        shutil.copy(sample / "photos" / "neutral.tif", scratch / "photo.tif")
        values["x1,y1,x2,y2,x3,y3,x4,y4"] = meta["chart"]["points"]
        # dark01/ as `capture dark` writes it (frames, dark_series.csv), with the sensor temperatures a
        # real camera reports: N = 0.002 T + 0.01 per pixel, plus a fixed pattern.
        dark = scratch / "dark01"
        (dark / "cam").mkdir(parents=True)
        pattern = np.linspace(0, 0.01, 16 * 12, dtype=np.float32).reshape(12, 16)
        with open(dark / "dark_series.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["camera", "image", "temperature_c", "exposure_us", "gain"])
            for k, t in enumerate((30, 34, 38, 42)):
                pf.Map.from_array(pattern + 0.002 * t + 0.01, ["Y"], color_space="Raw").save(
                    str(dark / "cam" / f"frame_{k:06d}.tif"), pixel_type="uint16")
                w.writerow(["cam", f"cam/frame_{k:06d}.tif", t, 8000, 0])
        shutil.copy(dark / "cam" / "frame_000002.tif", scratch / "raw.tif")
    if document.endswith("lookdev.md"):
        for name, source in (("M", "melanin"), ("H", "haemoglobin_neutral"), ("Hj", "haemoglobin_joy"),
                             ("Ha", "haemoglobin_anger"), ("Hf", "haemoglobin_fear")):
            shutil.copy(truth / f"{source}.exr", scratch / f"{name}.exr")
    if document.endswith("td.md"):
        # photos/cam0.%04d.tif, frames 1-150 (the sample's photo, small: 150 inversions), a skin table,
        # a rig and a weights curve over 1001-1100.
        (scratch / "photos").mkdir()
        small = scratch / "small.tif"
        perfuse("-q", "simulate", "skin", "--melanin", truth / "melanin.exr", "--haemoglobin",
                truth / "haemoglobin_neutral.exr", "--camera", sample / "camera.csv", "--out", small, check_rc=0)
        for frame in range(1, 151):
            shutil.copy(small, scratch / "photos" / f"cam0.{frame:04d}.tif")
        perfuse("-q", "lut", "build", "--camera", sample / "camera.csv", "--light", "D65", "--out",
                scratch / "lut.exr", check_rc=0)
        perfuse("-q", "rig", "build", "--neutral", truth / "haemoglobin_neutral.exr", "--melanin",
                truth / "melanin.exr", "--expression", f"joy={truth / 'haemoglobin_joy.exr'}", "--radius", 4,
                "--out", scratch / "face.perfuse", check_rc=0)
        (scratch / "shot.csv").write_text("frame,joy\n1001,0\n1100,1\n")
    return values


def expected_outputs(argv):
    """The files and folders a command names as its outputs (a frame pattern: its first frame)."""
    frames = argv[argv.index("--frames") + 1] if "--frames" in argv else None
    first = int(re.match(r"-?\d+", frames).group(0)) if frames else None
    outputs = []
    for k, word in enumerate(argv[:-1]):
        if word in OUTPUT_OPTIONS:
            path = argv[k + 1]
            if first is not None and re.search(r"%0\dd|%d|#+|\$F\d?", path):
                path = re.sub(r"%0(\d)d", lambda m: f"{first:0{int(m.group(1))}d}", path)
            outputs.append(path)
    return outputs


def test_every_document_has_commands_and_each_is_known():
    for document in DOCUMENTS:
        for number, command in commands(document):
            runnable = command.startswith(("build/bin/perfuse ", "core/python/scripts/perfuse-farm "))
            assert runnable or not_run(command), f"{document}:{number}: `{command}` is neither run nor in NOT_RUN"


@pytest.mark.parametrize("document", DOCUMENTS)
def test_guide_commands_work_as_printed(document, sample, tmp_path):
    values = bring(document, sample, tmp_path)
    ran = 0
    for number, command in commands(document):
        if not_run(command):
            continue
        for placeholder, value in values.items():
            command = command.replace(placeholder, value)
        command = re.sub(r"\s\[[^\]]*\]", "", command)  # optional parts, as the reader may leave them
        argv = shlex.split(command)
        if argv[0] == "build/bin/perfuse":
            argv[0] = CLI
        else:
            argv[0] = str(ROOT / argv[0])
        result = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                                timeout=900)
        assert result.returncode == 0, f"{document}:{number}: `{command}` exited {result.returncode}:\n" \
                                       f"{result.stderr[-3000:]}"
        for output in expected_outputs(argv):
            path = tmp_path / output
            assert path.exists() and (not path.is_dir() or any(path.iterdir())), \
                f"{document}:{number}: `{command}` did not write {output}"
        ran += 1
    assert ran > 0 or document.endswith("animator.md"), f"{document}: no command ran"
