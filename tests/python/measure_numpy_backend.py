"""The numpy backend's speed beside the native library's (docs/python_fallback.md quotes its output).

    PERFUSE_LIBRARY=build/lib/libperfuse.so PERFUSE_CLI=build/bin/perfuse PYTHONPATH=core/python \
        /usr/bin/python3 tests/python/measure_numpy_backend.py [--size 1024] [--runs 15]

Times (median of --runs, after one warm-up run): Rig.load and Rig.evaluate of a SIZE² rig with six
expressions (downsampling factor 4), Rig.evaluate_output("haemoglobin"), wheel_weights, and
Divergence.per_vertex of the ICT face (neutral → jawOpen, /work/shared/data/faces/ict-facekit or
$PERFUSE_ICT_FACE) and Divergence.per_texel at SIZE² — each on both backends, in one process. Not a test:
no thresholds.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import perfuse
from perfuse import _numpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_numpy_backend import ICT_FACE, read_obj_with_uvs, smooth_field  # noqa: E402

CLI = os.environ.get("PERFUSE_CLI", "build/bin/perfuse")
EXPRESSIONS = ["joy", "anger", "fear", "sadness", "surprise", "disgust"]


def median_seconds(call, runs):
    call()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def build_rig(folder, size):
    rng = np.random.default_rng(7)
    for name in ["neutral", "melanin"] + EXPRESSIONS:
        scale = 0.05 if name == "melanin" else 0.02 + 0.01 * rng.random()
        perfuse.Map.from_array(smooth_field(rng, size, size, scale).astype(np.float32), ["Y"]).save(folder / f"{name}.exr")
    rig = folder / "bench.perfuse"
    command = [CLI, "rig", "build", "--neutral", folder / "neutral.exr", "--melanin", folder / "melanin.exr",
               "--radius", "16", "--factor", "4", "--out", rig]
    for name in EXPRESSIONS:
        command += ["--expression", f"{name}={folder / (name + '.exr')}"]
    subprocess.run(command, check=True, capture_output=True)
    return rig


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--runs", type=int, default=15)
    options = parser.parse_args()
    print(f"backend: {perfuse.backend()}; numpy {np.__version__}; python {sys.version.split()[0]}; "
          f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f}")
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        rig_path = build_rig(Path(folder), options.size)
        weights = {"joy": 0.5, "anger": 0.3, "fear": 0.4, "sadness": -0.1}
        rigs = {}
        for name, backend in (("native", perfuse), ("numpy", _numpy)):
            rows.append((f"Rig.load {options.size}²", name, median_seconds(lambda: backend.Rig.load(rig_path), 5)))
            rigs[name] = backend.Rig.load(rig_path)
        for name, rig in rigs.items():
            rows.append((f"Rig.evaluate {options.size}², 4 weights", name,
                         median_seconds(lambda: rig.evaluate(weights, clamp_negative=True), options.runs)))
        for name, rig in rigs.items():
            rows.append((f"Rig.evaluate_output haemoglobin {options.size}²", name,
                         median_seconds(lambda: rig.evaluate_output("haemoglobin", weights), max(3, options.runs // 3))))
        for name, rig in rigs.items():
            rows.append(("Rig.wheel_weights", name, median_seconds(lambda: rig.wheel_weights(0.3, 0.4), options.runs)))
    if ICT_FACE.is_dir():
        rest, uvs, sizes, corners, corner_uvs = read_obj_with_uvs(ICT_FACE / "neutral.obj")
        frame = read_obj_with_uvs(ICT_FACE / "jawOpen.obj")[0]
        for name, backend in (("native", perfuse), ("numpy", _numpy)):
            rows.append((f"Divergence() ICT face ({len(rest)} vertices)", name,
                         median_seconds(lambda: backend.Divergence(rest, sizes, corners), 5)))
            divergence = backend.Divergence(rest, sizes, corners)
            rows.append(("Divergence.per_vertex ICT face", name,
                         median_seconds(lambda: divergence.per_vertex(frame), options.runs)))
        # per_texel: the first call rasterises the UV layout, later ones (same layout) bake only.
        for name, backend in (("native", perfuse), ("numpy", _numpy)):
            divergence = backend.Divergence(rest, sizes, corners)
            start = time.perf_counter()
            divergence.per_texel(frame, uvs, corner_uvs, options.size, 2)
            rows.append((f"Divergence.per_texel ICT {options.size}², first (raster)", name,
                         time.perf_counter() - start))
            rows.append((f"Divergence.per_texel ICT {options.size}², next frames", name,
                         median_seconds(lambda: divergence.per_texel(frame, uvs, corner_uvs, options.size, 2), 5)))
    else:
        print(f"(no ICT face at {ICT_FACE}: divergence not measured)")
    native = {what: seconds for what, name, seconds in rows if name == "native"}
    print(f"{'what':48} {'backend':8} {'median ms':>10} {'numpy / native':>15}")
    for what, name, seconds in rows:
        ratio = f"{seconds / native[what]:.1f}" if name == "numpy" and what in native else ""
        print(f"{what:48} {name:8} {seconds * 1e3:10.2f} {ratio:>15}")


if __name__ == "__main__":
    main()
