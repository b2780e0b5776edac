"""Inputs checked by what they say they are (perfuse/base/file_kind.h): every table, model and map the CLI
writes carries its kind, and a verb given the wrong kind fails (exit 1) naming the file, both kinds and
where the right one comes from. Files that say nothing (no perfuse:Kind, a map's channel "Y") are
accepted, and the descriptive kinds an older Perfuse wrote are read as the kinds they describe.

Independent of Perfuse: the attribute is read and rewritten with oiiotool.
"""
import json
import re

import numpy as np
import pytest

import perfuse as pf
from cli_helpers import oiiotool, perfuse


def write_camera(path):
    """A camera of three Gaussian lobes, wavelength_nm,R,G,B."""
    nm = np.arange(400, 701, 10)
    lobes = [np.exp(-0.5 * ((nm - c) / w) ** 2) for c, w in ((600, 30), (540, 35), (460, 25))]
    path.write_text("wavelength_nm,R,G,B\n" + "".join(f"{n},{r:.6f},{g:.6f},{b:.6f}\n"
                                                       for n, r, g, b in zip(nm, *lobes)))


def kind_of(path):
    """The perfuse:Kind attribute as oiiotool lists it, or None."""
    match = re.search(r'^\s*perfuse:Kind: "(.*)"$', oiiotool("--info", "-v", path), re.M)
    return match.group(1) if match else None


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("kinds")
    write_camera(d / "camera.csv")
    perfuse("-q", "lut", "build", "--camera", d / "camera.csv", "--light", "D65", "--grid", 12, "--out",
            d / "lut.exr", check_rc=0)
    m = np.full((16, 16), 0.05, np.float32)
    h = np.full((16, 16), 0.02, np.float32)
    pf.Map.from_array(m, ["melanin"]).save(str(d / "M.exr"))
    pf.Map.from_array(h, ["haemoglobin"]).save(str(d / "H.exr"))
    pf.Map.from_array(h * 1.5, ["haemoglobin"]).save(str(d / "Hj.exr"))
    pf.Map.from_array(m, ["Y"]).save(str(d / "unnamed.exr"))
    perfuse("-q", "albedo", "--melanin", d / "M.exr", "--haemoglobin", d / "H.exr", "--grid", 12, "--out",
            d / "albedo.exr", "--lut-out", d / "albedo_lut.exr", check_rc=0)
    perfuse("-q", "simulate", "skin", "--melanin", d / "M.exr", "--haemoglobin", d / "H.exr", "--camera",
            d / "camera.csv", "--out", d / "photo.tif", check_rc=0)
    perfuse("-q", "simulate", "skin", "--melanin", d / "M.exr", "--haemoglobin", d / "H.exr", "--camera",
            d / "camera.csv", "--out", d / "photo.exr", check_rc=0)  # TIFF keeps no perfuse: attributes
    for k, t in enumerate((30, 40)):
        pf.Map.from_array(np.full((4, 4), 0.001 * t, np.float32), ["Y"]).save(str(d / f"dark{k}.exr"))
    perfuse("-q", "dark", "fit", d / "dark0.exr", d / "dark1.exr", "--temperatures", "30,40", "--out",
            d / "dark.exr", check_rc=0)
    return d


def test_every_table_and_model_says_what_it_is(files):
    assert kind_of(files / "lut.exr") == "skin_table"
    assert kind_of(files / "albedo_lut.exr") == "albedo_lut"
    assert kind_of(files / "albedo.exr") == "albedo"
    assert kind_of(files / "photo.exr") == "skin_photo"
    assert kind_of(files / "dark.exr") == "dark_model"


