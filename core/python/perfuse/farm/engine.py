"""Runs a batch on Dask distributed: one task per frame chunk, retries, failures and a report.

    report = run_batch(Batch("rig-eval", {"rig": "face.perfuse", "curve": "w.csv", "out": "H.%04d.exr"},
                             parse_frames("1-150"), chunk=4), scheduler="tcp://farm:8786")
    print(report.summary())

A worker that dies while it holds a task: the scheduler reschedules the task on another worker (Dask's
own rule; after `distributed.scheduler.allowed-failures` deaths it gives up with KilledWorker), and the
report names the lost worker from the scheduler's "remove-worker" event. A verb that fails: Dask retries
the task `retries` times; a chunk that still fails is rerun frame by frame, so the report names the
frames that fail and those that do not are written. Every output is written by the verb itself,
atomically, with the same SOURCE_DATE_EPOCH on every task, so outputs are byte-identical to a
single-machine run with that SOURCE_DATE_EPOCH, whichever worker wrote them and however often.

A kind with a merge step (from-take) has one more task, submitted with every chunk task's future as an
argument: Dask's task graph runs it only after all of them succeeded. When a chunk still fails after its
retries, the merge is never run (the report says so, naming the chunk), so its outputs — the session
manifest — are not written; such kinds are not split frame by frame.
"""

import os
import shutil
import subprocess
import time
import uuid
from pathlib import Path
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

from . import kinds as kinds_module
from . import task as task_module


class FarmError(RuntimeError):
    """A batch that cannot start: a bad parameter, a missing verb, no scheduler or no workers."""


@dataclass
class Batch:
    kind: str                    # a name in perfuse.farm.kinds.KINDS
    params: Dict                 # the kind's options by name, plus "extra": arguments passed to the verb
    frames: List[int]            # sorted, unique
    chunk: int = 4               # frames per task


def parse_frames(text):
    """Frames from a frame list as every Perfuse tool reads it (perfuse.sequence.parse_frame_list, the
    core's: "1-150", "1-150x2", "7", "1-10,20-30"; negative frames allowed): a sorted list without repeats
    (the order tasks are cut in). A text it does not read is a FarmError with the core's message."""
    from .. import sequence

    try:
        return sorted(set(sequence.parse_frame_list(str(text), "--frames", allow_negative=True)))
    except ValueError as error:
        raise FarmError(str(error)) from None


def chunks(frames, size):
    """Contiguous (first, last) ranges of at most `size` frames covering `frames` (sorted, unique)."""
    if size < 1:
        raise FarmError(f"--chunk {size}: expected at least 1 frame per task")
    ranges = []
    for frame in frames:
        if ranges and frame == ranges[-1][1] + 1 and frame - ranges[-1][0] < size:
            ranges[-1][1] = frame
        else:
            ranges.append([frame, frame])
    return [tuple(r) for r in ranges]


def frame_text(first, last):
    return f"frame {first}" if first == last else f"frames {first}-{last}"


@dataclass
class TaskReport:
    key: str
    first: int
    last: int
    state: str = "pending"           # done, failed, split (failed as a chunk, rerun frame by frame), not run
    merge: bool = False              # the kind's final task after every chunk (first, last: all frames)
    worker: str = ""
    seconds: float = 0.0
    written: List[int] = field(default_factory=list)
    skipped: List[int] = field(default_factory=list)
    done: List[int] = field(default_factory=list)     # verbs that name their outputs themselves
    error: str = ""
    failed_attempts: List[Dict] = field(default_factory=list)   # {"worker", "error"} per failed try
    lost_workers: List[str] = field(default_factory=list)       # workers that died holding the task

    @property
    def frames(self):
        return "merge" if self.merge else frame_text(self.first, self.last)

    @property
    def retried(self):
        return bool(self.lost_workers) or len(self.failed_attempts) > (0 if self.state == "done" else 1)

    def retry_text(self):
        parts = [f"worker {worker} lost while it held the task" for worker in self.lost_workers]
        tries = self.failed_attempts if self.state == "done" else self.failed_attempts[:-1]
        parts += [f"failed on {a['worker']}: {first_line(a['error'])}" for a in tries]
        outcome = f"done on {self.worker}" if self.state == "done" else self.state
        return f"{self.frames}: {'; '.join(parts)}; {outcome}"


def first_line(text):
    lines = [line for line in str(text).splitlines() if line.strip()]
    error_lines = [line for line in lines if "error" in line.lower()]
    return (error_lines or lines or [""])[-1].strip()


