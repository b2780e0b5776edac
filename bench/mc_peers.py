#!/usr/bin/env python3
"""`perfuse mc run` against MCML 1.2.2 per core, on the same slabs and photon counts, alternately.

For each slab (the two-layer skin at 550 nm and the seven-layer skin of issue 25) and each of --runs
rounds, runs one after another, each pinned to one core (taskset -c CORE) with one thread:
  * perfuse with the photon lanes (the default on a CPU with AVX2 and FMA),
  * perfuse with the scalar reference kernel (PERFUSE_SIMD=sse),
  * MCML (the binary given by --mcml, built from its C source; the input file is written here),
  * perfuse with one photon (the process's start-up cost, subtracted in the "net" columns),
and reads each child's CPU time (user + system, from wait4). Prints medians of photons per second per
core, the ratios to MCML, and Rd: perfuse's mean over its runs (each with its own seed) ± the standard
error from its per-photon estimates, MCML's mean ± the standard error from the spread of its runs
(MCML seeds itself from the clock), and their difference in combined standard errors.

MCML is not part of Perfuse and is never fetched by this script: build it yourself and pass its path
(docs/spectral.md, "Speed" says how it was built for the figures there). Without --mcml only the two
perfuse kernels are compared.

    python3 bench/mc_peers.py --build build --mcml /path/to/mcml [--runs 5] [--core 0]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

# n;mua;mus;g;d in mm and mm^-1, top to bottom; air above and below.
SLABS = {
    "two-layer skin, 550 nm": "1.4;2.19;18.7;0.8;0.25 | 1.4;0.505;9.35;0.8;20",
    "seven-layer skin": ("1.53;0.02;100;0.9;0.02 | 1.34;0.015;40;0.85;0.08 | 1.4;0.07;30;0.8;0.1 | "
                         "1.39;0.1;35;0.9;0.08 | 1.4;0.07;20;0.76;1.62 | 1.39;0.1;35;0.95;0.2 | "
                         "1.44;0.03;15;0.8;5.9"),
}


def cpu_seconds(command, env=None, cwd=None):
    """Runs `command`; returns (CPU seconds of the child, its stdout)."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, cwd=cwd)
    out = process.stdout.read()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{command[0]} exited {process.returncode}")
    return usage.ru_utime + usage.ru_stime, out.decode()


def mcml_input(layers, photons, output):
    """MCML's .mci for `layers` (mm → cm: coefficients × 10, thicknesses / 10); a coarse 40 × 50 grid."""
    lines = ["1.0", "1", f"{output} A", str(photons), "0.01 0.01", "40 50 1"]
    rows = [[float(v) for v in layer.split(";")] for layer in layers.split("|")]
    lines.append(str(len(rows)))
    lines.append("1.0")
    for n, mua, mus, g, d in rows:
        lines.append(f"{n} {mua * 10:g} {mus * 10:g} {g} {d / 10:g}")
    lines.append("1.0")
    return "\n".join(lines) + "\n"


def mcml_rd(mco):
    """Rd from the RAT block of an MCML .mco file."""
    lines = Path(mco).read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("RAT"))
    return float(lines[start + 2].split()[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default="build", help="build folder (default: build)")
    parser.add_argument("--mcml", help="MCML 1.2.2 binary (built from source; not provided by Perfuse)")
    parser.add_argument("--runs", type=int, default=5, help="alternating rounds (default 5)")
    parser.add_argument("--core", type=int, default=0, help="the core every run is pinned to (default 0)")
    parser.add_argument("--photons", type=int, nargs=2, default=[1000000, 200000], metavar=("SLAB", "SKIN7"),
                        help="photons for the two-layer and the seven-layer slab (default 1000000 200000)")
    args = parser.parse_args()
    cli = str(Path(args.build).resolve() / "bin" / "perfuse")
    pin = ["taskset", "-c", str(args.core)]
    lanes_env = dict(os.environ)
    lanes_env.pop("PERFUSE_SIMD", None)
    scalar_env = dict(lanes_env, PERFUSE_SIMD="sse")
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for (name, layers), photons in zip(SLABS.items(), args.photons):
            times = {"lanes": [], "scalar": [], "mcml": [], "start": []}
            rd = {"lanes": [], "scalar": [], "mcml": []}
            se = {"lanes": [], "scalar": []}
            mci = Path(folder) / "run.mci"
            mci.write_text(mcml_input(layers, photons, "run.mco"))
            for run in range(args.runs):
                for kernel, env in (("lanes", lanes_env), ("scalar", scalar_env)):
                    seconds, out = cpu_seconds(pin + [cli, "--threads", "1", "-q", "mc", "run", "--json", "--layers",
                                                      layers, "--photons", str(photons), "--seed", str(run + 1)],
                                               env=env)
                    result = json.loads(out)
                    times[kernel].append(seconds)
                    rd[kernel].append(result["Rd"])
                    se[kernel].append(result["Rd_stderr"])
                if args.mcml:
                    seconds, _ = cpu_seconds(pin + [args.mcml, "run.mci"], cwd=folder)
                    times["mcml"].append(seconds)
                    rd["mcml"].append(mcml_rd(Path(folder) / "run.mco"))
                seconds, _ = cpu_seconds(pin + [cli, "--threads", "1", "-q", "mc", "run", "--json", "--layers", layers,
                                                "--photons", "1"], env=lanes_env)
                times["start"].append(seconds)
            rows.append((name, photons, times, rd, se))
    start_note = []
    for name, photons, times, rd, se in rows:
        start = statistics.median(times["start"])
        print(f"\n{name}: {photons} photons, {args.runs} alternating runs, core {args.core}, CPU time (medians)")
        print(f"  perfuse start-up (1 photon): {start:.3f} s")
        print(f"  {'':<16} {'CPU s':>8} {'photons/s':>11} {'net photons/s':>14} {'x MCML':>7} {'net x MCML':>11}"
              f" {'Rd':>9} {'± s.e.':>8}")
        mcml_rate = photons / statistics.median(times["mcml"]) if times["mcml"] else None
        for who in ("lanes", "scalar", "mcml"):
            if not times[who]:
                continue
            cpu = statistics.median(times[who])
            rate = photons / cpu
            net = photons / max(cpu - start, 1e-9) if who != "mcml" else rate
            mean_rd = statistics.fmean(rd[who])
            if who == "mcml":
                spread = statistics.stdev(rd[who]) if len(rd[who]) > 1 else float("nan")
                rd_se = spread / len(rd[who]) ** 0.5
            else:
                rd_se = (sum(s * s for s in se[who]) ** 0.5) / len(se[who])
            ratio = f"{rate / mcml_rate:7.2f}" if mcml_rate else f"{'':>7}"
            net_ratio = f"{net / mcml_rate:11.2f}" if mcml_rate else f"{'':>11}"
            label = {"lanes": "perfuse lanes", "scalar": "perfuse scalar", "mcml": "MCML 1.2.2"}[who]
            print(f"  {label:<16} {cpu:8.3f} {rate:11.4g} {net:14.4g} {ratio} {net_ratio} {mean_rd:9.5f} {rd_se:8.5f}")
            rd[who + "_se"] = rd_se
        if times["mcml"]:
            for who in ("lanes", "scalar"):
                z = (statistics.fmean(rd[who]) - statistics.fmean(rd["mcml"])) / (
                    rd[who + "_se"] ** 2 + rd["mcml_se"] ** 2) ** 0.5
                print(f"  Rd {who} − MCML: {z:+.2f} combined standard errors")
        print(f"  MCML Rd per run: {', '.join(f'{v:.5f}' for v in rd['mcml'])}" if times["mcml"] else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