def test_invert_refuses_an_albedo_table(files, tmp_path):
    result = perfuse("-q", "invert", files / "photo.tif", "--lut", files / "albedo_lut.exr", "--out-dir", tmp_path,
                     check_rc=1)
    assert f"{files / 'albedo_lut.exr'} is an albedo table (lookdev); invert --lut needs a skin table from " \
           "`lut build --camera`" in result.stderr, result.stderr
    assert not list(tmp_path.iterdir()), "nothing is written"
    # The right table is taken.
    perfuse("-q", "invert", files / "photo.tif", "--lut", files / "lut.exr", "--out-dir", tmp_path, "--grid", 64,
            check_rc=0)
    assert kind_of(tmp_path / "melanin.exr") == "melanin_map"
    assert kind_of(tmp_path / "confidence.exr") == "confidence_map"
    # A map the inversion wrote is not a table either.
    wrong = perfuse("-q", "invert", files / "photo.tif", "--lut", tmp_path / "melanin.exr", "--out-dir",
                    tmp_path / "again", check_rc=1)
    assert "melanin.exr is a melanin map; invert --lut needs a skin table" in wrong.stderr, wrong.stderr
    for verb in (["evaluate", "inversion", "--lut", files / "albedo.exr", "--out-dir", tmp_path / "e"],):
        refused = perfuse("-q", *verb, check_rc=1)
        assert "is an albedo map (lookdev); evaluate inversion --lut needs a skin table" in refused.stderr


def test_swapped_maps_are_named_both_ways(files, tmp_path):
    result = perfuse("-q", "albedo", "--melanin", files / "H.exr", "--haemoglobin", files / "M.exr", "--out",
                     tmp_path / "a.exr", check_rc=1)
    assert f"--melanin {files / 'H.exr'} is a haemoglobin map and --haemoglobin {files / 'M.exr'} a melanin " \
           "map: the two are swapped" in result.stderr, result.stderr
    one = perfuse("-q", "albedo", "--melanin", files / "H.exr", "--haemoglobin", files / "H.exr", "--out",
                  tmp_path / "a.exr", check_rc=1)
    assert f"{files / 'H.exr'} is a haemoglobin map; albedo --melanin needs a melanin map" in one.stderr
    rig = perfuse("-q", "rig", "build", "--neutral", files / "M.exr", "--melanin", files / "H.exr", "--expression",
                  f"joy={files / 'Hj.exr'}", "--out", tmp_path / "r.perfuse", check_rc=1)
    assert "the two are swapped" in rig.stderr, rig.stderr
    expression = perfuse("-q", "rig", "build", "--neutral", files / "H.exr", "--melanin", files / "M.exr",
                         "--expression", f"joy={files / 'M.exr'}", "--out", tmp_path / "r.perfuse", check_rc=1)
    assert "is a melanin map; rig build --expression joy needs a haemoglobin map" in expression.stderr
    assert not (tmp_path / "a.exr").exists() and not (tmp_path / "r.perfuse").exists()


def test_rig_build_refuses_a_skin_table_as_its_albedo_table(files, tmp_path):
    result = perfuse("-q", "rig", "build", "--neutral", files / "H.exr", "--melanin", files / "M.exr",
                     "--expression", f"joy={files / 'Hj.exr'}", "--radius", 2, "--albedo-lut", files / "lut.exr",
                     "--out", tmp_path / "r.perfuse", check_rc=1)
    assert f"{files / 'lut.exr'} is a skin table (camera RGB); rig build --albedo-lut needs an albedo table " \
           "from `albedo --lut-out`" in result.stderr, result.stderr
    perfuse("-q", "rig", "build", "--neutral", files / "H.exr", "--melanin", files / "M.exr", "--expression",
            f"joy={files / 'Hj.exr'}", "--radius", 2, "--albedo-lut", files / "albedo_lut.exr", "--out",
            tmp_path / "r.perfuse", check_rc=0)


