#!/usr/bin/env python3
"""Two or more builds of a Google Benchmark binary, side by side: alternating rounds, medians.

These machines are noisy (±20–30 % between runs), so a change is judged by running the binary built
before it and the one built after it alternately, round after round, and comparing medians; where the
filter selects a memcpy peer (a benchmark whose name contains "memcpy"), each row is also given as its
ratio to that peer in the same run, the figure the docs quote.

    cp build/bin/blend_bench /tmp/blend_bench_before      # before the change; then rebuild
    /usr/bin/python3 bench/ab_compare.py --filter rig_eval --rounds 10 \\
        /tmp/blend_bench_before build/bin/blend_bench
"""
import argparse
import csv
import io
import statistics
import subprocess
import sys
from collections import defaultdict


def run_once(binary, bench_filter, repetitions):
    out = subprocess.run(
        [binary, f"--benchmark_filter={bench_filter}", f"--benchmark_repetitions={repetitions}",
         "--benchmark_report_aggregates_only=true", "--benchmark_format=csv"],
        check=True, capture_output=True, text=True).stdout
    lines = out[out.index("name,"):] if "name," in out else ""
    times = {}
    for row in csv.DictReader(io.StringIO(lines)):
        if row["name"].endswith("_median"):
            times[row["name"][:-len("_median")]] = float(row["real_time"])
    if not times:
        sys.exit(f"ab_compare: {binary} reported no median for filter '{bench_filter}'")
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("binaries", nargs="+", help="benchmark binaries to alternate")
    parser.add_argument("--filter", required=True, help="--benchmark_filter for every binary")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--repetitions", type=int, default=7)
    args = parser.parse_args()
    results = {b: defaultdict(list) for b in args.binaries}
    for round_index in range(args.rounds):
        for binary in args.binaries:
            for name, t in run_once(binary, args.filter, args.repetitions).items():
                results[binary][name].append(t)
        print(f"round {round_index + 1}/{args.rounds}", file=sys.stderr)
    for binary in args.binaries:
        rows = results[binary]
        peers = [n for n in rows if "memcpy" in n]
        print(binary)
        for name, times in rows.items():
            line = f"  {name:60s} median {statistics.median(times):9.2f}"
            if peers and name not in peers:
                ratios = [t / m for t, m in zip(times, rows[peers[0]])]
                line += f"   ratio to memcpy {statistics.median(ratios):.2f} [{min(ratios):.2f}-{max(ratios):.2f}]"
            print(line)


if __name__ == "__main__":
    main()
