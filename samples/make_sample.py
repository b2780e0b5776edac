#!/usr/bin/env python3
"""Makes Perfuse's bundled sample subject, deterministically, from the project alone: a real scanned face
(the ICT FaceKit in samples/face/, MIT) with synthetic truth painted on it.

    samples/make_sample.py OUT_DIR [--perfuse build/bin/perfuse] [--size 512] [--face samples/face] [--overwrite]

What it makes (OUT_DIR/sample.json lists it all; samples/README.md explains the model):
  camera.csv              an analytic camera (sums of Gaussians, a CMOS-like R, G, B); the light is CIE D65
  mesh/neutral.obj, mesh/EMOTION.obj
                          the face (cm, the sample's UVs: the FaceKit's with u halved) and the six wheel
                          emotions as ARKit combinations (samples/subject.py EMOTIONS); the 41 ARKit targets
                          themselves are in samples/face/ (samples/ict_face.py reads them)
  truth/melanin.exr, truth/haemoglobin_neutral.exr, truth/beta.exr, truth/coverage.exr
                          the subject's maps in the face's UV layout (coverage: 1 inside the UV charts)
  truth/divergence_E.exr  per-texel surface divergence of every expression E (the 41 targets, the six
                          emotions): the core's per-vertex divergence (perfuse.Divergence, as the add-on's
                          geometric mode computes it) interpolated over each triangle
  truth/haemoglobin_E.exr H_E = H_neutral + beta * div_E (the geometric model, docs/science.md §6)
  truth/state_S.exr       the gain map of each physiological state S (exercise, alcohol: samples/subject.py
                          STATES, by facial region), for `perfuse rig build --state S=...`
  truth/shading_P.exr     the Lambertian shading of each photographed pose P under the photo light
  photos/P.tif            16-bit cross-polarised UV-space photos of the neutral and the six emotions through
                          the camera and D65 (`perfuse simulate skin`: exact Kubelka–Munk per pixel, Eq 3.12
                          noise), the capture the main job inverts
  chart.tif, chart.json   a ColorChecker 24 photo through the same camera and light, and its patch centres

Every random number comes from fixed seeds: two runs give the same pixels. OUT_DIR is made beside its
final place and renamed into it, so a failed run leaves nothing half; an existing OUT_DIR is replaced only
with --overwrite. A missing or damaged samples/face/ is reported by name with how to restore it.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import ict_face  # noqa: E402
import subject  # noqa: E402

PHOTO_EXPOSURE = 0.85
PHOTO_NOISE = "0.002,0.0005"  # Eq 3.12: sigma_p, sigma_t relative to full scale
HAEMOGLOBIN_FLOOR = 0.25  # an expression never drains a texel below this share of its neutral blood


def camera_curves(wavelengths):
    """A CMOS-like camera: Gaussian lobes (R has the small blue lobe real sensors show)."""
    def g(centre, width):
        return np.exp(-0.5 * ((wavelengths - centre) / width) ** 2)
    red = g(600, 32) + 0.08 * g(450, 20)
    green = g(535, 38) + 0.05 * g(600, 30)
    blue = g(460, 28) + 0.04 * g(520, 25)
    return np.stack([red, green, blue], axis=1)


def save(perfuse, values, path, channel, unit="volume fraction"):
    m = perfuse.Map.from_array(np.ascontiguousarray(values[None], dtype=np.float32), [channel])
    m.unit = unit
    m.save(path)


def run(argv):
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"make_sample: failed: {' '.join(map(str, argv))}\n{result.stderr.strip()}")
    return result.stdout


class Photographer:
    """The cross-polarised UV-space photos, `perfuse simulate skin` two at a time in the background (each
    uses about one core: the machine's two are then busy while Python makes the other maps)."""

    def __init__(self, cli, out, parallel=2):
        self.cli, self.out, self.parallel, self.running = cli, out, parallel, []

    def take(self, name, seed):
        while len([p for p, _ in self.running if p.poll() is None]) >= self.parallel:
            self.running[0][0].wait()
            self._check()
        truth = self.out / "truth"
        argv = [self.cli, "-q", "simulate", "skin", "--melanin", truth / "melanin.exr",
                "--haemoglobin", truth / f"haemoglobin_{name}.exr", "--shading", truth / f"shading_{name}.exr",
                "--camera", self.out / "camera.csv", "--light", "D65", "--exposure", PHOTO_EXPOSURE,
                "--noise", PHOTO_NOISE, "--seed", seed, "--out", self.out / "photos" / f"{name}.tif"]
        argv = [str(a) for a in argv]
        self.running.append((subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True),
                             argv))

    def _check(self):
        for process, argv in [r for r in self.running if r[0].poll() is not None]:
            self.running.remove((process, argv))
            if process.returncode != 0:
                raise SystemExit(f"make_sample: failed: {' '.join(argv)}\n{process.stderr.read().strip()}")

    def wait(self):
        for process, _ in self.running:
            process.wait()
        self._check()

    def stop(self):
        """On a failure elsewhere: no photo keeps writing into the folder being removed."""
        for process, _ in self.running:
            if process.poll() is None:
                process.kill()
                process.wait()


