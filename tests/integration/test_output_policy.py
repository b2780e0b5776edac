"""The output policy (perfuse/base/sequence.h) for every verb that writes: run twice, the second run
refuses (exit 1, a message naming the file and `--overwrite`) and leaves every output's bytes, mtime and
inode as they were; with `--overwrite` the outputs are replaced (a new file renamed into place).

The verbs come from the CLI itself (`perfuse --help`, recursively), so a new verb that is in neither
WRITES nor READS fails `test_every_verb_is_classified` until it is added to one of them.

Environment (set by ctest): PERFUSE_CLI, PERFUSE_LIBRARY, PYTHONPATH with the perfuse binding.
"""
import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perfuse as pf
from cli_helpers import CLI, perfuse

ROOT = Path(__file__).resolve().parents[2]

# Verbs that write nothing (they print): their --help must name no output option.
READS = {("info",), ("mc", "run"), ("rig", "info"), ("rig", "validate"), ("session", "validate"),
         ("capture", "list"), ("lut", "folds")}
# Verbs that never replace what they wrote, --overwrite or not: a recorded take cannot be made again.
NEVER_REPLACE = {("capture", "record"), ("capture", "dark")}
OUTPUT_OPTION = re.compile(r"^\s+(--out|--out-dir|--lut-out|--plot|--plot-dir|--overlay|--preview|--pcc|"
                           r"--errors|--irradiance-png)\b", re.M)


def subcommands(path):
    """The subcommands `perfuse PATH --help` lists (CLI11: "Subcommands:", then two spaces and a name)."""
    text = subprocess.run([CLI, *path, "--help"], capture_output=True, text=True, check=True).stdout
    names, inside = [], False
    for line in text.splitlines():
        if line.startswith("Subcommands:"):
            inside = True
        elif inside and line and not line.startswith(" "):
            inside = False
        elif inside and re.match(r"  (\S+)", line):
            names.append(re.match(r"  (\S+)", line).group(1))
    return names


def leaf_verbs(path=()):
    children = subcommands(path)
    if not children:
        return [tuple(path)]
    return [leaf for child in children for leaf in leaf_verbs((*path, child))]


