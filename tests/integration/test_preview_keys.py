"""Pictures with keys: the inversion's PNG previews carry a colour bar with values and the unit below the
picture (melanin, haemoglobin, shading) and the legend of confidence.png (grey ramp, the fold tint).
Independent expectations: viridis' published end colours, the LUT axis range, and the picture above the
key being the map's own false colour."""
import numpy as np
import pytest

import perfuse as pf
from cli_helpers import perfuse

VIRIDIS_ENDS = (np.array([68, 1, 84]), np.array([253, 231, 37]))  # viridis(0), viridis(1) in 8 bit


def write_camera(path):
    nm = np.arange(400, 701, 10)
    lobes = [np.exp(-0.5 * ((nm - c) / w) ** 2) for c, w in ((600, 30), (540, 35), (460, 25))]
    path.write_text("wavelength_nm,R,G,B\n" + "".join(f"{n},{r:.6f},{g:.6f},{b:.6f}\n"
                                                       for n, r, g, b in zip(nm, *lobes)))


@pytest.fixture(scope="module")
def previews(tmp_path_factory):
    d = tmp_path_factory.mktemp("previews")
    write_camera(d / "camera.csv")
    perfuse("-q", "lut", "build", "--camera", d / "camera.csv", "--light", "D65", "--grid", 16, "--out",
            d / "lut.exr", check_rc=0)
    m = np.tile(np.linspace(0.01, 0.2, 24, dtype=np.float32), (20, 1))
    pf.Map.from_array(m, ["melanin"]).save(str(d / "M.exr"))
    pf.Map.from_array(np.full((20, 24), 0.03, np.float32), ["haemoglobin"]).save(str(d / "H.exr"))
    perfuse("-q", "simulate", "skin", "--melanin", d / "M.exr", "--haemoglobin", d / "H.exr", "--camera",
            d / "camera.csv", "--out", d / "photo.tif", check_rc=0)
    perfuse("-q", "invert", d / "photo.tif", "--lut", d / "lut.exr", "--out-dir", d / "maps", "--grid", 64,
            check_rc=0)
    return d


def rgb8(path):
    return np.round(pf.load(str(path)).array * 255).astype(int)  # (3, height, width)


def test_false_colour_previews_have_a_colour_bar_with_values_and_unit(previews):
    maps = previews / "maps"
    for name in ("melanin", "haemoglobin"):
        picture = rgb8(maps / f"{name}.png")
        height, width = 20, 24
        assert picture.shape[1] > height + 40 and picture.shape[2] >= 240 + 12
        bar_row = height + 6 + 7  # below the picture and its margin, the bar's middle
        np.testing.assert_allclose(picture[:, bar_row, 6], VIRIDIS_ENDS[0], atol=1)
        np.testing.assert_allclose(picture[:, bar_row, 6 + 239], VIRIDIS_ENDS[1], atol=1)
        # Above the key: the map in false colour over the LUT axis, a higher value never darker (viridis'
        # luminance rises), and the separator right under it.
        values = pf.load(str(maps / f"{name}.exr")).array[0]
        luma = picture[:, :height, :width].sum(axis=0)
        order = np.argsort(values[10])
        assert np.all(np.diff(luma[10][order]) >= -3), name
        assert (picture[:, height, :] == 128).all()
    # Below the bar only the ticks, the text and the black "no value" swatch are black: text is there.
    below = rgb8(maps / "melanin.png")[:, 20 + 6 + 14 + 4:, :]
    assert (below.sum(axis=0) == 0).sum() > 10 * 10 + 200


def test_confidence_legend(previews):
    picture = rgb8(previews / "maps" / "confidence.png")
    bar_row = 20 + 6 + 7
    np.testing.assert_array_equal(picture[:, bar_row, 6], [0, 0, 0])
    np.testing.assert_array_equal(picture[:, bar_row, 6 + 239], [255, 255, 255])
    # The fold swatch: magenta, on the swatch line (the key's last line).
    magenta = (picture[0] == 255) & (picture[1] == 0) & (picture[2] == 255)
    rows = np.nonzero(magenta[20:, :].any(axis=1))[0] + 20
    assert rows.size >= 10 and rows.min() > bar_row
