"""`perfuse lut build` → `perfuse invert` end to end on 16-bit TIFF and float EXR photos, sequences, and the
bad-input cases of issue 5.

Independent expectation: the photo is the LUT itself times a shading (the thesis' §3.5 test image), so
pixel (x, y) must come back as the LUT's axis values melanin(x), haemoglobin(y) — computed here in Python
from the axis formula `first · (last / first)^(i / (n − 1))` — and the shading as the factor applied.
Environment (set by ctest): PERFUSE_CLI, PYTHONPATH with the binding (perfuse.load reads the maps).
"""
import json
import math

import numpy
import pytest

import perfuse as pf
from cli_helpers import perfuse

GRID = 40
MELANIN = (0.001, 0.5)
HAEMOGLOBIN = (0.001, 0.1)


def axis(first, last, n):
    return numpy.array([first * (last / first) ** (i / (n - 1)) for i in range(n)])


def write_camera(path, red_peak=600, scale=1.0):
    """Gaussian camera curves, CSV wavelength_nm,R,G,B."""
    with open(path, "w") as f:
        f.write("wavelength_nm,R,G,B\n")
        for nm in range(380, 781, 5):
            r, g, b = (scale * math.exp(-0.5 * ((nm - peak) / width) ** 2)
                       for peak, width in ((red_peak, 30), (540, 30), (460, 25)))
            f.write(f"{nm},{r:.6f},{g:.6f},{b:.6f}\n")