def verb_help(verb):
    return subprocess.run([CLI, *verb, "--help"], capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """One set of inputs every recipe reads: the bundled sample (small) and what the CLI makes from it."""
    root = tmp_path_factory.mktemp("inputs")
    sample = root / "sample"
    subprocess.run([sys.executable, str(ROOT / "samples" / "make_sample.py"), str(sample), "--perfuse", CLI,
                    "--size", "64"], check=True, stdout=subprocess.DEVNULL)
    meta = json.loads((sample / "sample.json").read_text())
    truth = sample / "truth"
    i = {"root": root, "sample": sample, "camera_csv": sample / "camera.csv", "chart": sample / "chart.tif",
         "points": meta["chart"]["points"], "melanin": truth / "melanin.exr",
         "haemoglobin": truth / "haemoglobin_neutral.exr", "joy": truth / "haemoglobin_joy.exr",
         "beta": truth / "beta.exr", "photo": sample / "photos" / "neutral.tif",
         "rest": sample / "mesh" / "neutral.obj", "mesh": sample / "mesh" / "joy.obj"}
    i["samples"] = root / "samples.json"
    perfuse("-q", "chart", "sample", i["chart"], "--points", i["points"], "--out", i["samples"], check_rc=0)
    i["lut"] = root / "lut.exr"
    perfuse("-q", "lut", "build", "--camera", i["camera_csv"], "--light", "D65", "--grid", 16, "--out", i["lut"],
            check_rc=0)
    i["rig"] = root / "face.perfuse"
    perfuse("-q", "rig", "build", "--neutral", i["haemoglobin"], "--melanin", i["melanin"], "--expression",
            f"joy={i['joy']}", "--radius", 4, "--out", i["rig"], check_rc=0)
    i["curve"] = root / "curve.csv"
    i["curve"].write_text("frame,joy\n1,0\n3,1\n")
    # Geometric fit inputs: frame 0 the neutral (divergence 0), frame 1 joy.
    fit = root / "fit"
    fit.mkdir()
    shutil.copy(i["haemoglobin"], fit / "H.0000.exr")
    shutil.copy(i["joy"], fit / "H.0001.exr")
    div = pf.load(str(truth / "divergence_joy.exr")).array[0]
    pf.Map.from_array(np.zeros_like(div), ["divergence"]).save(str(fit / "div.0000.exr"))
    shutil.copy(truth / "divergence_joy.exr", fit / "div.0001.exr")
    i["fit"] = fit
    # Lens-cap frames at three temperatures: N = 0.001 T + 0.01.
    darks = []
    for k, t in enumerate((30, 35, 40)):
        path = root / f"dark_{k}.exr"
        pf.Map.from_array(np.full((8, 12), 0.001 * t + 0.01, np.float32), ["Y"]).save(str(path))
        darks.append(path)
    i["darks"] = darks
    i["dark_model"] = root / "dark.exr"
    perfuse("-q", "dark", "fit", *darks, "--temperatures", "30,35,40", "--out", i["dark_model"], check_rc=0)
    # Two skin spectra for `skin fit`, from the model itself.
    rows = {}
    for name, m, h in (("a", 0.04, 0.02), ("b", 0.1, 0.05)):
        out = json.loads(perfuse("skin", "spectrum", "--melanin", m, "--haemoglobin", h, "--wavelengths",
                                 "450:680:10", "--json", check_rc=0).stdout)
        rows[name] = out
    i["spectra"] = root / "spectra.csv"
    with open(i["spectra"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["wavelength_nm", "a", "b"])
        for k, nm in enumerate(rows["a"]["wavelength_nm"]):
            w.writerow([nm, rows["a"]["reflectance"][k], rows["b"]["reflectance"][k]])
    # A session and its projected frames.
    i["session"] = root / "S"
    perfuse("-q", "session", "simulate", "--out-dir", i["session"], "--frames", 2, "--cameras", 2, "--image-size",
            "48x40", "--uv-size", 32, check_rc=0)
    i["projected"] = root / "P"
    perfuse("-q", "session", "project", i["session"], "--out-dir", i["projected"], "--no-inversion", check_rc=0)
    # A recorder take with a matching rig and meshes, for `session from-take` (as test_take_session_cli).
    take = root / "take"
    perfuse("-q", "capture", "record", "--camera", "fake:L", "--frames", 2, "--fps", 5, "--region", "0,0,40,30",
            "--pixel-format", "BayerRG8", "--out-dir", take, check_rc=0, timeout=120)
    simulated = root / "simulated"
    perfuse("-q", "session", "simulate", "--out-dir", simulated, "--frames", 1, "--cameras", 1, "--image-size",
            "40x30", "--uv-size", 16, "--rig", "opencv", check_rc=0)
    (root / "rig.yml").write_text((simulated / "rig.yml").read_text().replace("cam0", "rig_L"))
    meshes = root / "meshes"
    meshes.mkdir()
    mesh = json.loads((simulated / "perfuse_session.json").read_text())["frames"][0]["mesh"]
    for frame in range(4):
        shutil.copy(simulated / mesh, meshes / f"head_{frame:04d}.obj")
    i.update(take=take, take_rig=root / "rig.yml", meshes=meshes / "head_####.obj")
    return i


def recipe(verb, i, o):
    """(argv after `perfuse -q`, the outputs to watch) of one run of `verb` writing under folder `o`."""
    v = " ".join(verb)
    if v == "albedo":
        return (["albedo", "--melanin", i["melanin"], "--haemoglobin", i["haemoglobin"], "--grid", 16,
                 "--out", o / "albedo.exr", "--lut-out", o / "albedo_lut.exr"], [o / "albedo.exr", o / "albedo_lut.exr"])
    if v == "calibrate":
        return (["calibrate", "--samples", i["samples"], "--out", o / "camera.json", "--irradiance-png",
                 o / "irradiance.png"], [o / "camera.json", o / "irradiance.png"])
    if v == "chart sample":
        return (["chart", "sample", i["chart"], "--points", i["points"], "--out", o / "samples.json", "--overlay",
                 o / "where.png"], [o / "samples.json", o / "where.png"])
    if v == "convert":
        return (["convert", i["haemoglobin"], o / "H.tif"], [o / "H.tif"])
    if v == "dark fit":
        return (["dark", "fit", *i["darks"], "--temperatures", "30,35,40", "--out", o / "dark.exr"], [o / "dark.exr"])
    if v == "dark subtract":
        return (["dark", "subtract", i["darks"][0], "--dark", i["dark_model"], "--temperature", 33, "--out",
                 o / "clean.exr"], [o / "clean.exr"])
    if v == "evaluate calibration":
        report = o / "report"  # made by the verb
        return (["evaluate", "calibration", "--camera", i["camera_csv"], "--light", "D65", "--out-dir", report],
                [report / "calibration_errors.csv", report / "curves_ideal.png"])
    if v == "evaluate inversion":
        report = o / "report"
        return (["evaluate", "inversion", "--lut", i["lut"], "--out-dir", report, "--supersample", 1, "--grid", 64],
                [report / "inversion_summary.csv", report / "haemoglobin_errors.png"])
    if v == "evaluate folds":
        report = o / "report"
        return (["evaluate", "folds", "--camera", i["camera_csv"], "--light", "A", "--lut", i["lut"], "--out-dir",
                 report, "--size", "24x18"], [report / "folds_summary.csv", report / "fold_errors_marks_melanin.png"])
    if v == "geo divergence":
        return (["geo", "divergence", "--rest", i["rest"], "--mesh", i["mesh"], "--size", 32, "--out",
                 o / "div.exr", "--preview", o / "div.png"], [o / "div.exr", o / "div.png"])
    if v == "geo curvature":
        return (["geo", "curvature", "--mesh", i["rest"], "--out", o / "k.csv"], [o / "k.csv"])
    if v == "geo fit":
        return (["geo", "fit", "--divergence", i["fit"] / "div.%04d.exr", "--haemoglobin", i["fit"] / "H.####.exr",
                 "--frames", "0-1", "--out", o / "beta.exr", "--pcc", o / "pcc.exr"], [o / "beta.exr", o / "pcc.exr"])
    if v == "geo eval":
        return (["geo", "eval", "--neutral", i["haemoglobin"], "--beta", i["beta"], "--rest", i["rest"], "--mesh",
                 i["mesh"], "--out", o / "H.exr"], [o / "H.exr"])
    if v == "invert":
        maps = o / "maps"
        return (["invert", i["photo"], "--lut", i["lut"], "--out-dir", maps, "--grid", 64],
                [maps / f"{name}.{ext}" for name in ("melanin", "haemoglobin", "shading", "confidence")
                 for ext in ("exr", "png")])
    if v == "lut build":
        return (["lut", "build", "--camera", i["camera_csv"], "--light", "D65", "--grid", 8, "--out", o / "lut.exr"],
                [o / "lut.exr"])
    if v == "rig build":
        return (["rig", "build", "--neutral", i["haemoglobin"], "--melanin", i["melanin"], "--expression",
                 f"joy={i['joy']}", "--radius", 4, "--out", o / "face.perfuse"], [o / "face.perfuse"])
    if v == "rig eval":
        return (["rig", "eval", i["rig"], "--curve", i["curve"], "--out", o / "H.$F4.exr"],
                [o / f"H.{f:04d}.exr" for f in (1, 2, 3)])
    if v == "session align":
        return (["session", "align", i["session"], "--out-dir", o / "align"],
                [o / "align" / f"align_{f:04d}.json" for f in (0, 1)])
    if v == "session from-take":
        take = o / "take"
        if not take.exists():
            shutil.copytree(i["take"], take)
        return (["session", "from-take", take, "--rig", i["take_rig"], "--meshes", i["meshes"], "--uv-size", 16],
                [take / "perfuse_session.json", take / "previews" / "contact_sheet.png"])
    if v == "session multiplex":
        return (["session", "multiplex", i["projected"], "--capture-period", 1, "--expression-period", 1.5,
                 "--out-dir", o / "mx"], [o / "mx" / "multiplex.json", o / "mx" / "phase_0000.exr"])
    if v == "session project":
        return (["session", "project", i["session"], "--out-dir", o / "uv", "--no-inversion"],
                [o / "uv" / f"frame_{f:04d}.exr" for f in (0, 1)])
    if v == "session refine":
        return (["session", "refine", i["session"], "--out-dir", o / "refined"],
                [o / "refined" / f"refined_{f:04d}.obj" for f in (0, 1)])
    if v == "session simulate":
        return (["session", "simulate", "--out-dir", o / "S", "--frames", 1, "--cameras", 1, "--image-size",
                 "32x32", "--uv-size", 16], [o / "S"])
    if v == "session track":
        return (["session", "track", i["projected"], "--out-dir", o / "tracked"],
                [o / "tracked" / f"tracked_{f:04d}.exr" for f in (0, 1)])
    if v == "simulate chart":
        return (["simulate", "chart", "--camera", i["camera_csv"], "--pitch", 12, "--out", o / "chart.tif"],
                [o / "chart.tif"])
    if v == "simulate skin":
        return (["simulate", "skin", "--melanin", i["melanin"], "--haemoglobin", i["haemoglobin"], "--camera",
                 i["camera_csv"], "--out", o / "photo.tif"], [o / "photo.tif"])
    if v == "skin fit":
        return (["skin", "fit", i["spectra"], "--out", o / "fit.json", "--plot-dir", o / "plots"],
                [o / "fit.json", o / "plots" / "fit_spectra.png"])
    if v == "skin spectrum":
        return (["skin", "spectrum", "--melanin", 0.05, "--haemoglobin", 0.02, "--plot", o / "spectrum.png"],
                [o / "spectrum.png"])
    if v == "capture record":
        return (["capture", "record", "--camera", "fake:W", "--frames", 2, "--fps", 20, "--region", "0,0,16,4",
                 "--pixel-format", "Mono8", "--out-dir", o / "take"], [o / "take" / "session.json"])
    if v == "capture dark":
        return (["capture", "dark", "--camera", "fake:D", "--frames", 2, "--fps", 20, "--region", "0,0,16,4",
                 "--pixel-format", "Mono16", "--out-dir", o / "dark"],
                [o / "dark" / "session.json", o / "dark" / "dark_series.csv"])
    return None


WRITES = {("albedo",), ("calibrate",), ("chart", "sample"), ("convert",), ("dark", "fit"), ("dark", "subtract"),
          ("evaluate", "calibration"), ("evaluate", "inversion"), ("evaluate", "folds"), ("geo", "divergence"), ("geo", "curvature"),
          ("geo", "fit"), ("geo", "eval"), ("invert",), ("lut", "build"), ("rig", "build"), ("rig", "eval"),
          ("session", "align"), ("session", "from-take"), ("session", "multiplex"), ("session", "project"),
          ("session", "refine"), ("session", "simulate"), ("session", "track"), ("simulate", "chart"),
          ("simulate", "skin"), ("skin", "fit"), ("skin", "spectrum")}


def state(outputs):
    """Bytes, mtime and inode of every file of `outputs` (a folder: every file in it)."""
    files = {}
    for output in outputs:
        paths = sorted(p for p in output.rglob("*") if p.is_file()) if output.is_dir() else [output]
        for path in paths:
            st = path.stat()
            files[str(path)] = (path.read_bytes(), st.st_mtime_ns, st.st_ino)
    return files


def test_every_verb_is_classified():
    verbs = set(leaf_verbs())
    assert ("albedo",) in verbs and ("rig", "eval") in verbs  # the listing itself works
    unknown = verbs - WRITES - READS - NEVER_REPLACE
    assert not unknown, f"verbs in `perfuse --help` this test does not know: {sorted(unknown)}: add a recipe"
    assert not (WRITES | READS | NEVER_REPLACE) - verbs, "verbs this test knows that the CLI lacks"


@pytest.mark.parametrize("verb", sorted(READS), ids=" ".join)
def test_verbs_that_read_have_no_output_option(verb):
    assert not OUTPUT_OPTION.search(verb_help(verb)), f"{' '.join(verb)} has an output option: move it to WRITES"


@pytest.mark.parametrize("verb", sorted(WRITES | NEVER_REPLACE), ids=" ".join)
def test_a_second_run_refuses_and_overwrite_replaces(verb, inputs, tmp_path):
    made = recipe(verb, inputs, tmp_path)
    assert made is not None, f"no recipe for {' '.join(verb)}: add one to recipe()"
    argv, outputs = made
    perfuse("-q", *argv, check_rc=0, timeout=300)
    for output in outputs:
        assert output.exists(), f"{' '.join(verb)} did not write {output}"
    before = state(outputs)
    again = perfuse("-q", *argv, check_rc=1)
    named = [p for p in outputs if str(p) in again.stderr or str(p.parent) in again.stderr]
    assert named, f"the refusal names none of the outputs: {again.stderr}"
    assert state(outputs) == before, "a refused run changed an output"
    if verb in NEVER_REPLACE:
        assert "choose a new --out-dir" in again.stderr, again.stderr
        assert "--overwrite" not in verb_help(verb)
        return
    assert "--overwrite" in again.stderr, again.stderr
    assert "--overwrite" in verb_help(verb)
    perfuse("-q", *argv, "--overwrite", check_rc=0, timeout=300)
    after = state(outputs)
    assert set(after) >= set(before)
    replaced = [path for path in before if after[path][2] != before[path][2] or after[path][1] != before[path][1]]
    assert replaced, f"--overwrite replaced none of {sorted(before)}"
