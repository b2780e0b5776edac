#!/usr/bin/env python3
"""Makes a synthetic skin albedo texture through the Perfuse binding (the demo's input until the
bundled sample subject exists): a linear-Rec.709 skin tone, with smooth melanin-like variation,
blotchy redness where blood pools, and fine vessel-like streaks. Deterministic (fixed seed).

    demo_texture.py OUT.exr [--size N]
"""
import argparse
import sys

import numpy as np

import perfuse


def smooth_noise(rng, size, cells):
    """Value noise: a cells × cells random grid upsampled bicubically-ish by separable cosine blending."""
    grid = rng.random((cells + 1, cells + 1))
    t = np.linspace(0, cells, size, endpoint=False)
    i = t.astype(int)
    f = (1 - np.cos(np.pi * (t - i))) / 2
    rows = grid[i] * (1 - f)[:, None] + grid[i + 1] * f[:, None]
    return rows[:, i] * (1 - f)[None, :] + rows[:, i + 1] * f[None, :]


def skin_albedo(size, seed=7):
    rng = np.random.default_rng(seed)
    base = np.array([0.52, 0.33, 0.26], dtype=np.float64)  # linear Rec.709, a light skin tone
    melanin = 0.85 + 0.3 * smooth_noise(rng, size, 6)
    redness = smooth_noise(rng, size, 12) ** 3
    y, x = np.mgrid[0:size, 0:size] / size
    vessels = np.exp(-((np.sin(23 * x + 7 * smooth_noise(rng, size, 4)) * 0.5 + 0.5 - y) ** 2) / 0.0005)
    blood = 0.6 * redness + 0.25 * vessels
    rgb = base[:, None, None] / melanin[None]
    rgb[1:] *= 1 - 0.35 * blood[None]  # haemoglobin absorbs green and blue far more than red
    return np.clip(rgb, 0, 1).astype(np.float32)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out")
    parser.add_argument("--size", type=int, default=512)
    args = parser.parse_args()
    albedo = perfuse.Map.from_array(skin_albedo(args.size), ["R", "G", "B"], color_space="Linear Rec.709")
    albedo.save(args.out, pixel_type="half")
    print(f"made {args.out} ({args.size} x {args.size}, linear Rec.709 albedo, perfuse {perfuse.version()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