@dataclass
class BatchReport:
    kind: str
    frames: List[int]
    scheduler: str
    workers: List[str]
    source_date_epoch: str
    threads: int = 1
    tasks: List[TaskReport] = field(default_factory=list)
    seconds: float = 0.0

    def _final(self):
        return [t for t in self.tasks if t.state != "split"]

    def _chunks(self):
        return [t for t in self._final() if not t.merge]

    @property
    def merge(self):
        """The merge task's report, or None for a kind without one."""
        return next((t for t in self.tasks if t.merge), None)

    @property
    def failed(self):
        """Failed tasks: chunks, and the merge when it ran and failed (not when it was not run)."""
        return [t for t in self._final() if t.state == "failed"]

    @property
    def retried(self):
        """Tasks run more than once: done after a failed attempt or a lost worker, or failed after a lost
        worker (a task that only failed, however often, is listed with the failures)."""
        return [t for t in self._final() if t.lost_workers or (t.state == "done" and t.failed_attempts)]

    @property
    def ok(self):
        return not self.failed and not (self.merge and self.merge.state != "done")

    def count(self, what):
        return sum(len(getattr(t, what)) for t in self._chunks())

    def failed_frames(self):
        return [f for t in self.failed if not t.merge for f in range(t.first, t.last + 1)]

    def summary(self):
        """The lines a TD reads: totals, then every retried and every failed task with its error."""
        frames = frame_ranges_text(self.frames)
        first = (f"perfuse-farm: {self.kind}, {frames} ({len(self.frames)} frames) in {len(self._final())} tasks "
                 f"on {len(self.workers)} worker{'s' if len(self.workers) != 1 else ''}, {self.threads} thread"
                 f"{'s' if self.threads != 1 else ''} ({self.scheduler}): "
                 f"{self.count('written')} written, {self.count('skipped')} skipped")
        if self.count("done"):
            first += f", {self.count('done')} done"
        failed_frames = len(self.failed_frames())
        first += f", {failed_frames} failed; {self.seconds:.2f} s"
        if self.merge is not None:
            first += {"done": f"; merged on {self.merge.worker}", "failed": "; merge FAILED",
                      "not run": "; merge not run"}.get(self.merge.state, f"; merge {self.merge.state}")
        lines = [first]
        if self.merge is not None and self.merge.state == "not run":
            lines.append(f"merge not run: {self.merge.error}")
        if self.retried:
            lines.append(f"retried {len(self.retried)} task{'s' if len(self.retried) != 1 else ''}:")
            lines += [f"  {t.retry_text()}" for t in self.retried]
        split = [t for t in self.tasks if t.state == "split"]
        if split:
            lines.append("failed as a chunk, rerun frame by frame:")
            lines += [f"  {t.frames}: {first_line(t.error)}" for t in split]
        if self.failed:
            lines.append(f"failed {len(self.failed)} task{'s' if len(self.failed) != 1 else ''}:")
            lines += [f"  {t.frames}: {t.error.strip()} ({max(1, len(t.failed_attempts))} attempt"
                      f"{'s' if len(t.failed_attempts) > 1 else ''})" for t in self.failed]
        return "\n".join(lines)

    def as_json(self):
        return {
            "kind": self.kind, "frames": len(self.frames), "scheduler": self.scheduler, "workers": self.workers,
            "threads": self.threads, "source_date_epoch": self.source_date_epoch, "seconds": self.seconds,
            "ok": self.ok,
            "written": self.count("written"), "skipped": self.count("skipped"), "done": self.count("done"),
            "failed_frames": self.failed_frames(),
            "merge": None if self.merge is None else self.merge.state,
            "retried": [t.key for t in self.retried],
            "tasks": [{"key": t.key, "first": t.first, "last": t.last, "state": t.state, "worker": t.worker,
                       "merge": t.merge,
                       "seconds": t.seconds, "written": t.written, "skipped": t.skipped, "done": t.done,
                       "error": t.error, "failed_attempts": t.failed_attempts, "lost_workers": t.lost_workers}
                      for t in self.tasks],
        }


def frame_ranges_text(frames):
    return ", ".join(frame_text(a, b) for a, b in chunks(frames, len(frames) or 1)) or "no frames"


def built_perfuse():
    """The `perfuse` binary that came with this package, or None: <repo>/build/bin/perfuse in a source tree
    (this file is <repo>/core/python/perfuse/farm/engine.py), <prefix>/bin/perfuse when installed
    (<prefix>/lib[/<arch>]/python3/dist-packages/perfuse/farm/engine.py)."""
    here = Path(__file__).resolve().parent
    candidates = []
    if here.parents[1].name == "python" and here.parents[2].name == "core":
        candidates.append(here.parents[3] / "build" / "bin" / "perfuse")
    if here.parents[1].name in ("dist-packages", "site-packages"):
        candidates += [here.parents[4] / "bin" / "perfuse", here.parents[5] / "bin" / "perfuse"]
    return next((str(c) for c in candidates if c.is_file() and os.access(c, os.X_OK)), None)


