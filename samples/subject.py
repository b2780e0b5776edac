"""The sample subject painted on the ICT face: melanin, haemoglobin and β in the face's own UV layout, the
six wheel emotions as ARKit combinations, and the per-texel geometry the photos need. Pure numpy (no
perfuse, no bpy); samples/README.md states the model and its numbers.

Every field is a function of the neutral face's 3D surface point (cm; the face looks down +z, y up, the
subject's left at +x), evaluated at each texel through the UV raster, so the maps follow the anatomy,
carry no tiling and no seams, and are the same in both UV tiles where the charts meet.
"""
import math
from dataclasses import dataclass

import numpy as np

# The six Ekman emotions of the wheel as ARKit-target combinations (EMFACS prototypes: the action units
# each emotion shows, mapped onto the ARKit targets that move them). Weights are shape-key values.
EMOTIONS = {
    "joy": {"mouthSmile_L": 1.0, "mouthSmile_R": 1.0, "cheekSquint_L": 0.8, "cheekSquint_R": 0.8},
    "surprise": {"browInnerUp_L": 1.0, "browInnerUp_R": 1.0, "browOuterUp_L": 1.0, "browOuterUp_R": 1.0,
                 "jawOpen": 0.5},
    "fear": {"browInnerUp_L": 1.0, "browInnerUp_R": 1.0, "browDown_L": 0.3, "browDown_R": 0.3,
             "mouthStretch_L": 1.0, "mouthStretch_R": 1.0, "jawOpen": 0.2},
    "sadness": {"browInnerUp_L": 0.8, "browInnerUp_R": 0.8, "browDown_L": 0.3, "browDown_R": 0.3,
                "mouthFrown_L": 1.0, "mouthFrown_R": 1.0, "mouthShrugLower": 0.6},
    "disgust": {"noseSneer_L": 1.0, "noseSneer_R": 1.0, "mouthUpperUp_L": 0.7, "mouthUpperUp_R": 0.7,
                "browDown_L": 0.4, "browDown_R": 0.4, "cheekSquint_L": 0.4, "cheekSquint_R": 0.4},
    "anger": {"browDown_L": 1.0, "browDown_R": 1.0, "mouthPress_L": 0.8, "mouthPress_R": 0.8,
              "noseSneer_L": 0.3, "noseSneer_R": 0.3, "cheekSquint_L": 0.3, "cheekSquint_R": 0.3},
}
# The wheel (docs/rig.md, the default wheel): Plutchik's order without trust and anticipation.
WHEEL_DEGREES = {"joy": 0, "fear": 60, "surprise": 120, "sadness": 180, "disgust": 240, "anger": 300}

# Where the regions sit on the neutral face (cm), from its own geometry: the eye and mouth openings are
# boundary loops of the mesh, the nose tip its most forward point (see samples/README.md).
EYES = np.array([[3.17, 3.48, 9.07], [-3.17, 3.48, 9.07]])
MOUTH = np.array([0.0, -3.36, 10.32])

# (centre, half-axes of the ellipsoid (cm), amount) of each region of the neutral haemoglobin, as a
# factor exp(amount · g) with g a smooth bump in that ellipsoid; mirrored regions list both sides.
HAEMOGLOBIN_REGIONS = [
    ("cheeks", [(4.3, -0.3, 9.4), (-4.3, -0.3, 9.4)], (2.0, 1.8, 2.2), 0.75),
    ("nose", [(0.0, 0.6, 12.2)], (1.5, 2.0, 1.6), 0.70),
    ("nasal alae", [(1.4, -0.6, 11.2), (-1.4, -0.6, 11.2)], (0.9, 0.8, 1.0), 0.45),
    ("ears", [(8.1, 1.2, 0.4), (-8.1, 1.2, 0.4)], (1.6, 3.0, 2.4), 0.55),
    ("forehead", [(0.0, 8.0, 10.0)], (5.0, 2.8, 3.5), -0.40),
    ("chin", [(0.0, -7.2, 10.6)], (2.0, 1.4, 1.6), -0.35),
    ("neck and scalp", [(0.0, -13.0, 2.0), (0.0, 13.0, 0.0)], (8.0, 3.5, 8.0), -0.25),
]
# β (haemoglobin per unit surface divergence): positive over most of the face (stretched skin fills,
# compressed skin drains), negative where muscles bunch the skin into bulges that fill (docs/science.md §7, §6).
# (name, centres, half-axes (cm), strength: the share of BETA_BUNCH at the centre)
BUNCHING_REGIONS = [
    ("cheeks (malar fat pads, zygomatic bulge)", [(4.0, -1.2, 9.3), (-4.0, -1.2, 9.3)], (1.9, 2.1, 2.4), 1.0),
    ("brows and glabella", [(0.0, 4.9, 10.8), (2.8, 5.4, 10.0), (-2.8, 5.4, 10.0)], (1.3, 1.0, 1.5), 0.5),
    ("nose bridge", [(0.0, 2.2, 11.6)], (1.0, 1.2, 1.2), 1.0),
    ("chin boss", [(0.0, -6.9, 10.8)], (1.4, 1.1, 1.4), 1.0),
]

