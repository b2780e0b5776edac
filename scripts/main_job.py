#!/usr/bin/env python3
"""The main job (the README's first command, `make demo`): the whole system on the bundled sample, a real
scanned face (samples/README.md).

    scripts/main_job.py [--build build] [--out build/demo] [--frames 12] [--size 512] [--render-samples 4]
                        [--no-blender] [--face samples/face] [--overwrite]

  1 sample       samples/make_sample.py: the ICT face, its truth maps, 47 expressions' divergence and
                 haemoglobin, UV-space photos of the neutral and the six emotions, a chart photo
  2 calibrate    perfuse chart sample + perfuse calibrate: camera x light from the chart photo
  3 lut          perfuse lut build on the calibrated curves (Kubelka-Munk, the fitted default skin)
  4 invert       perfuse invert: the seven photos -> melanin, haemoglobin, shading, confidence
  5 rig          perfuse geo fit: beta per texel from the six emotions' real deformations; the 41 ARKit
                 targets' maps by the geometric model (inverted neutral + fitted beta x each target's
                 divergence); the albedo LUT with arterial added blood; perfuse rig build (47 expressions
                 and the states exercise and alcohol, gain maps by facial region)
  6 animate      perfuse rig eval over a walk around the emotion wheel, haemoglobin and albedo per frame
  7 pictures     the contact sheet: maps on the face's UV layout with legends
  8 Blender      Cycles renders through the add-on: neutral and the six emotions; neutral, after exercise
                 and after alcohol (the states' custom properties at 1); an 8-frame performance
                 with shape keys keyed and the colour following, beside the same frames with the static
                 neutral texture

It prints how long each stage took and the ground-truth error of every stage, and writes them to
OUT/summary.json. Everything is made in a folder beside OUT and renamed into place at the end, so a failed
run leaves the previous results as they were; an OUT that is not an earlier main job's is replaced only
with --overwrite. Any failing stage stops the job with exit code 1 and a one-line reason.
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "samples"))
import ict_face  # noqa: E402
import subject  # noqa: E402

sys.path.insert(0, str(ROOT / "scripts"))
import main_job_contact_sheet  # noqa: E402
import render_denoise  # noqa: E402

SUMMARY_SCHEMA = "perfuse.main_job"
RESTING_OXYGEN_SATURATION = 0.478  # the default preset's fitted γ (docs/skin_fit.md)
ARTERIAL_OXYGEN_SATURATION = 0.97  # blood that fills with an expression comes from the arterioles
SATURATION_SAMPLES = (0.478, 0.58, 0.68, 0.78, 0.88, 0.97)  # LUTs between which the lookup interpolates
# The default preset as a parameter file: the thesis' values but for these two (docs/skin_fit.md, "The
# presets"; keys left out keep the thesis' value). The job checks it against --params default.
DEFAULT_STRUCTURE = {"epidermis_thickness_mm": 0.054, "oxygen_saturation": RESTING_OXYGEN_SATURATION}
PERFORMANCE_FRAMES = 8
RIG_RADIUS = 8  # texels (about 8 mm across the face here): the ARKit targets change small regions
ALBEDO_SPACE = "Linear Rec.709"  # Blender's scene-linear space, where the add-on's Albedo goes
BETA_FIT_SMOOTHING = 2.0  # texels: the Gaussian applied to the inverted maps before the β fit
IDENTIFIABLE_DIVERGENCE = 0.05  # β is scored (and used) where some emotion's |divergence| exceeds this
RENDER_SIZE = 512
RENDER_EXPOSURE = -0.5  # stops, Blender's Standard view


class Job:
    def __init__(self, build, out):
        self.cli = str(build / "bin" / "perfuse")
        self.out = out
        self.stages = []
        self.errors = {}
        self.env = dict(os.environ, PERFUSE_LIBRARY=str(build / "lib" / "libperfuse.so"),
                        PYTHONPATH=str(ROOT / "core" / "python") + os.pathsep + os.environ.get("PYTHONPATH", ""),
                        PERFUSE_CLI=self.cli)

    def run(self, *argv, capture=False, env=None):
        argv = [str(a) for a in argv]
        result = subprocess.run(argv, env=env or self.env, text=True, capture_output=True)
        if result.returncode != 0:
            sys.stderr.write(result.stdout[-4000:] + result.stderr[-4000:])
            raise SystemExit(f"main job: failed: {' '.join(argv)}")
        return result.stdout if capture else None

    def perfuse(self, *argv, capture=False):
        return self.run(self.cli, "-q", *argv, capture=capture)

    def stage(self, name, function):
        print(f"[{len(self.stages) + 1}] {name} ...", flush=True)
        start = time.monotonic()
        function()
        seconds = time.monotonic() - start
        self.stages.append((name, seconds))
        print(f"    {seconds:.1f} s", flush=True)


def gaussian_smoothed(values, sigma):
    """Separable Gaussian of `sigma` texels, normalised over the finite texels (NaN stays NaN)."""
    radius = int(math.ceil(3 * sigma))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    finite = np.isfinite(values)
    weighted, weight = np.where(finite, values, 0.0), finite.astype(float)
    for axis in (0, 1):
        pad = [(radius, radius) if a == axis else (0, 0) for a in range(2)]
        pw, pv = np.pad(weight, pad), np.pad(weighted, pad)
        n = values.shape[axis]
        take = lambda a, k: a[k:k + n] if axis == 0 else a[:, k:k + n]  # noqa: E731
        weighted = sum(kernel[k] * take(pv, k) for k in range(2 * radius + 1))
        weight = sum(kernel[k] * take(pw, k) for k in range(2 * radius + 1))
    return np.where(finite, weighted / np.maximum(weight, 1e-12), np.nan)


def relative_errors(estimate, truth, valid):
    e = np.abs(estimate[valid] - truth[valid]) / np.maximum(np.abs(truth[valid]), 1e-6)
    return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)), "texels": int(valid.sum())}


def read_csv_curves(path):
    rows = [r for r in csv.reader(line for line in open(path) if not line.startswith("#"))]
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def check_out(out, overwrite):
    """OUT may be replaced when it does not exist, is empty, holds an earlier main job's results, or with
    --overwrite; anything else is the user's and is left alone."""
    if not out.exists() or overwrite:
        return
    if out.is_dir() and not any(out.iterdir()):
        return
    try:
        if json.loads((out / "summary.json").read_text()).get("schema") == SUMMARY_SCHEMA:
            return
    except (OSError, ValueError):
        pass
    raise SystemExit(f"main job: {out} exists and is not an earlier main job's output; pass --overwrite to "
                     f"replace it, or choose another --out")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", type=Path, default=ROOT / "build")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--frames", type=int, default=12, help="frames of the wheel animation")
    parser.add_argument("--size", type=int, default=512, help="UV map and photo size")
    parser.add_argument("--no-blender", action="store_true", help="skip the Blender renders")
    parser.add_argument("--render-samples", type=int, default=4,
                        help="Cycles samples per pixel (the light passes are denoised: scripts/render_denoise.py)")
    parser.add_argument("--overwrite", action="store_true", help="replace an --out that is not a main job's")
    parser.add_argument("--face", type=Path, default=ict_face.FACE_DIR, help="the bundled face (samples/face)")
    args = parser.parse_args()
    build = args.build.resolve()
    final = (args.out or build / "demo").resolve()
    check_out(final, args.overwrite)
    try:
        ict_face.load_face(args.face)  # fail before any work when the bundled face is missing or damaged
    except ict_face.FaceDataError as error:
        raise SystemExit(f"main job: {error}") from None
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.tmp-"))
    try:
        summary = run_job(build, staging, final, args)
        if final.exists():
            shutil.rmtree(final)
        os.replace(staging, final)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    report(summary)
    return 0


