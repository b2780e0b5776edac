"""perfuse.farm — capture batches on Dask distributed (issue 14; docs/farm.md).

A batch is a CLI verb that takes a frame range and writes one output per frame (`rig eval` over a shot,
`invert` over a photo sequence, `session project`, any per-frame verb; `session from-take` in chunks and
then one merge task that depends on all of them): split into one Dask task per frame chunk, each task
running the same `perfuse` command a single machine would, on a scheduler given by address or on a local
cluster. Outputs are written by the verbs, atomically and idempotently
(--skip-existing), with one SOURCE_DATE_EPOCH for the batch, so they are byte-identical to a
single-machine run. The command is `perfuse-farm` (perfuse.farm.cli); from Python:

    from perfuse import farm
    report = farm.run_batch(farm.Batch("rig-eval", {"rig": "face.perfuse", "curve": "w.csv",
                                                    "out": "H.%04d.exr"}, farm.parse_frames("1-150")),
                            scheduler="tcp://farm:8786")
    print(report.summary()); assert report.ok

Modules: kinds (the registry of batch kinds: frames → argv), task (what a worker runs, sent by value),
engine (submission, retries, the report), cli (the command).
"""

from .engine import Batch, BatchReport, FarmError, TaskReport, chunks, parse_frames, run_batch
from .kinds import KINDS, BatchKind, Option, Step, kind, register, verb_available
from .cli import main

__all__ = ["Batch", "BatchKind", "BatchReport", "FarmError", "KINDS", "Option", "Step", "TaskReport", "chunks",
           "kind", "main", "parse_frames", "register", "run_batch", "verb_available"]
