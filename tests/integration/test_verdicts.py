"""`evaluate calibration` and `evaluate inversion` end with a verdict: the figure, the threshold of
docs/calibration.md / docs/inversion.md ("Verdict") and the answer, in the text and in --json. The
expectations are the command's own per-condition figures, recomputed here from its summary, and the
documented thresholds."""
import json

import numpy as np

from cli_helpers import perfuse


def write_camera(path):
    nm = np.arange(400, 701, 10)
    lobes = [np.exp(-0.5 * ((nm - c) / w) ** 2) for c, w in ((600, 30), (540, 35), (460, 25))]
    path.write_text("wavelength_nm,R,G,B\n" + "".join(f"{n},{r:.6f},{g:.6f},{b:.6f}\n"
                                                       for n, r, g, b in zip(nm, *lobes)))


def answer(value, good, usable):
    return "good" if value <= good else "usable" if value <= usable else "not good enough"


def test_calibration_verdict(tmp_path):
    write_camera(tmp_path / "camera.csv")
    report = tmp_path / "report"  # made by the verb
    summary = json.loads(perfuse("-q", "evaluate", "calibration", "--camera", tmp_path / "camera.csv", "--light", "A",
                                 "--out-dir", report, "--json", check_rc=0).stdout)
    verdict = summary["verdict"]
    worst = max(summary["ideal"].values())
    assert verdict["value"] == worst
    assert (verdict["good_threshold"], verdict["usable_threshold"]) == (0.05, 0.15)
    assert verdict["answer"] == answer(worst, 0.05, 0.15)
    text = verdict["text"]
    assert text.startswith("Verdict: ") and "5 % threshold" in text and "docs/calibration.md, Verdict" in text
    assert f"{100 * worst:.3g} %" in text
    over = [name for name, rgb in summary.items() if name not in ("ideal", "verdict") and max(rgb.values()) > 0.05]
    for name in over:
        assert f"{name} (" in text.split("Over it:")[1], name
    # The plain output ends with the same paragraph.
    plain = perfuse("-q", "evaluate", "calibration", "--camera", tmp_path / "camera.csv", "--light", "A",
                    "--out-dir", report, "--overwrite", check_rc=0).stdout
    assert plain.rstrip().splitlines()[-1] == text


def test_inversion_verdict(tmp_path):
    write_camera(tmp_path / "camera.csv")
    perfuse("-q", "lut", "build", "--camera", tmp_path / "camera.csv", "--light", "D65", "--grid", 16, "--out",
            tmp_path / "lut.exr", check_rc=0)
    summary = json.loads(perfuse("-q", "evaluate", "inversion", "--lut", tmp_path / "lut.exr", "--out-dir",
                                 tmp_path / "report", "--supersample", 1, "--grid", 64, "--json", check_rc=0).stdout)
    verdict = summary["verdict"]
    linear = summary["camera"]["spherical/natural/bits16"]
    value = max(linear["haemoglobin_median"], linear["melanin_median"])
    assert verdict["value"] == value
    assert (verdict["good_threshold"], verdict["usable_threshold"]) == (0.01, 0.05)
    assert verdict["answer"] == answer(value, 0.01, 0.05)
    text = verdict["text"]
    assert "1 % threshold" in text and "docs/inversion.md, Verdict" in text and "lut.exr (spherical natural)" in text
    assert f"{100 * linear['haemoglobin_median']:.3g} % (haemoglobin)" in text
    bits8 = summary["camera"]["spherical/natural/bits8"]
    if max(bits8["haemoglobin_median"], bits8["melanin_median"]) > 0.01:
        assert "bits8 (" in text.split("Over it:")[1]
