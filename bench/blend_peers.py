#!/usr/bin/env python3
"""The wheel blend's benchmarks against their numpy + OpenCV peers, side by side in one run.

Runs build/bin/blend_bench (Perfuse, and a memcpy of the same bytes) and, alternately with it, the
peers a user could write with Debian's python3-opencv and numpy:
  * disc mean and standard deviation: cv2.filter2D twice (H and H²) with the same normalised disc
    kernel (dx² + dy² <= r²) and the same mirrored border (BORDER_REFLECT), then sqrt(E[H²] − E[H]²);
  * rig evaluation: Σ wi gi biasi and Σ wi gi scalei at low resolution (numpy), cv2.resize
    (INTER_LINEAR, pixel centres aligned like Perfuse) to 4096², then cv2.multiply / cv2.add into
    preallocated outputs.
Every figure is a median over rounds; ratios above 1 mean Perfuse is slower. Run with Debian's python3.

    /usr/bin/python3 bench/blend_peers.py --build build
"""
import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

SIZE = 4096
FACTOR = 4
RADII = [8, 16, 32, 64, 128]


def disc_kernel(r):
    y, x = np.mgrid[-r:r + 1, -r:r + 1]
    k = (x * x + y * y <= r * r).astype(np.float32)
    return k / k.sum()


def peer_disc(h, r):
    k = disc_kernel(r)
    mean = cv2.filter2D(h, -1, k, borderType=cv2.BORDER_REFLECT)
    squares = cv2.filter2D(h * h, -1, k, borderType=cv2.BORDER_REFLECT)
    return mean, np.sqrt(np.maximum(squares - mean * mean, 0))


def make_rig(rng):
    low = SIZE // FACTOR
    h0 = rng.normal(0, 0.005, (SIZE, SIZE)).astype(np.float32)
    biases = [rng.uniform(0.03, 0.09, (low, low)).astype(np.float32) for _ in range(7)]
    scales = [np.ones((low, low), np.float32)] + [rng.uniform(0.5, 1.5, (low, low)).astype(np.float32)
                                                  for _ in range(6)]
    weights = [0.1, 0.2, 0.1, 0.15, 0.15, 0.1, 0.2]  # neutral + six expressions, gains folded in
    return h0, biases, scales, weights


def peer_eval(h0, biases, scales, weights, out, bias_up, scale_up):
    bias = sum(w * b for w, b in zip(weights, biases))
    scale = sum(w * s for w, s in zip(weights, scales))
    cv2.resize(bias, (SIZE, SIZE), dst=bias_up, interpolation=cv2.INTER_LINEAR)
    cv2.resize(scale, (SIZE, SIZE), dst=scale_up, interpolation=cv2.INTER_LINEAR)
    cv2.multiply(h0, scale_up, dst=out)
    cv2.add(out, bias_up, dst=out)
    return out


def time_call(call, runs):
    samples = []
    for _ in range(runs):
        start = time.perf_counter()
        call()
        samples.append((time.perf_counter() - start) * 1e3)
    return samples


def perfuse_times(binary, bench_filter, repetitions):
    out = subprocess.run([binary, f"--benchmark_filter={bench_filter}", f"--benchmark_repetitions={repetitions}",
                          "--benchmark_format=json", "--benchmark_report_aggregates_only=false"],
                         check=True, capture_output=True, text=True)
    times = {}
    for row in json.loads(out.stdout)["benchmarks"]:
        if row.get("run_type") == "iteration":
            times.setdefault(row["run_name"], []).append(row["real_time"])
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default="build")
    parser.add_argument("--rounds", type=int, default=3, help="alternations of Perfuse and the peers")
    parser.add_argument("--radii", default=",".join(map(str, RADII)))
    args = parser.parse_args()
    binary = str(Path(args.build).resolve() / "bin" / "blend_bench")
    radii = [int(r) for r in args.radii.split(",")]
    rng = np.random.default_rng(1)
    h = (0.05 + rng.normal(0, 0.005, (SIZE, SIZE))).astype(np.float32)
    h0, biases, scales, weights = make_rig(rng)
    out, bias_up, scale_up = (np.empty((SIZE, SIZE), np.float32) for _ in range(3))

    ours, theirs = {}, {}
    disc_filter = "BM_disc_statistics_4096/perfuse/r:(" + "|".join(map(str, radii)) + ")/"
    for _ in range(args.rounds):  # alternate, so drift on a shared machine hits both alike
        for name, samples in perfuse_times(binary, "BM_rig_eval", 5).items():
            ours.setdefault(name, []).extend(samples)
        for name, samples in perfuse_times(binary, disc_filter, 1).items():
            ours.setdefault(name, []).extend(samples)
        theirs.setdefault("eval", []).extend(
            time_call(lambda: peer_eval(h0, biases, scales, weights, out, bias_up, scale_up), 5))
        for r in radii:
            theirs.setdefault(r, []).extend(time_call(lambda: peer_disc(h, r), 1))

    med = {k: statistics.median(v) for k, v in ours.items()}
    rows = []
    eval_ms = med["BM_rig_eval_4096_6expr/perfuse/real_time"]
    memcpy_ms = med["BM_rig_eval_4096_6expr/peer_memcpy/real_time"]
    rows.append(("rig eval 4096², 6 expressions, f = 4", "memcpy", eval_ms, memcpy_ms))
    rows.append(("rig eval 4096², 6 expressions, f = 4", "numpy+cv2", eval_ms, statistics.median(theirs["eval"])))
    for r in radii:
        rows.append((f"disc mean+stddev 4096², r = {r}", "cv2.filter2D",
                     med[f"BM_disc_statistics_4096/perfuse/r:{r}/real_time"], statistics.median(theirs[r])))
    print(f"threads: oneTBB default / cv2.getNumThreads() = {cv2.getNumThreads()}; rounds: {args.rounds}")
    print(f"{'benchmark':<42} {'peer':<13} {'perfuse ms':>11} {'peer ms':>9} {'ratio':>6}")
    for op, peer, a, b in rows:
        print(f"{op:<42} {peer:<13} {a:>11.1f} {b:>9.1f} {a / b:>6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
