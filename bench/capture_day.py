#!/usr/bin/env python3
"""A capture day end to end: a synchronised take -> `session from-take` -> `session project` (with the
per-texel chromophore inversion) -> UV maps, each stage timed beside its I/O floor.

The take is recorded with Aravis' in-process simulated cameras (`perfuse capture record --camera fake:S`,
BayerRG8, as tests/integration/test_take_session_cli.py does); the rig and the head mesh come from
`perfuse session simulate --rig opencv` (cameras that see the head), the rig's cameras renamed to hold the
recorder's serials; the skin LUT is the inversion benchmark's (build/bin/inversion_bench --write-photo).
The fake sensor is at most 2048 x 2048, so the default take is 4 cameras x 2048 x 2048 (4.2 MP) x 150
frames; --small is 4 x 1024 x 1024 x 8 frames.

Every stage runs on --threads cores (default 2). Its floor is the same bytes read and written by the same
libraries with no processing and no compression, measured in the same run (build/bin/outputs_bench
--floor: each input file read by OpenImageIO in its own pixel type, each output file written again
uncompressed in its own format and pixel types). Ratios above 1 are how far a stage is from its floor.

`--only from-take --repeat 3` times `session from-take` alone, alternating its peers in the same run: the
frames developed in parallel (the default, --frames-in-flight = --threads), one after another
(--frames-in-flight 1, each frame's demosaicing threaded), two farm chunks run one after the other and
merged (--chunk, --merge), and with --baseline an older build's perfuse; medians of wall and CPU seconds.

    /usr/bin/python3 bench/capture_day.py --build build --small
    /usr/bin/python3 bench/capture_day.py --build build            # the full take (hours of disk: ~40 GB)
    /usr/bin/python3 bench/capture_day.py --build build --small --only from-take --repeat 3 \
        --baseline ../main/build/bin/perfuse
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


def cpu_seconds():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(command, timed=None, **kwargs):
    """(wall seconds, stdout); with `timed` (a list), appends (wall, CPU) seconds to it."""
    start, cpu = time.perf_counter(), cpu_seconds()
    out = subprocess.run([str(c) for c in command], check=True, capture_output=True, text=True, **kwargs)
    wall = time.perf_counter() - start
    if timed is not None:
        timed.append((wall, cpu_seconds() - cpu))
    return wall, out.stdout


def from_take_peers(args, cli, take, common, frames):
    """`session from-take` alone, its peers alternated --repeat times: a table of medians."""
    threads = ["--threads", args.threads]
    half = frames // 2
    peers = {f"parallel (--frames-in-flight {args.threads}, the default)": [[cli, *threads, *common]],
             "one after another (--frames-in-flight 1)": [[cli, *threads, *common, "--frames-in-flight", 1]],
             "two chunks one after the other + merge": [
                 [cli, *threads, *common, "--chunk", "--frames", f"0-{half - 1}"],
                 [cli, *threads, *common, "--chunk", "--frames", f"{half}-{frames - 1}"],
                 [cli, *threads, *common, "--merge"]]}
    if args.baseline:
        peers[f"baseline {args.baseline}"] = [[Path(args.baseline).resolve(), *threads, *common]]
    times = {name: [] for name in peers}
    for _ in range(args.repeat):
        for name, commands in peers.items():
            shutil.rmtree(take / "chunks", ignore_errors=True)
            timed = []
            for command in commands:
                run(command, timed)
            times[name].append((sum(t[0] for t in timed), sum(t[1] for t in timed)))
    first = next(iter(times.values()))
    reference = statistics.median(t[0] for t in first)
    print(f"\n`session from-take`, {frames} frames, --threads {args.threads}, medians of {args.repeat} alternated "
          f"runs, load average {os.getloadavg()[0]:.1f}\n")
    print("| peer | wall s | CPU s | frames / min | wall / parallel |")
    print("|---|---|---|---|---|")
    for name, runs in times.items():
        wall, cpu = statistics.median(t[0] for t in runs), statistics.median(t[1] for t in runs)
        print(f"| {name} | {wall:.1f} | {cpu:.1f} | {60 * frames / wall:.1f} | {wall / reference:.2f} |")


def floor(bench, reads, writes, threads):
    """(seconds, bytes) of the floor: reading `reads` and writing `writes` again uncompressed."""
    reads, writes = [str(p) for p in reads], [str(p) for p in writes]
    total = {"read_seconds": 0.0, "write_seconds": 0.0, "bytes_read": 0, "bytes_written": 0}
    for start in range(0, max(len(reads), len(writes)), 64):  # keep command lines short
        chunk_reads, chunk_writes = reads[start:start + 64], writes[start:start + 64]
        _, out = run([bench, "--floor", f"--threads={threads}", "--read", *chunk_reads, "--write", *chunk_writes])
        for key, value in json.loads(out).items():
            total[key] += value
    return total["read_seconds"] + total["write_seconds"], total["bytes_read"] + total["bytes_written"]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default="build")
    parser.add_argument("--small", action="store_true", help="4 cameras x 1024 x 1024 x 8 frames")
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--size", type=int, help="sensor region side, pixels (default 2048; --small 1024)")
    parser.add_argument("--frames", type=int, help="frames per camera (default 150; --small 8)")
    parser.add_argument("--uv-size", type=int, help="UV map side (default 2048; --small 1024)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--keep", help="work in this folder and keep it (default: a temporary folder)")
    parser.add_argument("--only", choices=["from-take"], help="time this stage alone, beside its peers")
    parser.add_argument("--repeat", type=int, default=3, help="--only: alternated runs of each peer")
    parser.add_argument("--baseline", help="--only: an older perfuse to run beside (e.g. main's build)")
    args = parser.parse_args()
    size = args.size or (1024 if args.small else 2048)
    frames = args.frames or (8 if args.small else 150)
    uv = args.uv_size or (1024 if args.small else 2048)
    build = Path(args.build).resolve()
    cli, bench = build / "bin" / "perfuse", build / "bin" / "outputs_bench"
    threads = ["--threads", args.threads]
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="perfuse_capture_day_"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        serials = [f"S{c}" for c in range(args.cameras)]
        take = folder / "take"
        shutil.rmtree(take, ignore_errors=True)
        camera_args = [a for s in serials for a in ("--camera", f"fake:{s}")]
        record_seconds, _ = run([cli, *threads, "capture", "record", *camera_args, "--frames", frames, "--fps", 5,
                                 "--region", f"0,0,{size},{size}", "--pixel-format", "BayerRG8", "--out-dir", take])
        simulated = folder / "simulated"
        shutil.rmtree(simulated, ignore_errors=True)
        run([cli, *threads, "session", "simulate", "--out-dir", simulated, "--frames", 1, "--cameras", args.cameras,
             "--image-size", f"{size}x{size}", "--uv-size", 64, "--rig", "opencv"])
        rig_text = (simulated / "rig.yml").read_text()
        for c in reversed(range(args.cameras)):  # cam10 before cam1
            rig_text = rig_text.replace(f"cam{c}", f"rig_{serials[c]}")
        rig = folder / "rig.yml"
        rig.write_text(rig_text)
        manifest = json.loads((take / "session.json").read_text())
        meshes = folder / "meshes"
        meshes.mkdir(exist_ok=True)
        mesh = json.loads((simulated / "perfuse_session.json").read_text())["frames"][0]["mesh"]
        for group in manifest["frames"]:
            shutil.copy(simulated / mesh, meshes / f"head_{group['index']:04d}.obj")
        lut = json.loads(run([build / "bin" / "inversion_bench", f"--write-photo={folder}"])[1])["lut"]
        raws = [take / entry["image"] for group in manifest["frames"] for entry in group["cameras"].values()
                if entry and entry.get("image")]

        common = ["session", "from-take", take, "--rig", rig, "--meshes", meshes / "head_####.obj", "--uv-size", uv,
                  "--lut", lut, "--json", "--overwrite"]
        if args.only == "from-take":
            from_take_peers(args, cli, take, common, len(manifest["frames"]))
            return
        rows = []
        seconds, out = run([cli, *threads, *common])
        session = json.loads((take / "perfuse_session.json").read_text())
        developed = [take / path for frame in session["frames"] for path in frame["images"].values()]
        floor_seconds, floor_bytes = floor(bench, raws, developed, args.threads)
        rows.append(("session from-take (develop raw frames)", len(session["frames"]), seconds, floor_seconds,
                     floor_bytes))

        colour = folder / "uv_colour"
        seconds, _ = run([cli, *threads, "session", "project", take, "--out-dir", colour, "--no-inversion",
                          "--overwrite", "--json"])
        written = sorted(colour.glob("frame_*.exr"))
        floor_seconds, floor_bytes = floor(bench, developed, written, args.threads)
        rows.append(("session project --no-inversion (colour)", len(written), seconds, floor_seconds, floor_bytes))

        maps = folder / "uv_maps"
        seconds, _ = run([cli, *threads, "session", "project", take, "--out-dir", maps, "--overwrite", "--json"])
        written = sorted(maps.glob("frame_*.exr"))
        floor_seconds, floor_bytes = floor(bench, developed, written, args.threads)
        rows.append(("session project (colour + per-texel inversion -> maps)", len(written), seconds, floor_seconds,
                     floor_bytes))

        print(f"Capture day: {args.cameras} cameras x {size} x {size} BayerRG8 x {frames} frames "
              f"(recorded in {record_seconds:.1f} s at 5 fps), UV {uv} x {uv}, --threads {args.threads}, "
              f"load average {os.getloadavg()[0]:.1f}\n")
        print("| stage | frames | seconds | frames / min | floor s (same bytes, uncompressed) | floor GB | ratio |")
        print("|---|---|---|---|---|---|---|")
        total = total_floor = 0.0
        for name, count, seconds, floor_seconds, floor_bytes in rows:
            if "--no-inversion" not in name:
                total, total_floor = total + seconds, total_floor + floor_seconds
            print(f"| {name} | {count} | {seconds:.1f} | {60 * count / seconds:.1f} | {floor_seconds:.1f} | "
                  f"{floor_bytes / 1e9:.2f} | {seconds / floor_seconds:.1f} |")
        print(f"| take -> maps (from-take + project) | {rows[0][1]} | {total:.1f} | {60 * rows[0][1] / total:.1f} | "
              f"{total_floor:.1f} | | {total / total_floor:.1f} |")
    finally:
        if not args.keep:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
