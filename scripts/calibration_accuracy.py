#!/usr/bin/python3
"""The calibration accuracy table of docs/calibration.md (issue 4): real cameras, two lights, two charts.

For each camera (AMPAS measured curves in ../shared/data/cameras/ampas), light (CIE A; NIST "4-LED Yellow"
from ../shared/data/spectra) and chart (the built-in ColorChecker 24; the 190 AMPAS training reflectances
as a virtual 10 x 19 chart, written as a chart CSV into a temporary folder at run time, never into the
repository), and condition: `perfuse simulate chart` → `perfuse chart sample` → `perfuse calibrate`, and
compare the recovered curves with the true camera x light curves computed here in Python (CIE A from its
Planck definition), green peaks matched as the thesis scales them.

Columns: per-channel RMS curve error relative to the true peak; |peak wavelength error| in nm; the RMS of
predicted patch RGB on patches left out of the fit (8-fold cross-validation at the chosen σ, relative to
the mean observation, from camera.json); σ chosen; γ used; the irradiance error (max over patches, both
normalised to mean 1 over the used patches) where the light is uneven. The γ 2.2 row encodes the photo
v -> v^(1/2.2) with oiiotool before sampling.

    /usr/bin/python3 scripts/calibration_accuracy.py --perfuse build/bin/perfuse > table.md

With `--prior-cameras DIR` every `calibrate` also gets `--prior-cameras DIR --prior-light LIGHT` (the learned
prior of docs/calibration.md, "A prior learned from measured cameras") and `--prior-leave-out` the camera's
brand (the file name up to its first '_', so that no camera of the same make is in its prior; `--prior-leave-out
PREFIXES` instead gives the prefixes for every row); a last column says which channels took the learned prior.
`--charts`, `--lights` and `--rows` (substrings of the condition labels) select rows, for a shorter rerun.
"""
import argparse
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1]
SHARED = SOURCE.parent / "shared" / "data"
CAMERAS = SHARED / "cameras" / "ampas"
LIGHTS = SHARED / "spectra" / "light_sources_incandescent_led_nist_380-780nm_5nm.csv"
REFLECTANCES_190 = SHARED / "charts" / "training_reflectances_190_ampas_380-780nm_5nm.csv"
GRID = list(range(400, 701, 10))
DEFAULT_CAMERAS = ["Nikon_D850", "Canon_EOS_5D_Mark_III", "Sony_ILCE-7M3", "Fujifilm_X-T3", "Panasonic_DC-GX9"]


def read_columns(path):
    """{column: {nm: value}} of a CSV with '#' comments and a wavelength_nm column."""
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, data = rows[0], rows[1:]
    return {name: {float(r[0]): float(r[i]) for r in data} for i, name in enumerate(header) if i > 0}


def cie_a(nm):
    """CIE illuminant A from its defining Planck formula (CIE 015:2018), relative."""
    c2 = 1.435e7
    return 100 * (560 / nm) ** 5 * (math.exp(c2 / (2848 * 560)) - 1) / (math.exp(c2 / (2848 * nm)) - 1)


def true_filters(camera, light):
    curves = read_columns(camera)
    if light == "A":
        power = {nm: cie_a(nm) for nm in GRID}
    else:
        column = read_columns(LIGHTS)[light.split(":", 1)[1]]
        power = {nm: column[float(nm)] for nm in GRID}
    return {c: [curves[c][float(nm)] * power[nm] for nm in GRID] for c in "RGB"}


def curve_errors(truth, recovered):
    """Per channel: RMS error relative to the true peak, and peak wavelength error in nm (green peaks matched)."""
    scale = max(truth["G"]) / max(recovered["G"])
    errors = {}
    for c in "RGB":
        t, r = truth[c], [scale * v for v in recovered[c]]
        rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(t, r)) / len(t)) / max(t)
        peak = abs(GRID[t.index(max(t))] - GRID[r.index(max(r))])
        errors[c] = (rms, peak)
    return errors


