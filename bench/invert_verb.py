#!/usr/bin/env python3
"""The whole `perfuse invert` verb on a 24-megapixel photo, I/O reported beside the per-pixel lookup.

Writes the inversion benchmark's table and photo as files (build/bin/inversion_bench --write-photo=DIR:
lut.exr, a 6000 x 4000 16-bit TIFF), then runs

    perfuse invert photo.tif --lut lut.exr --out-dir OUT --overwrite --json [--no-previews]

--rounds times with and without previews and prints the median of each step the verb reports in its JSON
(`seconds`: building the inverse, reading the photo, the per-pixel inversion, writing the four float EXRs
and the four PNG previews side by side) and of the process's whole wall time. Debian's python3:

    /usr/bin/python3 bench/invert_verb.py --build build
"""
import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default="build")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    build = Path(args.build).resolve()
    with tempfile.TemporaryDirectory() as folder:
        info = json.loads(subprocess.run([str(build / "bin" / "inversion_bench"), f"--write-photo={folder}"],
                                         check=True, capture_output=True, text=True).stdout)
        rows = {}
        for _ in range(args.rounds):
            for previews in (True, False):
                command = [str(build / "bin" / "perfuse"), "--threads", str(args.threads), "invert", info["photo"],
                           "--lut", info["lut"], "--out-dir", f"{folder}/out", "--overwrite", "--json"]
                if not previews:
                    command.append("--no-previews")
                start = time.perf_counter()
                out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
                wall = time.perf_counter() - start
                frame = json.loads(out)[0]
                key = "with previews" if previews else "--no-previews"
                for step, seconds in list(frame["seconds"].items()) + [("whole process (wall)", wall)]:
                    rows.setdefault(key, {}).setdefault(step, []).append(seconds * 1e3)
    print(f"perfuse invert, {info['width']} x {info['height']} 16-bit TIFF, {args.threads} threads, "
          f"median of {args.rounds} rounds (ms):")
    for key, steps in rows.items():
        print(f"  {key}:")
        for step, times in steps.items():
            print(f"    {step:22s} {statistics.median(times):9.1f}   (runs: {', '.join(f'{t:.0f}' for t in times)})")


if __name__ == "__main__":
    main()