def default_perfuse():
    """--perfuse's default: $PERFUSE_CLI, else `perfuse` on each worker's PATH when this machine has one
    there, else the binary built or installed with this package (the same path on every worker)."""
    if os.environ.get("PERFUSE_CLI"):
        return os.environ["PERFUSE_CLI"]
    if shutil.which("perfuse"):
        return "perfuse"
    return built_perfuse() or "perfuse"


def task_spec(key, steps, perfuse, cwd, env, timeout, global_options):
    return {"key": key, "perfuse": perfuse, "global_options": list(global_options), "cwd": cwd, "env": env,
            "timeout": timeout, "steps": [step.as_dict() for step in steps]}


def error_text(error):
    """One failure as the TD reads it: the verb's exit code and stderr, or what Dask said."""
    if isinstance(error, subprocess.CalledProcessError):
        where = f" on {error.worker}" if getattr(error, "worker", None) else ""
        stderr = (error.stderr or "").strip()
        return f"perfuse exited {error.returncode}{where}: {stderr}" if stderr else \
            f"perfuse exited {error.returncode}{where}"
    if isinstance(error, subprocess.TimeoutExpired):
        return f"timed out after {error.timeout} s"
    return f"{type(error).__name__}: {error}"


def _prepare(batch, perfuse):
    kind = kinds_module.kind(batch.kind)
    if kind.validate:
        try:
            kind.validate(batch.params)
        except ValueError as error:
            raise FarmError(str(error)) from None
    if not batch.frames:
        raise FarmError("no frames to run")
    first_steps = kind.steps(batch.params, batch.frames[0], batch.frames[0])
    if "--overwrite" in batch.params.get("extra", []) and any("--skip-existing" in s.argv for s in first_steps):
        raise FarmError(f"{kind.name}: --overwrite contradicts the --skip-existing every task passes (a retry must "
                        f"not rewrite a finished frame); delete the outputs to compute them again")
    local = shutil.which(perfuse)
    if local and kind.verb and not kinds_module.verb_available(local, kind.verb):
        raise FarmError(f"{local} has no `perfuse {' '.join(kind.verb)}` verb (batch kind {kind.name}, "
                        f"from {kind.origin}): build a perfuse that has it")
    return kind


def _connect(scheduler, workers, wait_workers, connect_timeout):
    """A Client on `scheduler`, or on a LocalCluster of `workers` threads in this process."""
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except OSError as error:
            raise FarmError(f"--scheduler {scheduler}: cannot connect ({error})") from None
        try:
            client.wait_for_workers(wait_workers, timeout=connect_timeout)
        except Exception:  # distributed raises its own TimeoutError type across versions
            client.close()
            raise FarmError(f"--scheduler {scheduler}: fewer than {wait_workers} worker(s) after "
                            f"{connect_timeout} s") from None
        return client, None
    # Tasks are `perfuse` subprocesses: threads are enough, and workers talk in-process. The scheduler's
    # HTTP routes (always started) listen on loopback only, on a free port; no dashboard.
    cluster = LocalCluster(n_workers=1, threads_per_worker=workers or os.cpu_count() or 1, processes=False,
                           dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False})
    return Client(cluster), cluster