def virtual_chart(folder):
    """The 190 reflectances as a 10 x 19 chart CSV in `folder` (neutral patches found by Perfuse)."""
    lines = REFLECTANCES_190.read_text().splitlines()
    out = Path(folder) / "ampas190.csv"
    out.write_text("# name: AMPAS 190 training reflectances (virtual chart)\n# rows: 10\n# columns: 19\n"
                   + "\n".join(lines) + "\n")
    return out


def run(perfuse, *args):
    result = subprocess.run([perfuse, "-q", *map(str, args)], capture_output=True, text=True,
                            stdin=subprocess.DEVNULL, timeout=600)
    if result.returncode != 0:
        sys.exit(f"failed: perfuse {' '.join(map(str, args))}\n{result.stderr}")
    return result


def one_row(perfuse, folder, camera, light, chart, simulate, calibrate, encode_gamma=None):
    folder = Path(folder)
    summary = json.loads(run(perfuse, "simulate", "chart", "--camera", camera, "--light", light, "--chart", chart,
                             "--out", folder / "chart.tif", "--json", *simulate).stdout)
    if encode_gamma:  # v -> v^(1/γ) per pixel with OpenImageIO's oiiotool, still 16 bit
        subprocess.run(["oiiotool", folder / "chart.tif", "--powc", f"{1 / encode_gamma:.9g}", "-d", "uint16", "-o",
                        folder / "chart.tif"], check=True, capture_output=True)
    run(perfuse, "chart", "sample", folder / "chart.tif", "--chart", chart, "--points", summary["points"], "--out",
        folder / "samples.json")
    run(perfuse, "calibrate", "--samples", folder / "samples.json", "--chart", chart, "--out", folder / "camera.json",
        "--free-ends", "R:long,B:short", *calibrate)
    result = json.loads((folder / "camera.json").read_text())
    errors = curve_errors(true_filters(camera, light), result["curves"])
    # Irradiance error where the light is uneven: both normalised to mean 1 over the used patches.
    recovered = {p["patch"] - 1: p["irradiance"] for p in result["patches"]}
    truth = summary["irradiance"]
    irradiance_error = None
    if max(truth) - min(truth) > 1e-9:
        t_mean = sum(truth[p] for p in recovered) / len(recovered)
        r_mean = sum(recovered.values()) / len(recovered)
        irradiance_error = max(abs(recovered[p] / r_mean - truth[p] / t_mean) for p in recovered)
    return result, errors, irradiance_error


def learned_cell(result):
    """The channels whose curve is the learned prior's (camera.json's learned_prior.chosen), e.g. "R,G"."""
    channels = result.get("sigma_choice", {}).get("channels", {})
    chosen = [c for c in "RGB" if channels.get(c, {}).get("learned_prior", {}).get("chosen")]
    return ",".join(chosen) or "none"


def prior_arguments(args, camera, light):
    """`calibrate`'s learned-prior options for one row (none without --prior-cameras)."""
    if not args.prior_cameras:
        return ()
    leave_out = args.prior_leave_out if args.prior_leave_out is not None else camera.name.split("_")[0] + "_"
    return ("--prior-cameras", args.prior_cameras, "--prior-light", light, "--prior-leave-out", leave_out)


