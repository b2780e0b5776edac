"""The `perfuse-farm` command (also `python3 -m perfuse.farm`): a batch of a frame-range verb on Dask.

    perfuse-farm [--scheduler tcp://host:8786 | --workers N] --frames 1-150 [--chunk 4] [--retries 2]
                 [--perfuse PATH] [--task-timeout S] [--threads T] [--json] [--quiet]
                 KIND KIND-OPTIONS... [-- ARGUMENTS FOR THE VERB]

Kinds (perfuse.farm.kinds): rig-eval RIG --curve C --out H.%04d.exr; invert PHOTO --lut L --out-dir D;
session-project SESSION --out-dir D; from-take TAKE --rig R --meshes M --out-dir D (chunks, then one
merge after all of them); each --output d.%04d.csv -- VERB ARGS (%04d: the frame).
A line per finished task on stderr, the summary on stdout (--json: machine-readable). Exit 0 when every
frame was written or skipped, 1 when a task failed (the rest still complete) or the batch could not
start, 2 on a usage error.
"""

import argparse
import json
import logging
import sys

from . import kinds
from .engine import Batch, FarmError, default_perfuse, error_text, first_line, parse_frames, run_batch


def parser():
    p = argparse.ArgumentParser(
        prog="perfuse-farm",
        description="Run a frame-range perfuse verb as one Dask task per frame chunk, on a Dask scheduler "
                    "or a local cluster. Arguments after -- go to the verb.")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://farm:8786 (default: a local "
                                           "cluster in this process)")
    where.add_argument("--workers", type=int, help="Local cluster: concurrent tasks (default: the cores)")
    p.add_argument("--frames", required=True, help="Frames: 1-150, 7, 1-10,20-30")
    p.add_argument("--chunk", type=int, default=4, help="Frames per task (default 4)")
    p.add_argument("--retries", type=int, default=2, help="Dask retries of a task that fails (default 2)")
    p.add_argument("--perfuse", help=f"The perfuse binary, at this path on every worker (default: $PERFUSE_CLI, "
                                     f"else perfuse on the PATH, else the one built or installed with this "
                                     f"package; now {default_perfuse()!r})")
    p.add_argument("--task-timeout", type=float, help="Seconds one verb invocation may run")
    p.add_argument("--threads", type=int, help="perfuse --threads for every verb (default: all cores)")
    p.add_argument("--wait-workers", type=int, default=1,
                   help="With --scheduler: workers to wait for before submitting (default 1)")
    p.add_argument("--connect-timeout", type=float, default=60, help="Seconds to reach the scheduler and "
                                                                     "its workers (default 60)")
    p.add_argument("--no-split", action="store_true",
                   help="Report a failed chunk as a whole instead of rerunning its frames one by one")
    p.add_argument("--json", action="store_true", help="The summary as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="No line per task")
    sub = p.add_subparsers(dest="kind", required=True, metavar="KIND")
    for kind in kinds.KINDS.values():
        k = sub.add_parser(kind.name, help=kind.help, description=f"{kind.help} ({kind.origin})")
        for option in kind.options:
            if option.positional:
                k.add_argument(option.name, help=option.help)
            else:
                k.add_argument(option.flag, dest=option.name, required=option.required, help=option.help)
    return p


def print_task(task, finished, total):
    if task.state == "done":
        counts = [f"{len(task.written)} written"] + ([f"{len(task.skipped)} skipped"] if task.skipped else []) \
            + ([f"{len(task.done)} done"] if task.done else [])
        retried = " (retried)" if task.retried else ""
        line = f"[{finished}/{total}] {task.frames} done on {task.worker} in {task.seconds:.2f} s " \
               f"({', '.join(counts)}){retried}"
    elif task.state == "split":
        line = f"[{finished}/{total}] {task.frames} failed as a chunk, rerunning frame by frame: " \
               f"{first_line(task.error)}"
    elif task.state == "not run":
        line = f"[{finished}/{total}] {task.frames} not run: {task.error}"
    else:
        line = f"[{finished}/{total}] {task.frames} FAILED: {first_line(task.error)}"
    print(f"perfuse-farm: {line}", file=sys.stderr, flush=True)


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = []
    if "--" in argv:
        at = argv.index("--")
        argv, extra = argv[:at], argv[at + 1:]
    args = parser().parse_args(argv)
    params = {option.name: getattr(args, option.name) for option in kinds.kind(args.kind).options}
    params["extra"] = extra
    # Dask's own warnings (a slow event loop on a loaded host) would bury the task lines.
    logging.getLogger("distributed").setLevel(logging.ERROR)
    try:
        frames = parse_frames(args.frames)
        report = run_batch(Batch(args.kind, params, frames, args.chunk), scheduler=args.scheduler,
                           workers=args.workers, perfuse=args.perfuse, retries=args.retries,
                           timeout=args.task_timeout, threads=args.threads, split_failed=not args.no_split,
                           wait_workers=args.wait_workers, connect_timeout=args.connect_timeout,
                           on_task=None if args.quiet else print_task)
    except FarmError as error:
        print(f"perfuse-farm: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("perfuse-farm: interrupted: tasks not started are cancelled; verbs already running finish "
              "their frames (atomically), and a rerun skips them", file=sys.stderr)
        return 130
    print(json.dumps(report.as_json(), indent=2) if args.json else report.summary())
    return 0 if report.ok else 1


__all__ = ["main", "parser", "error_text"]
