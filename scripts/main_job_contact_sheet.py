"""The main job's contact sheet: the sample's maps on the face's UV layout, with legends (scripts/main_job.py,
stage 7). Three rows of tiles, each the whole UV square (the face tile left, the head-and-neck tile right;
texels outside the charts grey, the charts' borders drawn):

  1  melanin, neutral haemoglobin and β as inverted and fitted from the photos, the truth β, the neutral
     albedo, and the β fit's correlation (where β could be fitted)
  2  the six wheel emotions' albedo with their dynamic haemoglobin (the rig at weight 1)
  3  the same six as haemoglobin change from the neutral (red fills, blue drains)
  4  the physiological states (rig states, docs/rig.md): the neutral's albedo, then after exercise and
     after alcohol (intensity 1), their gain maps by facial region, and exercise's haemoglobin change

and at the bottom the flush's colour: the albedo as blood is added at the fitted saturation, and with the
added blood arterial (the rig's lookup).

Colour bars under rows 1 and 3 give every scale. Labels are drawn by oiiotool with a TrueType font found on
the machine (none found: the sheet is written without text, and the job says so).
"""
import shutil
import subprocess
from pathlib import Path

import numpy as np

TILE = 320
GAP = 8
LABEL = 22  # space above each tile for its title
BAR = 34  # space under a row for its colour bars
SWATCH = 80  # the flush's colour strips at the bottom
EMOTIONS = ("joy", "surprise", "fear", "sadness", "disgust", "anger")
OUTSIDE = 0.22
ALBEDO_DISPLAY_GAIN = 1.5  # albedo tiles brightened for the eye (the renders' light and exposure do the same)
FONT_CANDIDATES = ("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                   "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
                   "/usr/share/fonts/truetype/freefont/FreeSans.ttf")


def resize(image, size):
    """Bilinear resize of an H × W (× C) array to size × size, texel centres aligned."""
    h, w = image.shape[:2]
    ys = np.clip((np.arange(size) + 0.5) * h / size - 0.5, 0, h - 1)
    xs = np.clip((np.arange(size) + 0.5) * w / size - 0.5, 0, w - 1)
    y0, x0 = np.minimum(ys.astype(int), h - 2), np.minimum(xs.astype(int), w - 2)
    ty, tx = ys - y0, xs - x0
    if image.ndim == 3:
        ty, tx = ty[:, None, None], tx[None, :, None]
    else:
        ty, tx = ty[:, None], tx[None, :]
    rows = image[y0] * (1 - ty) + image[y0 + 1] * ty
    return rows[:, x0] * (1 - tx) + rows[:, x0 + 1] * tx


def ramp(values, lo, hi, stops):
    """Piecewise-linear colour ramp: stops [(t, (r, g, b)), ...] over t in [0, 1]; NaN stays NaN."""
    t = np.clip((values - lo) / (hi - lo), 0, 1)
    ts = np.array([s for s, _ in stops])
    colours = np.array([c for _, c in stops], float)
    rgb = np.stack([np.interp(np.nan_to_num(t), ts, colours[:, k]) for k in range(3)], axis=-1)
    return np.where(np.isnan(t)[..., None], np.nan, rgb)


MELANIN = [(0, (0.98, 0.90, 0.80)), (0.5, (0.72, 0.52, 0.34)), (1, (0.30, 0.17, 0.08))]
HAEMOGLOBIN = [(0, (0.05, 0.02, 0.02)), (0.55, (0.75, 0.10, 0.08)), (1, (1.0, 0.85, 0.75))]
DIVERGING = [(0, (0.10, 0.25, 0.85)), (0.5, (0.97, 0.97, 0.97)), (1, (0.85, 0.10, 0.08))]
CORRELATION = [(0, (0.1, 0.1, 0.1)), (0.9, (0.55, 0.55, 0.55)), (1, (1.0, 0.9, 0.3))]


def chart_borders(covered):
    """Texels of the charts that touch a texel outside them (the UV layout's outline)."""
    p = np.pad(covered, 1, mode="constant")
    inner = p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return covered & ~inner


def tile(rgb, covered):
    """One tile: outside the charts (and where a value is NaN) grey, the charts' outline darkened."""
    rgb = np.where(covered[..., None] & np.isfinite(rgb), rgb, OUTSIDE)
    small = resize(rgb, TILE)
    border = resize(chart_borders(covered).astype(float), TILE) > 0.25
    return np.where(border[..., None], small * 0.45, small)


def colour_bar(width, stops, height=10):
    return np.repeat(ramp(np.linspace(0, 1, width), 0, 1, stops)[None], height, axis=0)