@pytest.fixture(scope="module")
def lut(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lut")
    camera = folder / "camera.csv"
    write_camera(camera)
    path = folder / "lut.exr"
    perfuse("-q", "lut", "build", "--model", "km", "--camera", camera, "--light", "A", "--out", path, "--grid", GRID,
            check_rc=0)
    return {"path": path, "camera": camera, "folder": folder}


def write_photo(lut, path, shading=0.6, pixel_type="uint16", color_space="Raw"):
    rgb = pf.load(str(lut["path"])).array.copy()
    photo = pf.Map.from_array(rgb * shading, ["R", "G", "B"], color_space=color_space)
    photo.save(str(path), pixel_type=pixel_type)
    return rgb


def read(path):
    return pf.load(str(path)).array.copy()


@pytest.mark.parametrize("suffix,pixel_type", [(".tif", "uint16"), (".exr", "float")])
@pytest.mark.parametrize("method,normalise", [("mesh", "spherical"), ("natural", "spherical"),
                                              ("nearest", "spherical"), ("bilinear", "cotton")])
def test_lut_photo_comes_back_as_its_axes(lut, tmp_path, suffix, pixel_type, method, normalise):
    photo = tmp_path / f"photo{suffix}"
    write_photo(lut, photo, 0.6, pixel_type)
    out = tmp_path / "out"  # made by the verb
    result = perfuse("-q", "invert", photo, "--lut", lut["path"], "--method", method, "--normalise", normalise,
                     "--out-dir", out, "--json", "--grid", 256, check_rc=0)
    report = json.loads(result.stdout)
    assert report[0]["pixels"] == GRID * GRID
    for name in ("melanin", "haemoglobin", "shading", "confidence"):
        assert (out / f"{name}.exr").exists() and (out / f"{name}.png").exists()
    melanin, haemoglobin = read(out / "melanin.exr")[0], read(out / "haemoglobin.exr")[0]
    shading, confidence = read(out / "shading.exr")[0], read(out / "confidence.exr")
    m_true = axis(*MELANIN, GRID)[numpy.newaxis, :]
    h_true = axis(*HAEMOGLOBIN, GRID)[:, numpy.newaxis]
    clean = confidence[0] == 1
    assert clean.mean() > 0.5
    # 16-bit quantisation moves a colour by < 1e-5: a few tenths of a percent at most, outside flagged pixels
    # and dark high-melanin cells.
    bright = clean & (m_true < 0.2)
    tolerance = 0.01 if suffix == ".tif" else 1e-3
    assert numpy.median(numpy.abs(melanin - m_true)[bright] / numpy.broadcast_to(m_true, melanin.shape)[bright]) < tolerance
    assert numpy.median(numpy.abs(haemoglobin - h_true)[bright] /
                        numpy.broadcast_to(h_true, haemoglobin.shape)[bright]) < tolerance
    assert numpy.median(numpy.abs(shading[bright] - 0.6)) < 0.6 * tolerance


def test_sequence_frames_skip_existing_and_no_overwrite(lut, tmp_path):
    for frame in (1, 2, 3):
        write_photo(lut, tmp_path / f"take.{frame:04d}.tif", 0.3 + 0.1 * frame)
    out = tmp_path / "out"
    out.mkdir()
    perfuse("-q", "invert", tmp_path / "take.####.tif", "--lut", lut["path"], "--frames", "1-2", "--out-dir", out,
            "--grid", 128, check_rc=0)
    assert sorted(p.name for p in out.glob("melanin.*.exr")) == ["melanin.0001.exr", "melanin.0002.exr"]
    d2 = read(out / "shading.0002.exr")[0]
    assert abs(numpy.nanmedian(d2) - 0.5) < 0.01
    # Existing outputs are never overwritten unless asked.
    again = perfuse("-q", "invert", tmp_path / "take.%04d.tif", "--lut", lut["path"], "--frames", "1-3",
                    "--out-dir", out, check_rc=1)
    assert "melanin.0001.exr already exists" in again.stderr and "--skip-existing" in again.stderr
    result = perfuse("-q", "invert", tmp_path / "take.%04d.tif", "--lut", lut["path"], "--frames", "1-3",
                     "--out-dir", out, "--skip-existing", "--json", "--grid", 128, check_rc=0)
    assert [r["photo"] for r in json.loads(result.stdout)] == [str(tmp_path / "take.0003.tif")]
    perfuse("-q", "invert", tmp_path / "take.####.tif", "--lut", lut["path"], "--out-dir", out, check_rc=1)


def test_sequence_written_while_the_next_frame_inverts_equals_one_photo_at_a_time(lut, tmp_path):
    """A sequence reads and inverts frame n + 1 while frame n's maps are written (two sets of maps in turn):
    every frame's maps must be the single-photo run's, bit for bit, and its previews only come with
    --previews. Compression and pixel type: float melanin / haemoglobin / shading stored uncompressed,
    half confidence; --compression zip gives the same pixels and a lossy one is refused."""
    for frame in (1, 2, 3):
        write_photo(lut, tmp_path / f"take.{frame:04d}.tif", 0.3 + 0.15 * frame)
    sequence = tmp_path / "sequence"
    perfuse("-q", "invert", tmp_path / "take.####.tif", "--lut", lut["path"], "--frames", "1-3", "--out-dir",
            sequence, "--grid", 128, check_rc=0)
    assert not list(sequence.glob("*.png"))  # a batch writes its maps only
    for frame in (1, 2, 3):
        single = tmp_path / f"single{frame}"
        perfuse("-q", "invert", tmp_path / f"take.{frame:04d}.tif", "--lut", lut["path"], "--out-dir", single,
                "--grid", 128, "--compression", "zip", check_rc=0)
        assert (single / "melanin.png").exists()  # one photo: previews by default
        for name in ("melanin", "haemoglobin", "shading", "confidence"):
            ours, theirs = read(sequence / f"{name}.{frame:04d}.exr"), read(single / f"{name}.exr")
            assert numpy.array_equal(ours, theirs, equal_nan=True), (name, frame)
    info = pf.load(str(sequence / "melanin.0002.exr"))
    assert abs(numpy.nanmedian(read(sequence / "shading.0002.exr")[0]) - 0.6) < 0.01  # frame 2, not 1 or 3
    with_previews = tmp_path / "with_previews"
    perfuse("-q", "invert", tmp_path / "take.####.tif", "--lut", lut["path"], "--frames", "2-3", "--out-dir",
            with_previews, "--grid", 128, "--previews", check_rc=0)
    assert sorted(p.name for p in with_previews.glob("melanin.*.png")) == ["melanin.0002.png", "melanin.0003.png"]
    lossy = perfuse("-q", "invert", tmp_path / "take.0001.tif", "--lut", lut["path"], "--out-dir", tmp_path / "lossy",
                    "--compression", "dwaa")
    assert lossy.returncode != 0 and "--compression" in lossy.stderr and "lossy" in lossy.stderr
    assert list(info.channel_names) == ["melanin"]


def test_mask_keeps_outside_nan_and_size_mismatch_fails(lut, tmp_path):
    photo = tmp_path / "photo.tif"
    write_photo(lut, photo)
    mask = numpy.zeros((GRID, GRID), numpy.float32)
    mask[:, : GRID // 2] = 1
    pf.Map.from_array(mask, ["Y"]).save(str(tmp_path / "mask.tif"))
    out = tmp_path / "out"
    out.mkdir()
    perfuse("-q", "invert", photo, "--lut", lut["path"], "--mask", tmp_path / "mask.tif", "--out-dir", out,
            "--grid", 128, check_rc=0)
    melanin, confidence = read(out / "melanin.exr")[0], read(out / "confidence.exr")
    assert numpy.isnan(melanin[:, GRID // 2:]).all()
    assert (confidence[0][:, GRID // 2:] == 0).all() and (confidence[1][:, GRID // 2:] == 16).all()
    assert numpy.isfinite(melanin[:, : GRID // 2]).all()
    pf.Map.from_array(numpy.ones((GRID, GRID + 1), numpy.float32), ["Y"]).save(str(tmp_path / "wide.tif"))
    bad = perfuse("-q", "invert", photo, "--lut", lut["path"], "--mask", tmp_path / "wide.tif", "--out-dir", out,
                  "--overwrite", check_rc=1)
    assert "wide.tif" in bad.stderr and f"{GRID + 1} x {GRID}" in bad.stderr


def test_eight_bit_gamma_warning_saturation_and_calibration_mismatch(lut, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    png = tmp_path / "photo.png"
    write_photo(lut, png, 0.8, "uint8", "sRGB")  # what a camera's PNG or JPEG is
    warned = perfuse("-q", "invert", png, "--lut", lut["path"], "--out-dir", out, "--grid", 128, check_rc=0)
    assert "gamma-encoded" in warned.stderr and "--assume-linear" in warned.stderr
    linear_png = tmp_path / "linear.png"
    write_photo(lut, linear_png, 0.8, "uint8", "Raw")  # tagged linear: only the 8-bit warning
    linear = perfuse("-q", "invert", linear_png, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--grid", 128,
                     check_rc=0)
    assert "gamma-encoded" not in linear.stderr and "8-bit input" in linear.stderr
    quiet = perfuse("-q", "invert", png, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--assume-linear",
                    "--grid", 128, check_rc=0)
    assert "gamma-encoded" not in quiet.stderr
    # A photo exposed into saturation: flagged, confidence 0.
    hot = tmp_path / "hot.tif"
    write_photo(lut, hot, 3.0)
    result = perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--json",
                     "--grid", 128, check_rc=0)
    assert json.loads(result.stdout)[0]["saturated"] > 0
    confidence = read(out / "confidence.exr")
    saturated = (confidence[1].astype(int) & 8) != 0
    assert saturated.any() and (confidence[0][saturated] == 0).all()
    # The photo's calibration differs from the LUT's.
    other = tmp_path / "other.csv"  # red peak at 620 nm instead of 600
    write_camera(other, 620)
    same = tmp_path / "same.csv"  # the same curves, another file and scale
    write_camera(same, 600, 2.0)
    perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--camera", same,
            "--grid", 128, check_rc=0)
    mismatch = perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--camera", other,
                       check_rc=1)
    assert "camera" in mismatch.stderr and str(other) in mismatch.stderr
    perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--camera", lut["camera"],
            "--light", "a", "--grid", 128, check_rc=0)
    wrong_light = perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--light", "D65",
                          check_rc=1)
    assert "light" in wrong_light.stderr and "D65" in wrong_light.stderr
    refused = perfuse("-q", "invert", hot, "--lut", lut["path"], "--out-dir", out, "--overwrite", "--method",
                      "bilinear", check_rc=1)
    assert "cotton" in refused.stderr


def test_simulated_skin_photo_through_the_skin_model(lut, tmp_path):
    """`perfuse simulate skin` renders the photo with the exact Kubelka–Munk model per pixel (not through the
    LUT): its (m, h) lie between the LUT's cells, so this is the thesis' supersampled experiment on a TIFF."""
    height, width = 40, 60
    y, x = numpy.mgrid[0:height, 0:width]
    melanin = (0.002 * 10 ** (x / (width - 1))).astype(numpy.float32)       # 0.002 … 0.02
    haemoglobin = (0.002 * 30 ** (y / (height - 1))).astype(numpy.float32)  # 0.002 … 0.06
    pf.Map.from_array(melanin, ["melanin"]).save(str(tmp_path / "m.exr"))
    pf.Map.from_array(haemoglobin, ["haemoglobin"]).save(str(tmp_path / "h.exr"))
    photo = tmp_path / "skin.tif"
    perfuse("-q", "simulate", "skin", "--melanin", tmp_path / "m.exr", "--haemoglobin", tmp_path / "h.exr",
            "--camera", lut["camera"], "--light", "A", "--out", photo, check_rc=0)
    medians = {}
    for method in ("mesh", "natural", "nearest"):
        out = tmp_path / method
        perfuse("-q", "invert", photo, "--lut", lut["path"], "--method", method, "--camera", lut["camera"],
                "--light", "A", "--out-dir", out, "--grid", 256, check_rc=0)
        clean = read(out / "confidence.exr")[0] == 1
        assert clean.mean() > 0.3, method
        m, h = read(out / "melanin.exr")[0], read(out / "haemoglobin.exr")[0]
        medians[method] = (numpy.median(numpy.abs(m - melanin)[clean] / melanin[clean]),
                           numpy.median(numpy.abs(h - haemoglobin)[clean] / haemoglobin[clean]))
    for method in ("mesh", "natural"):
        assert medians[method][0] < 0.01 and medians[method][1] < 0.01, medians
        assert medians[method][1] < 0.5 * medians["nearest"][1], medians


def test_fold_choice_flags_shading_and_the_fold_survey(lut, tmp_path):
    """Issue 23 through the CLI: on the LUT's own photo (every (m, h) of the table, folds included) the fold
    choice is on by default and marks what it chose (flag 64), `--no-fold-continuity` leaves every fold
    unresolved (the old answer), `--shading` of the wrong size is refused naming the file, and `lut folds
    --lut` on the same table counts as many fold cells as the inversion flags (a second path to the same
    mesh-solution count, within the table cells' sampling)."""
    photo = tmp_path / "photo.exr"
    write_photo(lut, photo, 0.6, "float")
    runs = {}
    for name, extra in (("chosen", []), ("dominant", ["--no-fold-continuity"])):
        out = tmp_path / name
        report = json.loads(perfuse("-q", "invert", photo, "--lut", lut["path"], "--out-dir", out, "--json",
                                    "--grid", 256, "--no-previews", *extra, check_rc=0).stdout)[0]
        runs[name] = (report, read(out / "confidence.exr"))
    chosen, dominant = runs["chosen"][0], runs["dominant"][0]
    assert chosen["fold"] == dominant["fold"] > 0
    assert dominant["fold_unresolved"] == dominant["fold"] and dominant["fold_by_continuity"] == 0
    assert chosen["fold_by_continuity"] + chosen["fold_unresolved"] == chosen["fold"]
    assert chosen["fold_unresolved"] <= 0.02 * chosen["pixels"]
    flags = runs["chosen"][1][1].astype(int)
    assert ((flags & 64) != 0).sum() == chosen["fold_by_continuity"]
    assert ((flags & 64) == 0)[(flags & 1) == 0].all()
    wrong = tmp_path / "shading.exr"
    pf.Map.from_array(numpy.ones((3, 5), numpy.float32), ["shading"]).save(str(wrong))
    result = perfuse("-q", "invert", photo, "--lut", lut["path"], "--out-dir", tmp_path / "bad", "--grid", 64,
                     "--shading", wrong, check_rc=1)
    assert "shading.exr" in result.stderr and "photo's size" in result.stderr
    survey = json.loads(perfuse("-q", "lut", "folds", "--lut", lut["path"], "--json", check_rc=0).stdout)
    # The photo's pixels sit on the table's nodes, the survey's points inside its cells: close, not equal.
    assert abs(survey["fold_fraction"] - chosen["fold"] / chosen["pixels"]) < 0.08
    assert 0 <= survey["folded_fraction"] <= survey["fold_fraction"] <= 1