def run_job(build, out, final, args):
    job = Job(build, out)
    sys.path.insert(0, str(ROOT / "core" / "python"))
    os.environ.update(PERFUSE_LIBRARY=job.env["PERFUSE_LIBRARY"])
    import perfuse

    sample = out / "sample"
    manifest = {}
    load = lambda path: perfuse.load(path).array  # noqa: E731
    truth = lambda *parts: load(sample.joinpath("truth", *parts))[0]  # noqa: E731

    def save(values, path, channels, unit=None):
        values = np.asarray(values, np.float32)
        m = perfuse.Map.from_array(np.ascontiguousarray(values if values.ndim == 3 else values[None]), channels)
        if unit is not None:
            m.unit = unit
        m.save(path)

    def make_sample():
        job.run(sys.executable, ROOT / "samples" / "make_sample.py", sample, "--perfuse", job.cli,
                "--size", args.size, "--face", args.face)
        manifest.update(json.loads((sample / "sample.json").read_text()))

    def calibrate():
        job.perfuse("chart", "sample", sample / "chart.tif", "--points", manifest["chart"]["points"],
                    "--out", out / "chart_samples.json", "--overlay", out / "chart_overlay.png")
        job.perfuse("calibrate", "--samples", out / "chart_samples.json", "--out", out / "camera.json")
        calibration = json.loads((out / "camera.json").read_text())
        # Truth: camera x D65 on the same grid, compared after one scale matching the green peaks (the
        # metric of docs/calibration.md).
        _, camera = read_csv_curves(sample / "camera.csv")
        _, illuminants = read_csv_curves(ROOT / "core" / "data" / "spectra" / "cie_illuminants.csv")
        wl = np.array(calibration["wavelengths_nm"])
        recovered = np.stack([calibration["curves"][c] for c in "RGB"], axis=1)
        d65 = np.interp(wl, illuminants[:, 0], illuminants[:, 2])
        true = np.stack([np.interp(wl, camera[:, 0], camera[:, c]) * d65 for c in (1, 2, 3)], axis=1)
        rec = recovered * true[:, 1].max() / recovered[:, 1].max()
        rms = np.sqrt(np.mean((rec - true) ** 2, axis=0)) / true.max(axis=0)
        job.errors["calibration_curve_rms_relative"] = dict(zip("RGB", map(float, rms)))
        job.errors["calibration_patch_residual_rms"] = {c: calibration["residual_rms_relative"][c] for c in "RGB"}

    def lut():
        job.perfuse("lut", "build", "--camera", out / "camera.json", "--out", out / "lut.exr")

    covered = {}

    def invert():
        covered["mask"] = truth("coverage.exr") > 0.5
        truth_m = truth("melanin.exr")
        runs = {"melanin": [], "haemoglobin": []}
        for name, photo in manifest["photos"].items():
            folder = out / "maps" / name
            job.perfuse("invert", sample / photo, "--lut", out / "lut.exr", "--out-dir", folder)
            truth_h = truth(f"haemoglobin_{name}.exr")
            valid = (load(folder / "confidence.exr")[0] > 0.5) & covered["mask"]
            m, h = load(folder / "melanin.exr")[0], load(folder / "haemoglobin.exr")[0]
            runs["melanin"].append(relative_errors(m, truth_m, valid & np.isfinite(m)))
            runs["haemoglobin"].append(relative_errors(h, truth_h, valid & np.isfinite(h)))
        for quantity, errors in runs.items():
            job.errors[f"inversion_{quantity}_relative"] = {
                "median": float(np.median([r["median"] for r in errors])),
                "p95": float(max(r["p95"] for r in errors)), "photos": len(errors)}
        # Where that error comes from: the same neutral photo without sensor noise, same calibrated LUT.
        t = sample / "truth"
        job.perfuse("simulate", "skin", "--melanin", t / "melanin.exr", "--haemoglobin", t / "haemoglobin_neutral.exr",
                    "--shading", t / "shading_neutral.exr", "--camera", sample / "camera.csv", "--light", "D65",
                    "--exposure", manifest["photo"]["exposure"], "--out", out / "neutral_no_noise.tif")
        job.perfuse("invert", out / "neutral_no_noise.tif", "--lut", out / "lut.exr", "--out-dir", out / "no_noise",
                    "--no-previews")
        h, m = load(out / "no_noise" / "haemoglobin.exr")[0], load(out / "no_noise" / "melanin.exr")[0]
        valid = (load(out / "no_noise" / "confidence.exr")[0] > 0.5) & np.isfinite(h) & covered["mask"]
        job.errors["inversion_without_sensor_noise"] = {
            "haemoglobin_median": relative_errors(h, truth("haemoglobin_neutral.exr"), valid)["median"],
            "melanin_median": relative_errors(m, truth_m, valid)["median"]}

    def rig():
        fit_beta()
        arkit_maps()
        albedo_lut()
        names = manifest["expressions"]
        argv = ["rig", "build", "--neutral", out / "maps" / "neutral" / "haemoglobin.exr",
                "--melanin", out / "maps" / "neutral" / "melanin.exr", "--radius", RIG_RADIUS, "--subject", "perfuse-sample",
                "--albedo-lut", out / "albedo_lut.exr", "--beta", out / "beta.exr", "--out", out / "sample.perfuse",
                # The ARKit targets are parts of one expression (a FACS rig): each key adds its change.
                "--blending", "additive"]
        for name in names:
            source = out / "maps" / name / "haemoglobin.exr" if name in manifest["photos"] else \
                out / "arkit" / f"{name}.exr"
            argv += ["--expression", f"{name}={source}"]
        for name, path in manifest.get("states", {}).items():  # exercise, alcohol: gain maps by region
            argv += ["--state", f"{name}={sample / path}"]
        job.perfuse(*argv)
        rig_errors(names)
        state_errors()

    def state_errors():
        """Each state at intensity 1 against its closed form: the rig's neutral times the painted gain
        (the stored gain map is downsampled by the rig's factor, so the two differ where the gain bends)."""
        mask = covered["mask"]
        with perfuse.Rig.load(out / "sample.perfuse") as r:
            neutral_rig = r.evaluate({}).array[0]
            for name in r.states:
                h = r.evaluate({}, states={name: 1.0}).array[0]
                gain = truth(f"state_{name}.exr")
                valid = mask & np.isfinite(h) & (neutral_rig > 0)
                job.errors[f"rig_state_{name}_vs_gain_median_relative"] = \
                    relative_errors(h, neutral_rig * gain, valid)["median"]

    def fit_beta():
        """β per texel (docs/science.md §6) from the six photographed emotions against the neutral. The inverted maps
        carry the sensor noise per texel (the inversion's error above), so they are smoothed first by a
        Gaussian of BETA_FIT_SMOOTHING texels (about 2 mm here; an expression's haemoglobin change is
        smooth at that scale); the divergence comes from the face's real deformations."""
        fit = out / "fit"
        fit.mkdir()
        emotions = [n for n in manifest["photographed"] if n != "neutral"]
        # Frame 0 is the neutral (divergence 0); then one frame per photographed emotion.
        for k, name in enumerate(["neutral"] + emotions):
            h = load(out / "maps" / name / "haemoglobin.exr")[0]
            save(gaussian_smoothed(h, BETA_FIT_SMOOTHING), fit / f"H.{k:04d}.exr", ["haemoglobin"], "volume fraction")
            if k == 0:
                save(np.zeros_like(h), fit / "div.0000.exr", ["divergence"])
            else:
                shutil.copy(sample / "truth" / f"divergence_{name}.exr", fit / f"div.{k:04d}.exr")
        job.perfuse("geo", "fit", "--divergence", fit / "div.%04d.exr", "--haemoglobin", fit / "H.%04d.exr",
                    "--frames", f"0-{len(emotions)}", "--out", out / "beta.exr", "--pcc", out / "beta_pcc.exr")
        beta, truth_beta = load(out / "beta.exr")[0], truth("beta.exr")
        # β is identifiable where some emotion deforms the skin: |divergence| > 0.05 in at least one frame.
        deformation = np.max([np.abs(np.nan_to_num(truth(f"divergence_{n}.exr"))) for n in emotions], axis=0)
        covered["identifiable"] = valid = covered["mask"] & np.isfinite(beta) & (deformation > IDENTIFIABLE_DIVERGENCE)
        error = np.abs(beta[valid] - truth_beta[valid])
        job.errors["beta_absolute"] = {
            "median": float(np.median(error)), "p90": float(np.percentile(error, 90)),
            "truth_median_magnitude": float(np.median(np.abs(truth_beta[valid]))),
            "truth_range": [float(truth_beta[covered["mask"]].min()), float(truth_beta[covered["mask"]].max())],
            "texels": int(valid.sum()), "share_of_face": float(valid.sum() / covered["mask"].sum())}

    def arkit_maps():
        """The 41 targets by the geometric model: inverted neutral + fitted β × the target's divergence.
        Where no emotion deformed the skin β was not identifiable; there it is continued smoothly from
        where it was (push-pull fill)."""
        (out / "arkit").mkdir()
        neutral = load(out / "maps" / "neutral" / "haemoglobin.exr")[0]
        beta = subject.fill_outside(np.nan_to_num(load(out / "beta.exr")[0]), covered["identifiable"])
        save(beta, out / "beta_continued.exr", ["beta"], "haemoglobin per unit divergence")
        for name in manifest["arkit_targets"]:
            div = np.nan_to_num(truth(f"divergence_{name}.exr"))
            h = np.maximum(neutral + beta * div, manifest["haemoglobin_floor_share"] * neutral)
            save(h, out / "arkit" / f"{name}.exr", ["haemoglobin"], "volume fraction")

    def albedo_lut():
        """The albedo LUT with arterial added blood: the blood above the resting level (the inverted
        neutral's median over the face) is oxygenated like arterial blood, the rest keeps the fitted γ, so
        a flush reads red rather than purple. One LUT per saturation in SATURATION_SAMPLES from `perfuse
        albedo`, then per haemoglobin row the effective saturation γ(h) = (min(h, h_rest) · γ_rest +
        max(0, h − h_rest) · γ_arterial) / h, linearly between the two nearest sampled LUTs."""
        neutral = out / "maps" / "neutral"
        resting = float(np.median(load(neutral / "haemoglobin.exr")[0][covered["mask"]]))
        folder = out / "albedo"
        folder.mkdir()

        def albedo(params, name):
            job.perfuse("albedo", "--melanin", neutral / "melanin.exr", "--haemoglobin", neutral / "haemoglobin.exr",
                        "--out", folder / f"neutral_{name}.exr", "--lut-out", folder / f"lut_{name}.exr",
                        "--space", ALBEDO_SPACE, "--params", params, "--haemoglobin-range", "0.001:0.1",
                        "--spacing", "log")
            return load(folder / f"lut_{name}.exr")

        def with_saturation(gamma):
            params = folder / f"skin_gamma_{gamma:.3f}.json"
            params.write_text(json.dumps({**DEFAULT_STRUCTURE, "oxygen_saturation": gamma}) + "\n")
            return albedo(params, f"gamma_{gamma:.3f}")

        rest = albedo("default", "default")
        luts = np.stack([with_saturation(gamma) for gamma in SATURATION_SAMPLES])  # S × 3 × H × M
        job.errors["albedo_lut_params_file_vs_default_max"] = float(np.abs(luts[0] - rest).max())
        rows = luts.shape[2]
        h = 0.001 * (0.1 / 0.001) ** (np.arange(rows) / (rows - 1))  # the LUT's log haemoglobin axis
        gamma = (np.minimum(h, resting) * RESTING_OXYGEN_SATURATION +
                 np.maximum(h - resting, 0) * ARTERIAL_OXYGEN_SATURATION) / h
        position = np.interp(gamma, SATURATION_SAMPLES, np.arange(len(SATURATION_SAMPLES)))
        lower = np.minimum(position.astype(int), len(SATURATION_SAMPLES) - 2)
        t = (position - lower)[None, :, None]
        row = np.arange(rows)
        combined = luts[lower, :, row, :].transpose(1, 0, 2) * (1 - t) + \
            luts[lower + 1, :, row, :].transpose(1, 0, 2) * t
        lut_map = perfuse.load(folder / "lut_default.exr")
        lut_map.array[...] = combined
        lut_map.save(out / "albedo_lut.exr")
        shutil.copy(folder / "neutral_default.exr", out / "albedo_neutral.exr")
        # The interpolation in γ against a LUT computed at a γ halfway between two samples.
        check = 0.5 * (SATURATION_SAMPLES[2] + SATURATION_SAMPLES[3])
        interpolated = 0.5 * (luts[2] + luts[3])
        job.errors["albedo_lut_saturation_interpolation_max"] = float(np.abs(with_saturation(check) - interpolated).max())
        job.errors["albedo_resting_haemoglobin"] = resting

    def rig_errors(names):
        """Each expression at full weight against its truth (the rig's gain divided out: at weight 1 the
        rig gives gain · H_E, docs/rig.md). The emotions' maps were captured (inverted photos); the ARKit
        targets' were predicted by the geometric model from the fitted β."""
        mask = covered["mask"]
        emotion_errors, arkit_errors, arkit_change = [], [], []
        with perfuse.Rig.load(out / "sample.perfuse") as r:
            gains = {e["name"]: e["gain"] for e in r.manifest["expressions"]}
            neutral_truth = truth("haemoglobin_neutral.exr")
            neutral_rig = r.evaluate({}).array[0]  # the rig's neutral, once for every change below
            for name in names:
                h = r.evaluate({name: 1.0}).array[0] / gains[name]
                true = truth(f"haemoglobin_{name}.exr")
                valid = mask & np.isfinite(h)
                if name in manifest["photos"]:
                    emotion_errors.append(relative_errors(h, true, valid)["median"])
                else:
                    arkit_errors.append(relative_errors(h, true, valid)["median"])
                    # The change itself, where the target changes the truth by more than 10 %.
                    changed = valid & (np.abs(true - neutral_truth) > 0.1 * neutral_truth)
                    if changed.sum() > 50:
                        arkit_change.append(relative_errors(h - neutral_rig, true - neutral_truth, changed)["median"])
            # Each emotion driven by its ARKit keys (samples/subject.py, the keys sum past 1) against the
            # emotion's truth: additive blending, as the rig is built, and Eq 5.1's normalised weights
            # (the keys divided by their sum) for contrast — the dilution additive blending avoids.
            # Measured on the change from the neutral, where the emotion changes the truth by over 10 %.
            additive, normalised = [], []
            for emotion, keys in subject.EMOTIONS.items():
                true, total = truth(f"haemoglobin_{emotion}.exr"), sum(keys.values())
                changed = mask & (np.abs(true - neutral_truth) > 0.1 * neutral_truth)
                for weights, errors in ((keys, additive), ({k: v / total for k, v in keys.items()}, normalised)):
                    h = r.evaluate(weights).array[0]
                    valid = changed & np.isfinite(h)
                    errors.append(relative_errors(h - neutral_rig, true - neutral_truth, valid)["median"])
        job.errors["rig_arkit_keys_vs_emotion_truth_median_relative"] = {
            "additive": float(np.median(additive)), "normalised": float(np.median(normalised))}
        job.errors["rig_emotion_vs_truth_median_relative"] = float(np.median(emotion_errors))
        job.errors["rig_arkit_vs_truth_median_relative"] = float(np.median(arkit_errors))
        job.errors["rig_arkit_change_vs_truth_median_relative"] = {
            "median": float(np.median(arkit_change)), "targets": len(arkit_change)}

    def animate():
        rows = subject.wheel_walk(args.frames)
        emotions = list(subject.EMOTIONS)
        lines = ["frame," + ",".join(emotions)]
        lines += [f"{f}," + ",".join(f"{row[n]:.6f}" for n in emotions) for f, row in enumerate(rows)]
        (out / "wheel_walk.csv").write_text("\n".join(lines) + "\n")
        # The shape keys' wheel (samples/subject.py) is the core's: check it against the rig's.
        with perfuse.Rig.load(out / "sample.perfuse") as r:
            worst = 0.0
            for f in range(args.frames):
                angle = 2 * math.pi * f / args.frames
                radius = 0.9 * math.sin(math.pi * f / max(args.frames - 1, 1)) ** 0.5
                core = r.wheel_weights(radius * math.cos(angle), radius * math.sin(angle))
                worst = max(worst, max(abs(core[n] - rows[f][n]) for n in emotions))
        job.errors["wheel_walk_weights_vs_core_max"] = worst
        (out / "frames").mkdir()
        job.perfuse("rig", "eval", out / "sample.perfuse", "--curve", out / "wheel_walk.csv",
                    "--out", out / "frames" / "H.%04d.exr")
        job.perfuse("rig", "eval", out / "sample.perfuse", "--curve", out / "wheel_walk.csv", "--output", "albedo",
                    "--out", out / "frames" / "albedo.%04d.exr")

    def pictures():
        main_job_contact_sheet.make(perfuse, job, out, sample, manifest, covered["mask"], covered["identifiable"])

    job.stage("sample subject (samples/make_sample.py)", make_sample)
    job.stage("calibrate camera x light from the chart photo", calibrate)
    job.stage("skin lookup table from the calibration", lut)
    job.stage(f"invert {len(manifest['photos'])} photos", invert)
    job.stage("fit beta, the ARKit targets' maps, the albedo LUT, the appearance rig", rig)
    job.stage(f"animate {args.frames} frames around the emotion wheel", animate)
    job.stage("contact sheet", pictures)

    def render():
        addons = out / "blender" / "scripts" / "addons"
        addons.mkdir(parents=True)
        zips = sorted((build / "blender_addon").glob("perfuse_blender-*.zip"))
        if not zips:
            raise SystemExit(f"main job: no add-on zip in {build / 'blender_addon'} (build with the Blender add-on)")
        job.run(sys.executable, "-m", "zipfile", "-e", zips[0], addons)
        walk = subject.performance(PERFORMANCE_FRAMES)
        spec = out / "blender" / "face.json"
        spec.write_text(json.dumps({
            "rig": str(out / "sample.perfuse"), "face": str(args.face.resolve()), "emotions": subject.EMOTIONS,
            "out": str(out / "renders"), "size": RENDER_SIZE, "samples": args.render_samples,
            "look": {"denoise": "passes", "exposure": RENDER_EXPOSURE},
            "poses": {"neutral": {}, **{name: {name: 1.0} for name in subject.EMOTIONS}},
            "states": {name: {name: 1.0} for name in manifest.get("states", {})},
            "performance": walk}))
        env = dict(job.env, BLENDER_USER_SCRIPTS=str(out / "blender" / "scripts"))
        env.pop("PYTHONPATH", None)
        result = subprocess.run(["blender", "-b", "--factory-startup", "--python-exit-code", "1", "-P",
                                 str(ROOT / "scripts" / "blender_render.py"), "--", "face", str(spec)],
                                env=env, capture_output=True, text=True)
        (out / "blender" / "log.txt").write_text(result.stdout + result.stderr)
        made = json.loads((out / "renders" / "made.json").read_text()) if (out / "renders" / "made.json").exists() \
            else None
        if result.returncode != 0 or made is None:
            sys.stderr.write(result.stdout[-3000:] + result.stderr[-3000:])
            raise SystemExit(f"main job: the Blender renders failed (log: {final / 'blender' / 'log.txt'})")
        job.errors["blender_shape_keys_driving_by_name"] = made["links"]
        job.errors["blender_wheel_drivers_vs_core_max"] = made["wheel_max_difference"]
        renders = out / "renders"
        for exr in sorted(renders.glob("*.exr")):  # the light passes filtered, then Blender's Standard view
            image = render_denoise.display(render_denoise.denoised(render_denoise.read_passes(perfuse, exr)),
                                           RENDER_EXPOSURE)
            rgb = np.ascontiguousarray(np.moveaxis(image, -1, 0), np.float32)
            perfuse.Map.from_array(rgb, ["R", "G", "B"]).save(exr.with_suffix(".png"), pixel_type="uint8")
            exr.unlink()
        names = ["neutral"] + list(subject.EMOTIONS)
        poses = [renders / f"pose_{name}.png" for name in names]
        labels = [(k, 0, name) for k, name in enumerate(names)]
        mosaic(poses, len(poses), labels, out / "blender_poses.png")
        states = list(manifest.get("states", {}))
        if states:  # the neutral, then each physiological state at intensity 1 (docs/rig.md "States")
            views = [renders / "pose_neutral.png"] + [renders / f"state_{name}.png" for name in states]
            labels = [(0, 0, "neutral")] + [(k + 1, 0, f"after {name} (state at 1)") for k, name in enumerate(states)]
            mosaic(views, len(views), labels, out / "blender_states.png")
        dynamic = [renders / f"dynamic_{f:04d}.png" for f in range(1, PERFORMANCE_FRAMES + 1)]
        static = [renders / f"static_{f:04d}.png" for f in range(1, PERFORMANCE_FRAMES + 1)]
        labels = []
        for f, weights in enumerate(walk):
            mix = " + ".join(f"{weights[n]:.2f} {n}" for n in sorted(weights, key=weights.get, reverse=True)
                             if weights[n] >= 0.01)
            labels += [(f, 0, f"frame {f + 1}: {mix}"), (f, 1, f"frame {f + 1}: static neutral texture")]
        mosaic(dynamic + static, PERFORMANCE_FRAMES, labels, out / "blender_performance.png")
        job.errors["blender_render_seconds_per_view"] = made["seconds_per_view"]

    def mosaic(images, columns, labels, target):
        """oiiotool's mosaic (4 px gaps) with a label at the top left of tiles (column, row, text)."""
        argv = ["oiiotool", *images, "--mosaic:pad=4", f"{columns}x{math.ceil(len(images) / columns)}"]
        font = main_job_contact_sheet.find_font()
        for column, row, text in labels if font else []:
            x, y = column * (RENDER_SIZE + 4) + 8, row * (RENDER_SIZE + 4) + 20
            argv += [f"--text:x={x}:y={y}:size=15:font={font}:color=0.9,0.9,0.9", text]
        job.run(*argv, "-o", target)

    if not args.no_blender and shutil.which("blender"):
        job.stage("Blender: Cycles renders of the face through the add-on", render)

    total = sum(s for _, s in job.stages)
    summary = {"schema": SUMMARY_SCHEMA, "out": str(final), "stages_seconds": dict(job.stages),
               "total_seconds": total, "ground_truth_errors": job.errors}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def report(summary):
    out = summary["out"]
    print("\nmain job: done in %.0f s; results in %s/" % (summary["total_seconds"], out))
    print("  contact_sheet.png         the maps on the face's UV layout: melanin, haemoglobin, beta; the six")
    print("                            emotions' albedo and haemoglobin change (red fills, blue drains); the")
    print("                            states: neutral, exercise, alcohol and their gain maps by region")
    print("  sample.perfuse/           the appearance rig: 41 ARKit targets and the six wheel emotions")
    print("  maps/POSE/                melanin, haemoglobin, shading, confidence per photo")
    print("  frames/                   haemoglobin and albedo for the wheel walk (wheel_walk.csv)")
    print("  blender_poses.png         Cycles through the add-on: neutral and the six emotions")
    print("  blender_states.png        Cycles: neutral, after exercise, after alcohol (the rig's states)")
    print("  blender_performance.png   Cycles: 8 frames with shape keys keyed, colour following (top), and")
    print("                            the same frames with the static neutral texture (bottom)")
    print("  summary.json              stage times and ground-truth errors")
    print("\nstage times:")
    for name, seconds in summary["stages_seconds"].items():
        print(f"  {seconds:6.1f} s  {name}")
    print("\nground-truth errors:")
    for key, value in summary["ground_truth_errors"].items():
        print(f"  {key}: {json.dumps(value)}")


if __name__ == "__main__":
    sys.exit(main())