def expression_poses(face):
    """{name: positions} of every expression: the 41 ARKit targets and the six emotions."""
    poses = {name: face.target(name) for name in face.target_names}
    poses.update({name: face.pose(recipe) for name, recipe in subject.EMOTIONS.items()})
    return poses


def divergence_maps(perfuse, face, raster, poses):
    """Per-texel divergence of each pose against the neutral (NaN outside the UV charts)."""
    sizes = np.where(face.polygon_vertices[:, 3] != face.polygon_vertices[:, 2], 4, 3)
    corners = np.concatenate([p[:s] for p, s in zip(face.polygon_vertices, sizes)])
    operator = perfuse.Divergence(face.neutral, sizes, corners)
    return {name: raster.interpolate(operator.per_vertex(positions).astype(np.float64))
            for name, positions in poses.items()}


def make_expressions(perfuse, face, raster, out, poses, divergence, order, photographed, photos, maps):
    """Truth divergence and haemoglobin of every expression; meshes, shading and photos of the photographed
    poses. Returns {expression: share of the face drained to the floor}."""
    melanin, neutral, beta, covered = maps
    truth = out / "truth"
    drained = {}
    for name in ["neutral"] + order:
        if name != "neutral":
            div = divergence[name]
            save(perfuse, div, truth / f"divergence_{name}.exr", "divergence", "1")
            change = beta * subject.fill_outside(np.nan_to_num(div), covered)
            haemoglobin = np.maximum(neutral + change, HAEMOGLOBIN_FLOOR * neutral)
            drained[name] = float(((neutral + change < HAEMOGLOBIN_FLOOR * neutral) & covered).mean()
                                  / covered.mean())
            save(perfuse, haemoglobin, truth / f"haemoglobin_{name}.exr", "haemoglobin")
        if name in photographed:
            positions = face.neutral if name == "neutral" else poses[name]
            (out / "mesh" / f"{name}.obj").write_text(face.obj_text(positions, f"Perfuse sample subject: {name}"))
            save(perfuse, subject.shading(positions, raster), truth / f"shading_{name}.exr", "shading", "")
            photos.take(name, 100 + photographed.index(name))
    return drained


