#!/usr/bin/env python3
"""Runs Perfuse's benchmarks next to their peers in the same run and prints median ratios.

Two kinds of peers:
  * Google Benchmark binaries (bench/*_bench) whose benchmarks come in pairs named
    BM_<op>/perfuse and BM_<op>/peer_<who>; repetitions interleave, medians are compared.
  * Whole commands (the CLI against a reference tool), run alternately N times each.

Ratios above 1 mean Perfuse is slower. The machines are noisy: read medians and ratios, never one time.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_benchmark_binary(binary, repetitions):
    out = subprocess.run(
        [binary, f"--benchmark_repetitions={repetitions}", "--benchmark_enable_random_interleaving=true",
         "--benchmark_format=json", "--benchmark_report_aggregates_only=false"],
        check=True, capture_output=True, text=True)
    report = json.loads(out.stdout)
    times = {}
    for row in report["benchmarks"]:
        if row.get("run_type") != "iteration":
            continue
        times.setdefault(row["run_name"], []).append(row["real_time"])
    return times


def pair_rows(times):
    rows = []
    for name, ours in sorted(times.items()):
        op, _, who = name.rpartition("/")
        if who != "perfuse":
            continue
        for peer_name, theirs in sorted(times.items()):
            if peer_name.startswith(op + "/peer_"):
                rows.append((op, peer_name.rpartition("/")[2], statistics.median(ours), statistics.median(theirs)))
    return rows


def time_command(command, runs):
    samples = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        samples.append(time.perf_counter() - start)
    return samples


def command_peers(build, runs):
    """perfuse info (full statistics) against oiiotool --stats on the same EXR."""
    cli = build / "bin" / "perfuse"
    with tempfile.TemporaryDirectory() as folder:
        image = Path(folder) / "noise.exr"
        subprocess.run(["oiiotool", "--pattern", "noise:type=uniform:min=0:max=1", "2048x2048", "3",
                        "-d", "float", "-o", str(image)], check=True)
        ours, theirs = [], []
        for _ in range(runs):  # alternate, so drift hits both alike
            ours += time_command([str(cli), "--threads", "1", "info", "--json", str(image)], 1)
            theirs += time_command(["oiiotool", "--threads", "1", "--stats", str(image)], 1)
        return [("perfuse info vs oiiotool --stats (2048² RGB float EXR)", "oiiotool",
                 statistics.median(ours) * 1e3, statistics.median(theirs) * 1e3)]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default="build", help="build folder (default: build)")
    parser.add_argument("--repetitions", type=int, default=5)
    parser.add_argument("--runs", type=int, default=7, help="runs of each whole command")
    args = parser.parse_args()
    build = Path(args.build).resolve()
    rows = []
    for binary in sorted((build / "bin").glob("*_bench")):
        rows += pair_rows(run_benchmark_binary(str(binary), args.repetitions))
    rows += command_peers(build, args.runs)
    print(f"{'benchmark':<58} {'peer':<10} {'perfuse ms':>11} {'peer ms':>9} {'ratio':>6}")
    for op, peer, ours, theirs in rows:
        print(f"{op:<58} {peer:<10} {ours:>11.2f} {theirs:>9.2f} {ours / theirs:>6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