def test_dark_and_json_inputs(files, tmp_path):
    bad = perfuse("-q", "dark", "subtract", files / "dark0.exr", "--dark", files / "lut.exr", "--temperature", 35,
                  "--out", tmp_path / "x.exr", check_rc=1)
    assert "lut.exr is a skin table (camera RGB); dark subtract --dark needs a dark-current model from `dark fit`" \
        in bad.stderr, bad.stderr
    perfuse("-q", "dark", "subtract", files / "dark0.exr", "--dark", files / "dark.exr", "--temperature", 35,
            "--out", tmp_path / "x.exr", check_rc=0)
    samples = tmp_path / "samples.json"
    samples.write_text(json.dumps({"format": "perfuse chart samples 1", "patches": []}))
    camera = perfuse("-q", "lut", "build", "--camera", samples, "--out", tmp_path / "l.exr", check_rc=1)
    assert "samples.json is chart samples (patch colours of a chart photo); lut build --camera needs a camera " \
           "calibration from `calibrate`" in camera.stderr, camera.stderr
    calibration = tmp_path / "camera.json"
    calibration.write_text(json.dumps({"format": "perfuse camera 1"}))
    refused = perfuse("-q", "calibrate", "--samples", calibration, "--out", tmp_path / "c.json", check_rc=1)
    assert "camera.json is a camera calibration (camera x light curves); calibrate --samples needs chart samples " \
           "from `chart sample`" in refused.stderr, refused.stderr


def test_csv_inputs_by_their_header(files, tmp_path):
    """A weights curve, camera curves, spectra and a dark series each say what they are by their header."""
    curve = tmp_path / "weights.csv"
    curve.write_text("frame,joy\n1,0\n2,1\n")
    spectra = tmp_path / "skin.csv"
    spectra.write_text("wavelength_nm,subject_01\n" + "".join(f"{n},0.5\n" for n in range(400, 701, 10)))
    as_camera = perfuse("-q", "lut", "build", "--camera", curve, "--light", "A", "--out", tmp_path / "l.exr",
                        check_rc=1)
    assert "weights.csv is a weights curve (CSV frame,<expression>,...); --camera needs a camera sensitivity " \
           "table" in as_camera.stderr, as_camera.stderr
    spectra_as_camera = perfuse("-q", "lut", "build", "--camera", spectra, "--light", "A", "--out",
                                tmp_path / "l.exr", check_rc=1)
    assert 'skin.csv: no column "R" (columns: subject_01)' in spectra_as_camera.stderr, spectra_as_camera.stderr
    series = perfuse("-q", "dark", "fit", "--series", curve, "--out", tmp_path / "d.exr", check_rc=1)
    assert "weights.csv is a weights curve (CSV frame,<expression>,...); dark fit --series needs a dark-frame " \
           "series from `capture dark`" in series.stderr, series.stderr
    assert not (tmp_path / "l.exr").exists() and not (tmp_path / "d.exr").exists()


def test_files_that_say_nothing_are_accepted_and_old_prose_is_read(files, tmp_path):
    # A skin table without its kind (as from another tool, or from before kinds were written): accepted.
    plain = tmp_path / "plain_lut.exr"
    oiiotool(files / "lut.exr", "--eraseattrib", "perfuse:Kind", "-o", plain)
    assert kind_of(plain) is None
    perfuse("-q", "invert", files / "photo.tif", "--lut", plain, "--out-dir", tmp_path / "ok", "--grid", 64,
            check_rc=0)
    # An albedo table as an older Perfuse described it: still known for what it is.
    old = tmp_path / "old_albedo_lut.exr"
    oiiotool(files / "albedo_lut.exr", "--attrib", "perfuse:Kind", "albedo lookup table (x = melanin, y = haemoglobin)",
             "-o", old)
    refused = perfuse("-q", "invert", files / "photo.tif", "--lut", old, "--out-dir", tmp_path / "no", check_rc=1)
    assert "is an albedo table (lookdev)" in refused.stderr, refused.stderr
    # A map whose one channel is not a quantity's name is any quantity.
    perfuse("-q", "albedo", "--melanin", files / "unnamed.exr", "--haemoglobin", files / "H.exr", "--grid", 12,
            "--out", tmp_path / "a.exr", check_rc=0)