def guard_cell(result):
    """The evidence's misfit check per channel: ŝ / measured noise at the evidence's σ, * where it fired."""
    channels = result.get("sigma_choice", {}).get("channels", {})
    cells = []
    for c in "RGB":
        guard = channels.get(c, {}).get("misfit_guard")
        cells.append("–" if guard is None else f"{guard['noise_ratio']:.3g}" + ("*" if guard["fired"] else ""))
    return "/".join(cells)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--perfuse", default=str(SOURCE / "build" / "bin" / "perfuse"))
    parser.add_argument("--cameras", default=",".join(DEFAULT_CAMERAS), help="AMPAS camera names, comma-separated")
    parser.add_argument("--prior-cameras", help="folder of measured camera CSVs: calibrate with the learned prior "
                        "(e.g. ../shared/data/cameras/ampas)")
    parser.add_argument("--prior-leave-out", help="prefixes left out of the prior for every row (default: the "
                        "camera's brand)")
    parser.add_argument("--charts", default="colorchecker24,ampas190", help="charts, comma-separated")
    parser.add_argument("--lights", default="A,LED", help="A and/or LED (NIST 4-LED Yellow), comma-separated")
    parser.add_argument("--rows", help="only conditions whose label contains one of these, comma-separated")
    args = parser.parse_args()
    missing = [p for p in (CAMERAS, LIGHTS, REFLECTANCES_190) if not p.exists()]
    if missing:
        sys.exit(f"skipped: {', '.join(map(str, missing))} absent (see ../shared/data/README.md)")
    even = ("--illumination-falloff", "0")
    uneven = ("--illumination-falloff", "0.1", "--illumination-falloff-vertical", "0.1")
    conditions = [
        ("colorchecker24", "even light, linear asserted", even, ("--assume-linear",)),
        ("colorchecker24", "even light, γ estimated", even, ()),
        ("colorchecker24", "photo encoded γ 2.2, γ estimated", even, (), 2.2),
        ("colorchecker24", "falloff 0.1 + 0.1 vertical, spring (science.md §2.1)", uneven,
         ("--assume-linear", "--illumination-model", "spring")),
        ("colorchecker24", "falloff 0.1 + 0.1 vertical, surface", uneven,
         ("--assume-linear", "--illumination-model", "surface")),
        ("ampas190", "even light, linear asserted", even + ("--pitch", "24"), ("--assume-linear",)),
        ("ampas190", "falloff 0.1 + 0.1 vertical, auto", uneven + ("--pitch", "24"), ("--assume-linear",)),
    ]
    conditions = [row for row in conditions if row[0] in args.charts.split(",")
                  and (not args.rows or any(part in row[1] for part in args.rows.split(",")))]
    lights = [{"A": "A", "LED": f"{LIGHTS}:4-LED Yellow"}[name] for name in args.lights.split(",")]
    learned = " learned prior |" if args.prior_cameras else ""
    print("| camera | light | chart | condition | RMS R | RMS G | RMS B | peak error R/G/B nm "
          "| held-out patch RMS R/G/B | σ R/G/B | γ | irradiance max error | ŝ / measured noise R/G/B |" + learned)
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if learned else ""))
    with tempfile.TemporaryDirectory() as tmp:
        chart190 = virtual_chart(tmp)
        for name in args.cameras.split(","):
            camera = CAMERAS / f"{name}_380_780_5.csv"
            for light in lights:
                for chart, label, simulate, calibrate, *encode in conditions:
                    chart_arg = "colorchecker24" if chart == "colorchecker24" else chart190
                    with tempfile.TemporaryDirectory() as folder:
                        result, e, irradiance = one_row(args.perfuse, folder, camera, light, chart_arg, simulate,
                                                        tuple(calibrate) + prior_arguments(args, camera, light),
                                                        encode[0] if encode else None)
                    cv = result.get("cross_validation_rms_relative", {c: float("nan") for c in "RGB"})
                    if label.endswith("auto"):
                        label += f" ({result['provenance']['illumination_model']})"
                    print(f"| {name} | {'A' if light == 'A' else '4-LED Yellow'} | {chart} | {label} | "
                          + " | ".join(f"{e[c][0]:.3f}" for c in "RGB")
                          + f" | {e['R'][1]:.0f}/{e['G'][1]:.0f}/{e['B'][1]:.0f} | "
                          + "/".join(f"{cv[c]:.3f}" for c in "RGB") + " | "
                          + "/".join(f"{result['sigma'][c]:.2g}" for c in "RGB")
                          + f" | {result.get('gamma', 1):.3f} | "
                          + ("–" if irradiance is None else f"{irradiance:.4f}") + " | "
                          + guard_cell(result) + " |" + (f" {learned_cell(result)} |" if learned else ""),
                          flush=True)


if __name__ == "__main__":
    main()