def run_batch(batch: Batch, scheduler: Optional[str] = None, workers: Optional[int] = None,
              perfuse: Optional[str] = None, retries: int = 2, timeout: Optional[float] = None,
              cwd: Optional[str] = None, threads: Optional[int] = None, split_failed: bool = True,
              wait_workers: int = 1, connect_timeout: float = 60,
              on_task: Optional[Callable[[TaskReport, int, int], None]] = None) -> BatchReport:
    """Runs `batch` and returns its report (it never raises for a failing task: see report.failed).

    scheduler: a Dask scheduler address (tcp://host:8786); None starts a LocalCluster of `workers`
    threads. perfuse: the binary every worker runs (default $PERFUSE_CLI, else `perfuse` on the worker's
    PATH). retries: Dask retries per task after an error. timeout: seconds per verb invocation. cwd: the
    tasks' working folder (default this process's; it must exist on every worker: shared storage).
    threads: `perfuse --threads` for each verb. on_task(report, finished, total): after each task.
    """
    import cloudpickle
    from distributed import as_completed

    perfuse = perfuse or default_perfuse()
    if os.sep in perfuse:
        perfuse = os.path.abspath(perfuse)
    kind = _prepare(batch, perfuse)
    cwd = os.path.abspath(cwd or os.getcwd())
    epoch = os.environ.get("SOURCE_DATE_EPOCH") or str(int(time.time()))
    env = {"SOURCE_DATE_EPOCH": epoch}
    global_options = ["-q"] + (["--threads", str(threads)] if threads is not None else [])
    # Workers need no Perfuse package: the task function travels by value.
    cloudpickle.register_pickle_by_value(task_module)

    client, cluster = _connect(scheduler, workers, wait_workers, connect_timeout)
    try:
        info = client.scheduler_info()["workers"]
        report = BatchReport(batch.kind, list(batch.frames), scheduler or "local cluster", sorted(info), epoch,
                             threads=sum(worker.get("nthreads", 1) for worker in info.values()))
        token = uuid.uuid4().hex[:8]
        start = time.perf_counter()
        pending = {}

        def submit(first, last, suffix="", steps=None, after=(), merge=False):
            key = f"perfuse-farm-{kind.name}-{token}-{first}-{last}{suffix}"
            steps = steps if steps is not None else kind.steps(batch.params, first, last)
            spec = task_spec(key, steps, perfuse, cwd, env, timeout, global_options)
            future = client.submit(task_module.run_task, spec, *after, key=key, retries=retries, pure=False)
            task = TaskReport(key, first, last, merge=merge)
            report.tasks.append(task)
            pending[future.key] = task
            return future

        futures = [submit(first, last) for first, last in chunks(batch.frames, batch.chunk)]
        if kind.merge is not None:
            # The task graph: the merge takes every chunk's future, so it runs after all of them succeed.
            futures.append(submit(batch.frames[0], batch.frames[-1], "-merge",
                                  kind.merge(batch.params, batch.frames), futures, merge=True))
        queue = as_completed(futures)
        del futures
        finished = 0
        merge_error = None
        for future in queue:
            task = pending.pop(future.key)
            if task.merge and future.status != "finished":
                # A failed chunk errs its dependants too: whether the merge ran is decided after the loop.
                merge_error = future.exception()
            elif future.status == "finished":
                result = future.result()
                task.state, task.worker, task.seconds = "done", result["worker"], result["seconds"]
                task.written, task.skipped, task.done = result["written"], result["skipped"], result["done"]
            else:
                error = future.exception()
                task.error = error_text(error)
                task.worker = getattr(error, "worker", "") or ""
                # A verb that failed or ran out of time may do so for one frame only: rerun frame by frame.
                # A missing binary or folder, or a task that killed its workers, would fail every frame.
                frame_error = isinstance(error, (subprocess.CalledProcessError, subprocess.TimeoutExpired))
                if split_failed and kind.splits and frame_error and task.last > task.first:
                    task.state = "split"
                    for frame in range(task.first, task.last + 1):
                        queue.add(submit(frame, frame, "-alone"))
                else:
                    task.state = "failed"
            # Hold no result: a worker lost later must not make Dask recompute a finished task.
            future.release()
            del future
            finished += 1
            if on_task and not task.merge:
                on_task(task, finished, len(report.tasks))
        merge = report.merge
        if merge is not None:
            _settle_merge(merge, merge_error, [t for t in report.tasks if not t.merge and t.state == "failed"])
            if on_task:
                on_task(merge, finished, len(report.tasks))
        report.seconds = time.perf_counter() - start
        _attach_history(client, report)
        return report
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _settle_merge(merge, error, failed_chunks):
    """The merge task's state once every chunk is settled: not run when a chunk failed (Dask erred it with
    that chunk's exception without running it), failed when it ran and its verb failed."""
    if error is None:
        return
    if failed_chunks:
        merge.state = "not run"
        merge.error = (f"{', '.join(t.frames for t in failed_chunks)} failed, so nothing was merged "
                       f"(no manifest written); fix and rerun: finished chunks are skipped")
    else:
        merge.state = "failed"
        merge.error = error_text(error)
        merge.worker = getattr(error, "worker", "") or ""


def _attach_history(client, report):
    """Retries from the scheduler's event log: workers removed while they held a task ("remove-worker" on
    topic "all", with its processing tasks) and failed attempts the tasks logged ("perfuse-farm")."""
    by_key = {task.key: task for task in report.tasks}
    for _, event in client.get_events("all"):
        if isinstance(event, dict) and event.get("action") == "remove-worker":
            for key in event.get("processing-tasks", ()):
                if key in by_key:
                    by_key[key].lost_workers.append(event.get("worker", "?"))
    for _, event in client.get_events("perfuse-farm"):
        if isinstance(event, dict) and event.get("key") in by_key:
            by_key[event["key"]].failed_attempts.append({"worker": event.get("worker", "?"),
                                                         "error": event.get("error", "")})