def lut_colours(lut, melanin, blood):
    """Colours of an albedo LUT (H × M × 3, the default log axes 0.001–0.5 melanin, 0.001–0.1 blood) at one
    melanin and a range of blood fractions, bilinear in the axes' log positions."""
    rows, columns = lut.shape[:2]
    m = np.log(melanin / 0.001) / np.log(0.5 / 0.001) * (columns - 1)
    h = np.log(np.asarray(blood) / 0.001) / np.log(0.1 / 0.001) * (rows - 1)
    m0, h0 = min(int(m), columns - 2), np.minimum(h.astype(int), rows - 2)
    tm, th = m - m0, (h - h0)[:, None]
    left = lut[h0, m0] * (1 - th) + lut[h0 + 1, m0] * th
    right = lut[h0, m0 + 1] * (1 - th) + lut[h0 + 1, m0 + 1] * th
    return left * (1 - tm) + right * tm


def find_font():
    for path in FONT_CANDIDATES:
        if Path(path).is_file():
            return path
    if shutil.which("fc-match"):
        found = subprocess.run(["fc-match", "-f", "%{file}", "sans"], capture_output=True, text=True).stdout
        if found.endswith((".ttf", ".otf")) and Path(found).is_file():
            return found
    return None


def make(perfuse, job, out, sample, manifest, covered, identifiable):
    load = lambda path: perfuse.load(path).array  # noqa: E731
    maps = out / "maps" / "neutral"
    melanin, haemoglobin = load(maps / "melanin.exr")[0], load(maps / "haemoglobin.exr")[0]
    beta, pcc = np.nan_to_num(load(out / "beta.exr")[0]), np.nan_to_num(load(out / "beta_pcc.exr")[0])
    truth_beta = load(sample / "truth" / "beta.exr")[0]

    def display_albedo(path):
        albedo = perfuse.load(path)
        albedo.array[...] *= ALBEDO_DISPLAY_GAIN
        albedo.transform("sRGB", from_space="Linear Rec.709")
        return np.clip(np.moveaxis(albedo.array, 0, -1), 0, 1)

    previews = out / "previews"
    previews.mkdir(exist_ok=True)
    rows, titles = [[], [], []], [[], [], []]
    for values, stops, lo, hi, title in (
            (melanin, MELANIN, 0.03, 0.15, "melanin (inverted)"),
            (haemoglobin, HAEMOGLOBIN, 0.0, 0.06, "haemoglobin, neutral (inverted)"),
            (np.where(identifiable, beta, np.nan), DIVERGING, -0.06, 0.06, "beta (fitted; grey: not identifiable)"),
            (truth_beta, DIVERGING, -0.06, 0.06, "beta (truth)")):
        rows[0].append(tile(ramp(values, lo, hi, stops), covered))
        titles[0].append(title)
    rows[0].append(tile(display_albedo(out / "albedo_neutral.exr"), covered))
    titles[0].append(f"albedo, neutral (sRGB, x{ALBEDO_DISPLAY_GAIN:g})")
    rows[0].append(tile(ramp(np.abs(pcc), 0, 1, CORRELATION), covered))
    titles[0].append("|PCC| of the beta fit")
    rows.append([])
    titles.append([])
    neutral_rig = None
    with perfuse.Rig.load(out / "sample.perfuse") as rig:
        neutral_rig = rig.evaluate({}).array[0]
        for name in EMOTIONS:
            albedo_path = previews / f"albedo_{name}.exr"
            rig.evaluate_output("albedo", {name: 1.0}).save(albedo_path)
            rows[1].append(tile(display_albedo(albedo_path), covered))
            titles[1].append(f"{name}: albedo, dynamic (x{ALBEDO_DISPLAY_GAIN:g})")
            change = rig.evaluate({name: 1.0}).array[0] - neutral_rig
            rows[2].append(tile(ramp(change, -0.015, 0.015, DIVERGING), covered))
            titles[2].append(f"{name}: haemoglobin change")
        states = [name for name in ("exercise", "alcohol") if name in rig.states]
        if states:
            views = [("neutral", {}, {})] + [(f"after {name}", {}, {name: 1.0}) for name in states]
            for title, weights, intensities in views:
                albedo_path = previews / f"albedo_state_{title.replace(' ', '_')}.exr"
                rig.evaluate_output("albedo", dict(weights, **intensities)).save(albedo_path)
                rows[3].append(tile(display_albedo(albedo_path), covered))
                titles[3].append(f"{title}: albedo (x{ALBEDO_DISPLAY_GAIN:g})")
            for name in states:
                gain = load(sample / manifest["states"][name])[0]
                rows[3].append(tile(ramp(gain, 1.0, 2.0, HAEMOGLOBIN), covered))
                titles[3].append(f"{name}: gain map by region")
            if len(rows[3]) < 6:  # the first state's change, on row 3's scale (its bar above)
                change = rig.evaluate({}, states={states[0]: 1.0}).array[0] - neutral_rig
                rows[3].append(tile(ramp(change, -0.015, 0.015, DIVERGING), covered))
                titles[3].append(f"after {states[0]}: haemoglobin change")

    columns = 6
    width = columns * TILE + (columns + 1) * GAP
    if not rows[3]:  # a rig without states: three rows
        rows.pop()
        titles.pop()
    heights = [LABEL + TILE + BAR, LABEL + TILE + GAP, LABEL + TILE + BAR] + [LABEL + TILE + BAR] * (len(rows) > 3)
    sheet = np.full((sum(heights) + GAP, width, 3), 0.12)
    texts = []
    y = GAP
    for r, row in enumerate(rows):
        for c, image in enumerate(row):
            x = GAP + c * (TILE + GAP)
            sheet[y + LABEL:y + LABEL + TILE, x:x + TILE] = image
            texts.append((x + 2, y + 16, titles[r][c], 14))
        y += heights[r]
    # Colour bars: row 1 under each of its scalar tiles, row 3 one bar under all.
    bars = [(MELANIN, "0.03", "0.15 volume fraction"), (HAEMOGLOBIN, "0", "0.06 volume fraction"),
            (DIVERGING, "-0.06", "+0.06 per unit divergence"), (DIVERGING, "-0.06", "+0.06"),
            None, (CORRELATION, "0", "1 (grey: 0.9, the mask of the beta error)")]
    y_bar = GAP + LABEL + TILE + 4
    for c, bar in enumerate(bars):
        if bar is None:
            continue
        x = GAP + c * (TILE + GAP)
        sheet[y_bar:y_bar + 10, x:x + TILE] = colour_bar(TILE, bar[0])
        texts.append((x, y_bar + 24, bar[1], 12))
        texts.append((x + TILE - 7 * len(bar[2]), y_bar + 24, bar[2], 12))
    y_bar = sum(heights[:2]) + GAP + LABEL + TILE + 4
    sheet[y_bar:y_bar + 10, GAP:width - GAP] = colour_bar(width - 2 * GAP, DIVERGING)
    texts.append((GAP, y_bar + 24, "-0.015 (drains)", 12))
    texts.append((width // 2 - 40, y_bar + 24, "0 (no change)", 12))
    texts.append((width - GAP - 105, y_bar + 24, "+0.015 (fills)", 12))
    if len(rows) > 3:  # the gain maps' bar under their tiles
        y_bar = sum(heights[:3]) + GAP + LABEL + TILE + 4
        for c in range(len(rows[3])):
            if titles[3][c].endswith("gain map by region"):
                x = GAP + c * (TILE + GAP)
                sheet[y_bar:y_bar + 10, x:x + TILE] = colour_bar(TILE, HAEMOGLOBIN)
                texts.append((x, y_bar + 24, "gain 1 (no change)", 12))
                texts.append((x + TILE - 7 * len("2"), y_bar + 24, "2", 12))

    # The flush's colour: albedo at the face's median melanin as the blood rises from its resting level,
    # with every drop at the fitted saturation (γ 0.48, the rest LUT) and with the added blood arterial
    # (the rig's LUT, scripts/main_job.py albedo_lut).
    y_swatch = sheet.shape[0]
    sheet = np.concatenate([sheet, np.full((SWATCH, width, 3), 0.12)], axis=0)
    resting = float(np.median(haemoglobin[covered]))
    blood = np.linspace(resting, 0.06, width - 2 * GAP - 420)
    melanin_median = float(np.median(melanin[covered]))
    for row, (lut_path, title) in enumerate(((out / "albedo" / "lut_default.exr", "added blood at the fitted gamma 0.48"),
                                             (out / "albedo_lut.exr", "added blood arterial (gamma 0.97): the rig"))):
        lut = perfuse.load(lut_path)
        lut.array[...] *= ALBEDO_DISPLAY_GAIN
        lut.transform("sRGB", from_space="Linear Rec.709")
        colours = lut_colours(np.clip(np.moveaxis(lut.array, 0, -1), 0, 1), melanin_median, blood)
        y = y_swatch + 6 + row * 26
        sheet[y:y + 22, GAP + 420:width - GAP] = colours[None]
        texts.append((GAP, y + 16, title, 13))
    texts.append((GAP + 420, y_swatch + 70, f"haemoglobin {resting:.3f} (the face's resting median)", 12))
    texts.append((width - GAP - 130, y_swatch + 70, "0.060 volume fraction", 12))

    plain = out / "previews" / "contact_sheet_plain.png"
    perfuse.Map.from_array(np.ascontiguousarray(np.moveaxis(sheet, -1, 0), np.float32), ["R", "G", "B"]).save(
        plain, pixel_type="uint8")
    font = find_font()
    if font is None:
        print("    (no TrueType font found: the contact sheet has no labels)")
        shutil.copy(plain, out / "contact_sheet.png")
        return
    argv = ["oiiotool", plain]
    for x, y, text, size in texts:
        argv += [f"--text:x={x}:y={y}:size={size}:font={font}:color=0.92,0.92,0.92", text]
    job.run(*argv, "-o", out / "contact_sheet.png")
