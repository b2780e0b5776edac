"""Denoising of the main job's Cycles renders (Debian's Blender has no OpenImageDenoise): an edge-avoiding
à-trous wavelet filter (Dammertz et al. 2010, "Edge-avoiding À-Trous wavelet transform for fast global
illumination filtering") applied to the light passes only, never to the colour passes, so the albedo's
detail (melanin, vessels, the flush) stays as rendered. Pure numpy.

    image = Combined + Σ_kind (filtered(light_kind) − light_kind) × colour_kind,   kind ∈ {Diff, Gloss}

with light_kind = kind Direct + kind Indirect (Cycles puts subsurface scattering in the diffuse passes).
The filter stops at changes of the normal (x, y), of the depth and of the object index, so nothing is
smoothed across a silhouette or from the eyes onto the skin. Each level is separable (x, then y), a B3
spline of 5 taps at a step of 2^level.
"""
import numpy as np

B3 = np.array([1 / 16, 1 / 4, 3 / 8, 1 / 4, 1 / 16], np.float32)
GUIDE_SIGMA = 0.15  # in normal units; depth enters as 20 per metre, the object index as 10 per index


def read_passes(perfuse, path):
    """{pass: H × W × C float32} from a Blender multilayer EXR (view layer "ViewLayer")."""
    image = perfuse.load(path)
    names, values = image.channel_names, image.array

    def channels(name, suffixes):
        return np.stack([values[names.index(f"ViewLayer.{name}.{s}")] for s in suffixes], axis=-1)

    passes = {name: channels(name, "RGB") for name in
              ("DiffCol", "DiffDir", "DiffInd", "GlossCol", "GlossDir", "GlossInd")}
    passes["Combined"] = channels("Combined", "RGBA")
    passes["Normal"] = channels("Normal", "XYZ")
    passes["Depth"] = values[names.index("ViewLayer.Depth.Z")]
    passes["IndexOB"] = values[names.index("ViewLayer.IndexOB.X")]
    return passes


def edge_avoiding_atrous(light, guide, levels):
    """`levels` levels of the separable edge-avoiding à-trous filter of `light` (H × W × 3) guided by
    `guide` (H × W × G)."""
    out = light.astype(np.float32)
    guide = guide.astype(np.float32)
    for level in range(levels):
        step = 2 ** level
        for axis in (0, 1):
            pad = [(0, 0)] * 3
            pad[axis] = (2 * step, 2 * step)
            padded, padded_guide = np.pad(out, pad, mode="edge"), np.pad(guide, pad, mode="edge")
            n = out.shape[axis]
            total = np.zeros_like(out)
            weights = np.zeros(out.shape[:2], np.float32)
            for k, tap in enumerate(B3):
                start = (k * step)
                window = (slice(start, start + n), slice(None)) if axis == 0 else (slice(None), slice(start, start + n))
                g = padded_guide[window]
                w = tap * np.exp(-((g - guide) ** 2).sum(axis=-1) / (2 * GUIDE_SIGMA ** 2))
                total += w[..., None] * padded[window]
                weights += w
            out = total / weights[..., None]
    return out


def denoised(passes, diffuse_levels=4, glossy_levels=2):
    """Linear RGB (H × W × 3) of the render with its light passes filtered."""
    guide = np.concatenate([passes["Normal"][..., :2],
                            (20 * passes["Depth"] + 10 * passes["IndexOB"])[..., None]], axis=-1)
    guide = np.where(np.isfinite(guide), guide, 1e3)  # the background's depth is infinite
    image = passes["Combined"][..., :3].astype(np.float32).copy()
    for kind, levels in (("Diff", diffuse_levels), ("Gloss", glossy_levels)):
        light = passes[kind + "Dir"] + passes[kind + "Ind"]
        image += (edge_avoiding_atrous(light, guide, levels) - light) * passes[kind + "Col"]
    return image


def display(linear, exposure_stops=-0.5):
    """Blender's "Standard" view: scene-linear Rec.709 × 2^exposure, clipped, sRGB-encoded."""
    c = np.clip(linear * 2.0 ** exposure_stops, 0, 1)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
