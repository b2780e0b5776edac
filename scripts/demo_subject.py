#!/usr/bin/env python3
"""Makes the demo's synthetic subject through the Perfuse binding (until the bundled sample subject of
issue 11 exists): neutral melanin and haemoglobin maps in UV space with a vascular pattern, one
haemoglobin map per Ekman expression (regional flushing and draining, global gains left to the rig),
and a weights curve that walks the face through joy, anger and fear. Deterministic (fixed seed).

    demo_subject.py OUT_DIR [--size N] [--frames N]
"""
import argparse
import sys
from pathlib import Path

import numpy as np

import perfuse


def smooth_noise(rng, size, cells):
    """Value noise: a cells × cells random grid blended with a cosine ramp."""
    grid = rng.random((cells + 1, cells + 1))
    t = np.linspace(0, cells, size, endpoint=False)
    i = t.astype(int)
    f = (1 - np.cos(np.pi * (t - i))) / 2
    rows = grid[i] * (1 - f)[:, None] + grid[i + 1] * f[:, None]
    return rows[:, i] * (1 - f)[None, :] + rows[:, i + 1] * f[None, :]


def blob(size, u, v, radius):
    """A soft disc at (u, v) in UV units [0, 1], v up."""
    y, x = np.mgrid[0:size, 0:size]
    du, dv = (x + 0.5) / size - u, 1 - (y + 0.5) / size - v
    return np.exp(-(du * du + dv * dv) / (2 * radius * radius))


def subject(size, seed=7):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    melanin = 0.04 * (0.8 + 0.4 * smooth_noise(rng, size, 6)) + 0.01 * smooth_noise(rng, size, 40)
    vessels = np.exp(-((np.sin(23 * x + 7 * smooth_noise(rng, size, 4)) * 0.5 + 0.5 - y) ** 2) / 0.0004)
    cheeks = blob(size, 0.3, 0.45, 0.09) + blob(size, 0.7, 0.45, 0.09)
    neutral = 0.02 + 0.01 * smooth_noise(rng, size, 10) + 0.03 * vessels + 0.015 * cheeks
    forehead, chin = blob(size, 0.5, 0.8, 0.15), blob(size, 0.5, 0.15, 0.1)
    nose, eyes = blob(size, 0.5, 0.5, 0.06), blob(size, 0.35, 0.6, 0.05) + blob(size, 0.65, 0.6, 0.05)
    expressions = {  # local perfusion: a scaling of the neutral's vascular pattern (SPEC §7)
        "joy": neutral * (1 + 1.2 * cheeks),
        "anger": neutral * (1 + 1.0 * forehead + 0.6 * cheeks),
        "fear": neutral * (1 - 0.5 * cheeks - 0.4 * chin),
        "sadness": neutral * (1 + 0.4 * eyes + 0.2 * nose),
        "surprise": neutral * (1 - 0.25 * forehead),
        "disgust": neutral * (1 + 0.5 * nose),
    }
    return melanin, neutral, expressions


def weights_curve(frames):
    """frame, then one column per expression: neutral → joy → anger → fear → neutral."""
    keys = [(0, {}), (frames // 4, {"joy": 1}), (frames // 2, {"anger": 1}), (3 * frames // 4, {"fear": 1}),
            (frames - 1, {})]
    names = ["joy", "anger", "fear"]
    lines = ["frame," + ",".join(names)]
    for frame, weights in keys:
        lines.append(f"{frame}," + ",".join(str(weights.get(name, 0)) for name in names))
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--frames", type=int, default=24)
    args = parser.parse_args()
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    melanin, neutral, expressions = subject(args.size)
    for name, values in [("neutral_melanin", melanin), ("neutral_haemoglobin", neutral), *expressions.items()]:
        quantity = "melanin" if name == "neutral_melanin" else "haemoglobin"
        m = perfuse.Map.from_array(values.astype(np.float32), [quantity])
        m.unit = "volume fraction"
        m.save(out / f"{name}.exr")
    (out / "weights.csv").write_text(weights_curve(args.frames))
    print(f"made the demo subject in {out}: {args.size}² maps, {len(expressions)} expressions, "
          f"a {args.frames}-frame weights curve (perfuse {perfuse.version()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
