#!/usr/bin/python3
"""The camera x light fold table of docs/inversion.md (issue 23): for each of the measured cameras in
../shared/data/cameras/ampas and each light (CIE A, CIE D65 and the NIST "Phosphor LED YAG" white LED from
../shared/data/spectra), `perfuse lut folds --json` over the real-skin domain (the fitted NIST population
widened 1.5x: melanin 0.03-0.33, haemoglobin 0.0036-0.068, log area), and one Markdown row per camera:
fold fraction and melanin onset per light. Cameras sort by their worst light's fold fraction.

    /usr/bin/python3 scripts/fold_table.py --perfuse build/bin/perfuse > folds.md
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1]
SHARED = SOURCE.parent / "shared" / "data"
CAMERAS = SHARED / "cameras" / "ampas"
LED = str(SHARED / "spectra" / "light_sources_incandescent_led_nist_380-780nm_5nm.csv") + ":Phosphor LED YAG"
LIGHTS = [("A", "A"), ("D65", "D65"), ("LED", LED)]


def survey(perfuse, camera, light):
    out = subprocess.run([perfuse, "--quiet", "lut", "folds", "--camera", str(camera), "--light", light, "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def cell(result):
    onset = result["melanin_onset"]
    return "{:.0f} %{}".format(100 * result["fold_fraction"], "" if onset is None else " ({:.3f})".format(onset))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--perfuse", default=str(SOURCE / "build" / "bin" / "perfuse"))
    parser.add_argument("--cameras", type=Path, default=CAMERAS)
    parser.add_argument("--json", type=Path, help="also write every result here")
    args = parser.parse_args()
    cameras = sorted(p for p in args.cameras.glob("*_380_780_5.csv"))
    if not cameras:
        sys.exit("fold_table.py: no camera CSVs in {} (../shared/data is needed)".format(args.cameras))
    rows, everything = [], {}
    for camera in cameras:
        name = camera.name.replace("_380_780_5.csv", "")
        results = {label: survey(args.perfuse, camera, light) for label, light in LIGHTS}
        everything[name] = results
        rows.append((max(r["fold_fraction"] for r in results.values()), name, results))
        print(name, " ".join(cell(results[l]) for l, _ in LIGHTS), file=sys.stderr)
    rows.sort()
    print("| camera | " + " | ".join("{} fold (onset)".format(l) for l, _ in LIGHTS) + " |")
    print("|---|" + "---|" * len(LIGHTS))
    for _, name, results in rows:
        print("| {} | {} |".format(name.replace("_", " "), " | ".join(cell(results[l]) for l, _ in LIGHTS)))
    for label, _ in LIGHTS:
        fractions = sorted(everything[c][label]["fold_fraction"] for c in everything)
        clean = sum(f == 0 for f in fractions)
        print("\n{}: median fold fraction {:.1f} %, {} of {} cameras fold nowhere in the domain".format(
            label, 100 * fractions[len(fractions) // 2], clean, len(fractions)), end="")
    print()
    if args.json:
        args.json.write_text(json.dumps(everything, indent=1))


if __name__ == "__main__":
    main()