def make(out, cli, size, perfuse, face_folder):
    face = ict_face.load_face(face_folder)
    for sub in ("mesh", "truth", "photos"):
        (out / sub).mkdir(parents=True)
    wavelengths = np.arange(400, 701, 10.0)
    curves = camera_curves(wavelengths)
    (out / "camera.csv").write_text("# Perfuse sample camera: analytic (Gaussian lobes), relative sensitivity\n"
                                    "wavelength_nm,R,G,B\n" + "".join(
                                        f"{w:g},{r:.6f},{g:.6f},{b:.6f}\n" for w, (r, g, b) in zip(wavelengths, curves)))

    # The subject's maps on the face's UV layout.
    raster = subject.rasterize(face, size)
    melanin, neutral, beta, covered = subject.subject_maps(face, raster)
    truth = out / "truth"
    save(perfuse, melanin, truth / "melanin.exr", "melanin")
    save(perfuse, neutral, truth / "haemoglobin_neutral.exr", "haemoglobin")
    save(perfuse, beta, truth / "beta.exr", "beta", "haemoglobin per unit divergence")
    save(perfuse, covered.astype(np.float32), truth / "coverage.exr", "coverage", "")
    for name, gain in subject.state_gains(face, raster).items():
        save(perfuse, gain, truth / f"state_{name}.exr", "gain", "")

    # Every expression's real deformation → divergence → haemoglobin (the geometric model). The photographed
    # poses first, so that their photos (`perfuse simulate skin`, two at a time) are taken while the 41
    # targets' maps are made.
    photographed = ["neutral"] + list(subject.EMOTIONS)
    poses = expression_poses(face)
    order = list(subject.EMOTIONS) + face.target_names
    divergence = divergence_maps(perfuse, face, raster, {name: poses[name] for name in order})
    photos = Photographer(cli, out)
    try:
        drained = make_expressions(perfuse, face, raster, out, poses, divergence, order, photographed, photos,
                                   (melanin, neutral, beta, covered))
        chart = run([cli, "-q", "simulate", "chart", "--camera", out / "camera.csv", "--light", "D65",
                     "--out", out / "chart.tif", "--json"])
        photos.wait()
    finally:
        photos.stop()
    (out / "chart.json").write_text(chart)

    expressions = face.target_names + list(subject.EMOTIONS)
    manifest = {
        "schema": "perfuse.sample", "schema_version": 2,
        "subject": "Perfuse sample subject: the ICT FaceKit face with synthetic truth (samples/README.md)",
        "face": {"folder": str(Path(face_folder).resolve()), "manifest": ict_face.MANIFEST, "units": "cm",
                 "vertices": len(face.neutral), "targets": face.target_names,
                 "uv_layout": "the FaceKit's UVs with u halved: face tile left, head-and-neck tile right"},
        "uv_size": size, "covered_fraction": float(covered.mean()),
        "camera": "camera.csv", "light": "D65", "photo": {"exposure": PHOTO_EXPOSURE, "noise": PHOTO_NOISE},
        "expressions": expressions,
        "arkit_targets": face.target_names,
        "emotions": subject.EMOTIONS,
        "wheel_angles_degrees": subject.WHEEL_DEGREES,
        "photographed": photographed,
        "photos": {name: f"photos/{name}.tif" for name in photographed},
        "meshes": {name: f"mesh/{name}.obj" for name in photographed},
        "haemoglobin_floor_share": HAEMOGLOBIN_FLOOR,
        "drained_to_floor_fraction": {k: v for k, v in drained.items() if v > 0},
        "states": {name: f"truth/state_{name}.exr" for name in subject.STATES},
        "truth": {"melanin": "truth/melanin.exr", "beta": "truth/beta.exr", "coverage": "truth/coverage.exr",
                  "haemoglobin": {name: f"truth/haemoglobin_{name}.exr" for name in ["neutral"] + expressions},
                  "divergence": {name: f"truth/divergence_{name}.exr" for name in expressions},
                  "shading": {name: f"truth/shading_{name}.exr" for name in photographed}},
        "chart": {"photo": "chart.tif", "points": json.loads(chart)["points"]},
        "made_by": f"samples/make_sample.py (perfuse {perfuse.version()})",
    }
    (out / "sample.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--perfuse", default=os.environ.get("PERFUSE_CLI", "build/bin/perfuse"))
    parser.add_argument("--size", type=int, default=512, help="UV map and photo size (square, a power of two)")
    parser.add_argument("--face", type=Path, default=ict_face.FACE_DIR, help="the bundled face's folder")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing OUT_DIR")
    args = parser.parse_args()
    if args.size < 64 or args.size & (args.size - 1):
        parser.error(f"--size must be a power of two >= 64, got {args.size}")
    out = args.out_dir.resolve()
    if out.exists() and not args.overwrite:
        print(f"make_sample: {out} exists; pass --overwrite to replace it", file=sys.stderr)
        return 1
    try:
        ict_face.load_face(args.face)  # before anything is made
    except ict_face.FaceDataError as error:
        print(f"make_sample: {error}", file=sys.stderr)
        return 1
    try:
        import perfuse
    except ImportError:  # run from a checkout without PYTHONPATH: the binding beside this folder
        sys.path.insert(0, str(HERE.parent / "core" / "python"))
        import perfuse
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.tmp-"))
    try:
        manifest = make(staging / "sample", args.perfuse, args.size, perfuse, args.face)
        if out.exists():
            shutil.rmtree(out)
        os.replace(staging / "sample", out)
    except ict_face.FaceDataError as error:
        print(f"make_sample: {error}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    print(f"sample subject in {out}: the ICT face ({manifest['face']['vertices']} vertices), {args.size}² maps, "
          f"{len(manifest['expressions'])} expressions, {len(manifest['photos'])} photos")
    return 0


if __name__ == "__main__":
    sys.exit(main())
