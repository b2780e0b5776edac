#!/usr/bin/env python3
"""Two (or more) `perfuse` builds running the same `perfuse invert`, alternated in one run: medians.

    /usr/bin/python3 bench/invert_ab.py --photo photo.exr --lut lut.exr --rounds 5 OLD/perfuse NEW/perfuse

Each round runs every binary once, in order, on the photo with its default outputs (`invert PHOTO --lut L
--out-dir OUT --overwrite --json`, previews included), and records the process's wall time, its CPU time
(user + system of the child, steadier than wall time on a loaded machine), the verb's own `write` step
(seconds.write in its JSON) and the bytes it wrote. Prints a Markdown table of the medians and each
binary's ratio to the first.
"""
import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path


def child_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(binary, photo, lut, out, threads):
    shutil.rmtree(out, ignore_errors=True)
    command = [binary, "--threads", str(threads), "invert", photo, "--lut", lut, "--out-dir", out, "--overwrite",
               "--json"]
    start, cpu = time.perf_counter(), child_cpu()
    result = subprocess.run(command, check=True, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - start, child_cpu() - cpu
    report = json.loads(result.stdout)
    report = report[0] if isinstance(report, list) else report
    written = sum(p.stat().st_size for p in Path(out).iterdir())
    return {"wall": wall, "cpu": cpu, "write": report["seconds"]["write"], "bytes": written}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("binaries", nargs="+")
    parser.add_argument("--photo", required=True)
    parser.add_argument("--lut", required=True)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    binaries = [str(Path(b).resolve()) for b in args.binaries]
    runs = {b: [] for b in binaries}
    with tempfile.TemporaryDirectory(prefix="perfuse_invert_ab_") as folder:
        for _ in range(args.rounds):
            for index, binary in enumerate(binaries):
                runs[binary].append(run_once(binary, args.photo, args.lut, f"{folder}/out{index}", args.threads))
    print(f"`perfuse invert {Path(args.photo).name}`, default outputs, --threads {args.threads}, medians of "
          f"{args.rounds} alternated rounds, load average {os.getloadavg()[0]:.1f}\n")
    print("| binary | wall s | CPU s | write step s | MB written | CPU / first |")
    print("|---|---|---|---|---|---|")
    first_cpu = None
    for binary, samples in runs.items():
        median = {key: statistics.median(s[key] for s in samples) for key in ("wall", "cpu", "write", "bytes")}
        first_cpu = first_cpu or median["cpu"]
        print(f"| {binary} | {median['wall']:.2f} | {median['cpu']:.2f} | {median['write']:.2f} | "
              f"{median['bytes'] / 1e6:.1f} | {median['cpu'] / first_cpu:.2f} |")


if __name__ == "__main__":
    main()
