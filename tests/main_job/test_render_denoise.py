"""scripts/render_denoise.py: the edge-avoiding à-trous filter of the renders' light passes removes noise
within a surface, keeps an edge between surfaces, and leaves the colour passes' detail alone."""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import render_denoise  # noqa: E402


def passes(light, colour, normal, index, seed=1):
    h, w = light.shape[:2]
    rng = np.random.default_rng(seed)
    noisy = light * (1 + 0.5 * rng.standard_normal(light.shape)).astype(np.float32)
    zeros = np.zeros((h, w, 3), np.float32)
    combined = np.concatenate([noisy * colour, np.ones((h, w, 1), np.float32)], axis=-1)
    return {"Combined": combined, "DiffDir": noisy, "DiffInd": zeros, "DiffCol": colour,
            "GlossDir": zeros, "GlossInd": zeros, "GlossCol": zeros, "Normal": normal,
            "Depth": np.ones((h, w), np.float32), "IndexOB": index}


def test_noise_within_a_surface_drops_and_an_edge_between_surfaces_stays():
    h, w = 96, 96
    light = np.ones((h, w, 3), np.float32)
    light[:, w // 2:] = 0.25  # the right half is another object, darker
    index = np.zeros((h, w), np.float32)
    index[:, w // 2:] = 2
    normal = np.zeros((h, w, 3), np.float32)
    normal[..., 2] = 1
    colour = np.full((h, w, 3), 0.5, np.float32)
    colour[::7, :] = 0.2  # fine albedo detail (every 7th row)
    image = render_denoise.denoised(passes(light, colour, normal, index))
    truth = light * colour
    inner = (slice(8, h - 8), slice(8, w // 2 - 8))
    noisy = passes(light, colour, normal, index)["Combined"][..., :3]
    # The noise (σ = 50 % per pixel) drops more than fivefold inside the surface.
    assert np.std(image[inner] - truth[inner]) < 0.2 * np.std(noisy[inner] - truth[inner])
    # Nothing crosses the object edge: each side keeps its own level right up to it.
    assert abs(image[8:-8, w // 2 - 1].mean() / colour[8:-8, w // 2 - 1].mean() - 1.0) < 0.05
    assert abs(image[8:-8, w // 2].mean() / colour[8:-8, w // 2].mean() - 0.25) < 0.02
    # The albedo's rows of detail survive: they are in the colour pass, which is never filtered.
    rows = image[:, 8:w // 2 - 8].mean(axis=1)
    detail = [rows[r] for r in range(8, h - 8) if r % 7 == 0]
    assert np.allclose(detail, 0.2, atol=0.03)  # light 1 × colour 0.2, not blurred into its 0.5 neighbours


def test_display_is_blenders_standard_view():
    linear = np.array([0.0, 0.0031308, 0.18, 1.0, 4.0], np.float32)
    shown = render_denoise.display(linear, exposure_stops=0.0)
    assert np.allclose(shown, [0.0, 0.04045, 0.4614, 1.0, 1.0], atol=1e-3)
    assert np.allclose(render_denoise.display(np.float32(0.36), -1.0), shown[2], atol=1e-6)