# Physiological states (docs/rig.md "States"): a per-texel gain on the haemoglobin, G = 1 + base +
# Σ amount · bump over facial regions (bumps as above, ≈ 1 at a region's centre). The thesis (thesis §3.7,
# Fig 3.22; Fig 5.3) measured exercise (nine flights of stairs) and alcohol (500 ml of beer over an hour)
# at five points and found the rise "distinctly different" from point to point, "not a scalar rise across
# the face"; it gives no per-region numbers we can use. Every number below is the project's illustrative
# choice, following the common clinical picture: after exercise the face flushes for heat loss, most on the
# cheeks and forehead, then the ears, least on the nose and chin; the alcohol flush is strongest on the
# cheeks, the nose, the ears and round the eyes, with little on the forehead and chin.
# (base rise, [(region, centres, half-axes (cm), amount)])
STATES = {
    "exercise": (0.12, [
        ("cheeks", [(4.3, -0.3, 9.4), (-4.3, -0.3, 9.4)], (2.4, 2.2, 2.6), 0.60),
        ("forehead", [(0.0, 8.0, 10.0)], (5.0, 2.6, 3.5), 0.50),
        ("ears", [(8.1, 1.2, 0.4), (-8.1, 1.2, 0.4)], (1.6, 3.0, 2.4), 0.35),
        ("neck", [(0.0, -13.0, 2.0)], (8.0, 3.5, 8.0), 0.25),
        ("nose", [(0.0, 0.6, 12.2)], (1.5, 2.0, 1.6), 0.12),
        ("chin", [(0.0, -7.2, 10.6)], (2.0, 1.4, 1.6), 0.10),
    ]),
    "alcohol": (0.06, [
        ("cheeks", [(4.3, -0.3, 9.4), (-4.3, -0.3, 9.4)], (2.2, 2.0, 2.4), 0.55),
        ("nose", [(0.0, 0.6, 12.2)], (1.6, 2.2, 1.8), 0.50),
        ("ears", [(8.1, 1.2, 0.4), (-8.1, 1.2, 0.4)], (1.6, 3.0, 2.4), 0.45),
        ("round the eyes", [(3.17, 3.48, 9.07), (-3.17, 3.48, 9.07)], (1.8, 1.3, 1.6), 0.30),
        ("neck", [(0.0, -13.0, 2.0)], (8.0, 3.5, 8.0), 0.30),
        ("forehead", [(0.0, 8.0, 10.0)], (5.0, 2.8, 3.5), 0.08),
    ]),
}

# Values (volume fractions) in the ranges `perfuse skin fit` reports for the 50 NIST subjects with the
# default preset (docs/skin_fit.md: Cm 0.045–0.219, median 0.066; Ch 0.0054–0.0453, median 0.0118).
MELANIN_BASE = 0.060
HAEMOGLOBIN_BASE = 0.0150
LIP_HAEMOGLOBIN = 0.044  # the vermilion's plateau
MELANIN_RANGE = (0.045, 0.219)  # every neutral texel is kept inside the measured ranges
HAEMOGLOBIN_RANGE = (0.0055, 0.045)
BETA_STRETCH = 1.5  # β / H_neutral where skin stretches or compresses
BETA_BUNCH = -4.5  # β / H_neutral at the centre of a bunching region


# ---- UV raster -------------------------------------------------------------------------------------

@dataclass
class Raster:
    """Which neutral-face point every texel shows (texel centres, row 0 at the top, v up, as the core's
    rasterize_uv). triangle: H × W (−1 outside every chart); barycentric: H × W × 3."""
    triangle: np.ndarray
    barycentric: np.ndarray
    triangle_vertices: np.ndarray  # #T by 3

    @property
    def covered(self):
        return self.triangle >= 0

    def interpolate(self, per_vertex):
        """Per-vertex values (#V or #V × C) at the covered texels, NaN elsewhere."""
        values = per_vertex[self.triangle_vertices[np.maximum(self.triangle, 0)]]  # H × W × 3 (× C)
        b = self.barycentric if values.ndim == 3 else self.barycentric[..., None]
        out = (values * b).sum(axis=2)
        out[~self.covered] = np.nan
        return out


