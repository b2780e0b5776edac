#!/usr/bin/env python3
"""The degradation curves of docs/calibration.md (issue 23): calibration error against bit depth, JPEG
quality and noise, for the analytic camera (core/data/cameras, under a 3150 K blackbody) and six measured
cameras (../shared/data/cameras/ampas, under CIE A).

    /usr/bin/python3 scripts/calibration_degradation.py --perfuse build/bin/perfuse [--out docs/calibration_degradation.png]

Each camera: `perfuse evaluate calibration --draws 5` (ColorChecker 24, even light, 400:700:10, free ends
R:long,B:short, sigma chosen by the default rule, the Bayesian evidence), whose figures are the RMS of the
recovered minus the true curve relative to the true peak, green peaks matched, per channel. The plot shows the worst channel per camera;
the script prints the table (markdown) of every condition. A measured camera whose curves are absent is
skipped with a message (the analytic one is always there). Needs matplotlib (python3-matplotlib: `bash scripts/install_deps.sh --bench`).
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
AMPAS = ROOT.parent / "shared" / "data" / "cameras" / "ampas"
ANALYTIC = ROOT / "core" / "data" / "cameras" / "analytic_dual_peak_380_780_5.csv"
MEASURED = ["Nikon_D850", "Canon_EOS_5D_Mark_III", "Sony_ILCE-7M3", "Fujifilm_X-T3", "Panasonic_DC-GX9", "Nikon_D810"]
BITS = [6, 7, 8, 10, 12, 16]
QUALITIES = [50, 60, 70, 80, 90, 100]
NOISE = [0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040, 0.045]


def evaluate(perfuse, camera, light, draws, prior=None):
    with tempfile.TemporaryDirectory(prefix="perfuse_degradation_") as folder:
        command = [perfuse, "evaluate", "calibration", "--camera", str(camera), "--light", light,
                   "--out-dir", folder, "--draws", str(draws), "--json"]
        if prior:
            # Every camera of the same brand left out, so that the prior never saw this camera's family.
            command += ["--prior-cameras", str(prior), "--prior-leave-out", Path(camera).name.split("_")[0] + "_"]
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise SystemExit(f"calibration_degradation: evaluate failed for {camera}: {run.stderr.strip()}")
        return json.loads(run.stdout)


def worst(summary, condition):
    return max(summary[condition].values())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--perfuse", default=str(ROOT / "build" / "bin" / "perfuse"))
    parser.add_argument("--out", default=str(ROOT / "docs" / "calibration_degradation.png"))
    parser.add_argument("--draws", type=int, default=5, help="noise draws per noise condition")
    parser.add_argument("--json", help="also write every figure to this JSON file")
    parser.add_argument("--prior-cameras", help="folder of measured camera CSVs for the learned prior (e.g. "
                        "../shared/data/cameras/ampas); each camera's brand is left out of its prior")
    parser.add_argument("--cameras", help="comma-separated measured cameras instead of the six (e.g. the four "
                        "held out: Canon_EOS_R5,Nikon_D7000,Fujifilm_X-T4,Canon_EOS_600D)")
    args = parser.parse_args()

    cameras = [("analytic (3150 K)", ANALYTIC, "blackbody:3150")]
    for name in (args.cameras.split(",") if args.cameras else MEASURED):
        path = AMPAS / f"{name}_380_780_5.csv"
        if path.exists():
            cameras.append((f"{name} (A)", path, "A"))
        else:
            print(f"calibration_degradation: skipped {name}: {path} is absent", file=sys.stderr)
    results = {label: evaluate(args.perfuse, path, light, args.draws, args.prior_cameras)
               for label, path, light in cameras}

    bits_names = ["bits%d" % b if b < 16 else "ideal" for b in BITS]
    jpeg_names = ["jpeg%d" % q for q in QUALITIES]
    noise_names = ["noise%.3f" % s for s in NOISE]
    print("| camera | channel | " + " | ".join(bits_names + jpeg_names + noise_names) + " |")
    print("|---|---|" + "---|" * (len(bits_names) + len(jpeg_names) + len(noise_names)))
    for label, summary in results.items():
        for channel in "RGB":
            cells = [f"{summary[n][channel]:.3f}" for n in bits_names + jpeg_names + noise_names]
            print(f"| {label} | {channel} | " + " | ".join(cells) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    for label, summary in results.items():
        axes[0].plot(BITS, [100 * worst(summary, n) for n in bits_names], marker="o", label=label)
        axes[1].plot(QUALITIES, [100 * worst(summary, n) for n in jpeg_names], marker="o", label=label)
        axes[2].plot(NOISE, [100 * worst(summary, n) for n in noise_names], marker="o", label=label)
    axes[0].set_xlabel("bit depth (16: ideal)")
    axes[1].set_xlabel("JPEG quality (8 bit, then JPEG)")
    axes[2].set_xlabel(f"thermal noise σt (σp = 0.01, RGGB mosaic; RMS over {args.draws} draws)")
    axes[0].set_ylabel("worst channel: curve RMS, % of its peak")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.axhline(7, color="grey", linestyle=":", linewidth=1)
        axis.axhline(8, color="grey", linestyle="--", linewidth=1)
    axes[0].legend(fontsize=8)
    figure.suptitle("Chart calibration under capture degradations (ColorChecker 24; dotted 7 %, dashed 8 %: "
                    "issue 23's 8-bit and JPEG targets)")
    figure.tight_layout()
    out = Path(args.out)
    temporary = out.with_name(out.stem + ".tmp.png")
    figure.savefig(temporary, dpi=90)
    temporary.replace(out)
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