def rasterize(face, size):
    """The face's fan triangles (sample UVs) over a size × size texture. A texel inside several
    triangles (shared edges) goes to the last one; the core's raster breaks such ties by depth, which
    changes nothing at a shared edge (both give the same point)."""
    tri_vertices, tri_uvs = face.triangles()
    uv = face.sample_uvs[tri_uvs]  # T × 3 × 2
    px = uv[..., 0] * size - 0.5
    py = (1 - uv[..., 1]) * size - 0.5
    x0 = np.clip(np.floor(px.min(1)).astype(int), 0, size - 1)
    x1 = np.clip(np.ceil(px.max(1)).astype(int), 0, size - 1)
    y0 = np.clip(np.floor(py.min(1)).astype(int), 0, size - 1)
    y1 = np.clip(np.ceil(py.max(1)).astype(int), 0, size - 1)
    nx, ny = x1 - x0 + 1, y1 - y0 + 1
    count = nx * ny
    t = np.repeat(np.arange(len(px)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    X, Y = x0[t] + k % nx[t], y0[t] + k // nx[t]
    ax, ay, bx, by, cx, cy = px[t, 0], py[t, 0], px[t, 1], py[t, 1], px[t, 2], py[t, 2]
    d = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
    valid = np.abs(d) > 1e-12
    d = np.where(valid, d, 1.0)
    l0 = ((by - cy) * (X - cx) + (cx - bx) * (Y - cy)) / d
    l1 = ((cy - ay) * (X - cx) + (ax - cx) * (Y - cy)) / d
    l2 = 1 - l0 - l1
    inside = valid & (l0 >= -1e-7) & (l1 >= -1e-7) & (l2 >= -1e-7)
    triangle = -np.ones((size, size), np.int64)
    barycentric = np.zeros((size, size, 3))
    triangle[Y[inside], X[inside]] = t[inside]
    barycentric[Y[inside], X[inside]] = np.stack([l0, l1, l2], axis=1)[inside]
    return Raster(triangle, barycentric, tri_vertices)


def fill_outside(values, covered, smoothing=6):
    """Push-pull fill: texels outside the charts get a smooth continuation of the values inside (so that
    disc statistics, bilinear lookups and the photos see no background edge). Size: a power of two."""
    levels = [(np.where(covered, values, 0.0), covered.astype(float))]
    while levels[-1][0].shape[0] > 1:
        v, w = levels[-1]
        h = v.shape[0] // 2
        levels.append((v.reshape(h, 2, h, 2).sum(axis=(1, 3)), w.reshape(h, 2, h, 2).sum(axis=(1, 3))))
    estimate = None
    for v, w in reversed(levels):
        mean = v / np.maximum(w, 1e-12)
        if estimate is None:
            estimate = mean
        else:
            up = np.repeat(np.repeat(estimate, 2, axis=0), 2, axis=1)
            padded = np.pad(up, 1, mode="edge")  # one 3 × 3 tent pass: the upsampling's blocks softened
            up = (padded[:-2, 1:-1] + padded[2:, 1:-1] + padded[1:-1, :-2] + padded[1:-1, 2:] + 4 * up) / 8
            estimate = np.where(w > 0, mean, up)
    # Soften the blocks of the coarse levels outside the charts (the inside is kept exactly).
    for _ in range(smoothing):
        padded = np.pad(estimate, 1, mode="edge")
        blurred = (padded[:-2, 1:-1] + padded[2:, 1:-1] + padded[1:-1, :-2] + padded[1:-1, 2:] + estimate) / 5
        estimate = np.where(covered, values, blurred)
    return np.where(covered, values, estimate)


# ---- noise on the surface --------------------------------------------------------------------------

def gradient_noise(points, frequency, seed):
    """Perlin gradient noise of 3D points (cm) at `frequency` (cycles per cm), about −1…1."""
    rng = np.random.default_rng(seed)
    permutation = rng.permutation(256)
    gradients = rng.normal(size=(256, 3))
    gradients /= np.linalg.norm(gradients, axis=1, keepdims=True)
    p = points * frequency + rng.uniform(0, 256, 3)
    cell = np.floor(p).astype(np.int64)
    f = p - cell
    fade = f * f * f * (f * (f * 6 - 15) + 10)
    total = 0.0
    for corner in np.ndindex(2, 2, 2):
        c = cell + corner
        h = permutation[(permutation[(permutation[c[:, 0] & 255] + c[:, 1]) & 255] + c[:, 2]) & 255]
        dot = (gradients[h] * (f - corner)).sum(axis=1)
        weight = np.prod(np.where(np.array(corner) == 1, fade, 1 - fade), axis=1)
        total = total + weight * dot
    return total * 1.6


def fractal_noise(points, frequency, octaves, seed, gain=0.5):
    total, amplitude, norm = 0.0, 1.0, 0.0
    for octave in range(octaves):
        total = total + amplitude * gradient_noise(points, frequency * 2 ** octave, seed + octave)
        norm += amplitude
        amplitude *= gain
    return total / norm


def bump(points, centres, half_axes):
    """Sum over centres of a smooth bump exp(−r²/2) of the ellipsoidal distance r."""
    a = np.array(half_axes, float)
    return sum(np.exp(-0.5 * (((points - np.array(c)) / a) ** 2).sum(axis=1)) for c in centres)


def lip_weight(points):
    """1 on the vermilion, 0 off it, from the mouth line of the neutral face: the lips span the mouth's
    width (corners at x = ±2.4 cm), the upper lip 0.85 cm and the lower 1.15 cm high at the middle,
    narrowing to the corners; front of the face only (z > 9.5 cm). A soft border of about 1.5 mm."""
    x, y = points[:, 0], points[:, 1] - MOUTH[1]
    across = np.clip(1 - (x / 2.4) ** 2, 0, 1) ** 0.5
    half_height = np.where(y > 0, 0.85, 1.15) * across
    return np.clip((half_height - np.abs(y)) / 0.15 + 0.5, 0, 1) * (points[:, 2] > 9.5)


# ---- the maps --------------------------------------------------------------------------------------

def subject_maps(face, raster, seed=21):
    """Melanin, neutral haemoglobin and β over the texture (size × size each, filled outside the charts)
    plus the coverage mask."""
    covered = raster.covered
    points = raster.interpolate(face.neutral)[covered]  # N × 3 surface points (cm)

    # Haemoglobin: a base level, regional factors, a mottled capillary bed and fine vessels.
    log_factor = sum(amount * bump(points, centres, axes) for _, centres, axes, amount in HAEMOGLOBIN_REGIONS)
    mottling = fractal_noise(points, 0.35, 4, seed)
    vessels = np.exp(-(fractal_noise(points, 0.55, 3, seed + 10) / 0.035) ** 2)  # thin ridges
    redness = bump(points, HAEMOGLOBIN_REGIONS[0][1] + HAEMOGLOBIN_REGIONS[1][1], (2.0, 2.0, 2.5))
    haemoglobin = HAEMOGLOBIN_BASE * np.exp(log_factor + 0.16 * mottling) * (1 + (0.06 + 0.4 * redness) * vessels)
    lips = lip_weight(points)
    haemoglobin = haemoglobin * (1 - lips) + LIP_HAEMOGLOBIN * np.exp(0.1 * mottling) * lips

    # Melanin: fine variation at several scales, freckles, darker round the eyes, lighter lips.
    fine = fractal_noise(points, 0.6, 5, seed + 20)
    broad = fractal_noise(points, 0.12, 2, seed + 30)
    sun = np.clip(bump(points, [(0.0, 1.0, 12.0), (3.5, 0.5, 9.8), (-3.5, 0.5, 9.8), (0.0, 8.0, 10.0)],
                       (2.6, 2.2, 2.6)), 0, 1)  # the nose, the cheekbones and the forehead
    freckles = np.clip((fractal_noise(points, 2.8, 2, seed + 40) - 0.3) / 0.2, 0, 1) ** 2 * sun
    periorbital = bump(points, EYES, (1.6, 1.1, 1.4))
    melanin = MELANIN_BASE * np.exp(0.10 * broad + 0.07 * fine + 0.22 * periorbital + 0.08 * sun) \
        * (1 + 0.35 * freckles) * (1 - 0.25 * lips)
    melanin = np.clip(melanin, *MELANIN_RANGE)
    haemoglobin = np.clip(haemoglobin, *HAEMOGLOBIN_RANGE)

    # β relative to the local blood content: stretch fills and compression drains (β > 0), except where
    # muscles bunch the skin into bulges, which fill (β < 0).
    bunching = np.clip(sum(bump(points, centres, axes) for _, centres, axes, _ in BUNCHING_REGIONS), 0, 1)
    strength = sum(k * bump(points, centres, axes) for _, centres, axes, k in BUNCHING_REGIONS) / \
        np.maximum(sum(bump(points, centres, axes) for _, centres, axes, _ in BUNCHING_REGIONS), 1e-9)
    relative = BETA_STRETCH * (1 + 0.2 * fractal_noise(points, 0.3, 2, seed + 50))
    relative = relative * (1 - bunching) + BETA_BUNCH * strength * bunching
    beta = relative * haemoglobin

    maps = {}
    for name, values in (("melanin", melanin), ("haemoglobin", haemoglobin), ("beta", beta)):
        image = np.full(covered.shape, np.nan)
        image[covered] = values
        maps[name] = fill_outside(image, covered)
    return maps["melanin"], maps["haemoglobin"], maps["beta"], covered


def state_gains(face, raster):
    """{state: gain map} (size × size, filled outside the charts) of every preset in STATES, from the
    neutral face's surface point at each texel."""
    covered = raster.covered
    points = raster.interpolate(face.neutral)[covered]
    gains = {}
    for name, (base, regions) in STATES.items():
        gain = 1.0 + base + sum(amount * np.clip(bump(points, centres, axes), 0, 1)
                                for _, centres, axes, amount in regions)
        image = np.full(covered.shape, np.nan)
        image[covered] = gain
        gains[name] = fill_outside(image, covered)
    return gains


def vertex_normals(positions, triangle_vertices):
    """Area-weighted unit normals per vertex (#V by 3)."""
    p = positions[triangle_vertices]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normals = np.zeros_like(positions)
    for k in range(3):
        np.add.at(normals, triangle_vertices[:, k], n)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


# The photo light of the UV-space capture: a large frontal source above the camera plus the ring of
# cross-polarised flashes round it (an ambient term), as shading = AMBIENT + KEY · max(0, n · l).
PHOTO_LIGHT = np.array([0.25, 0.45, 1.0]) / np.linalg.norm([0.25, 0.45, 1.0])
AMBIENT, KEY = 0.35, 0.65


def shading(positions, raster):
    """The Lambertian shading of a pose under the photo light, per texel (filled outside the charts)."""
    n = raster.interpolate(vertex_normals(positions, raster.triangle_vertices))
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    lambert = AMBIENT + KEY * np.clip(n @ PHOTO_LIGHT, 0, 1)
    return fill_outside(np.where(raster.covered, lambert, np.nan), raster.covered)


def wheel_walk(frames, radius=0.9):
    """Weights of the six emotions along a walk from the centre of the wheel, once around and back to
    the centre (the barycentric wheel of docs/rig.md, mirrored here for the shape keys)."""
    spokes = sorted(WHEEL_DEGREES.items(), key=lambda kv: kv[1])
    rows = []
    for f in range(frames):
        angle = 2 * math.pi * f / frames
        r = radius * math.sin(math.pi * f / max(frames - 1, 1)) ** 0.5
        rows.append(wheel_weights(spokes, r * math.cos(angle), r * math.sin(angle)))
    return rows


def performance(frames, radius=0.95, first_degrees=15.0):
    """An expressive walk for the renders: once around the wheel near its rim, every frame a blend of two
    neighbouring emotions (the first at 15°: mostly joy, some fear)."""
    spokes = sorted(WHEEL_DEGREES.items(), key=lambda kv: kv[1])
    rows = []
    for f in range(frames):
        angle = math.radians(first_degrees + 360.0 * f / frames)
        rows.append(wheel_weights(spokes, radius * math.cos(angle), radius * math.sin(angle)))
    return rows


def wheel_weights(spokes, x, y):
    """The core's wheel_weights (docs/rig.md): barycentric in the sector (centre, a, b)."""
    weights = {name: 0.0 for name, _ in spokes}
    if x * x + y * y < 1e-18:
        return weights
    angle = math.degrees(math.atan2(y, x)) % 360
    for (a, da), (b, db) in zip(spokes, spokes[1:] + spokes[:1]):
        span = (db - da) % 360
        if (angle - da) % 360 <= span:
            pa = np.array([math.cos(math.radians(da)), math.sin(math.radians(da))])
            pb = np.array([math.cos(math.radians(db)), math.sin(math.radians(db))])
            wa, wb = np.linalg.solve(np.stack([pa, pb], axis=1), [x, y])
            total = wa + wb
            if total > 1:
                wa, wb = wa / total, wb / total
            weights[a], weights[b] = float(wa), float(wb)
            return weights
    return weights
