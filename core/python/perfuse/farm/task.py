"""What a Dask worker runs for one farm task: the `perfuse` invocations of one frame chunk.

The farm sends `run_task` to the workers by value (cloudpickle), so a worker needs Dask and the
`perfuse` binary, not the Perfuse Python package or its library. Keep this module to the standard
library; `distributed` is imported inside the functions, where a worker has it.

A task is a plain dict (see `perfuse.farm.engine.task_spec`):
    {"key", "perfuse", "global_options", "cwd", "env", "timeout", "steps": [Step.as_dict(), ...]}
It returns {"key", "worker", "host", "seconds", "written", "skipped", "done"} (frame lists: `written` and
`skipped` where the outputs' names are known, `done` otherwise), or raises:
  subprocess.CalledProcessError   the verb exited non-zero (attributes `frames`, `worker`, `stderr`)
  subprocess.TimeoutExpired       the verb ran past the task timeout
  FileNotFoundError               no `perfuse` binary or no working folder on this worker
Builtin exception types on purpose: they unpickle on the client without this module on the worker.
A kind's merge task gets its chunk tasks' results as further arguments (`after`): Dask runs it only when
they all succeeded, which is all it needs of them.
Outputs are written by the verbs themselves, atomically (write beside, then rename), so a task that is
killed, retried or run twice never leaves a half-written or different file.
"""

import json
import os
import shutil
import socket
import subprocess
import time

STDERR_TAIL = 4000  # characters of a failing verb's stderr kept in the report


def _worker():
    """The Dask worker running this task (address), or None outside a worker."""
    try:
        from distributed import get_worker
        return get_worker()
    except (ImportError, ValueError):
        return None


def _log_failure(worker, event):
    """Records a failed attempt on the scheduler (topic "perfuse-farm"), so the client can say which tasks
    were retried after an error, and where: Dask's retries are otherwise invisible to the client."""
    if worker is None:
        return
    try:
        worker.log_event("perfuse-farm", event)
    except Exception:  # reporting must never turn a verb's failure into a different one
        pass


def _all_exist(paths, cwd):
    return all(os.path.isfile(os.path.join(cwd, path)) for path in paths)


def _clean_record(path, cwd):
    """Whether a from-take chunk record lists no raw frame that failed (an unreadable one: not clean)."""
    try:
        with open(os.path.join(cwd, path), encoding="utf-8") as record:
            frames = json.load(record)["frames"]
        return all(not frame.get("failed") for frame in frames)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False


def _finished(paths, cwd, clean_records):
    return _all_exist(paths, cwd) and (not clean_records or all(_clean_record(p, cwd) for p in paths))


def run_task(spec, *after):
    """Runs the task's steps in order; see the module docstring for the spec, the result and the errors."""
    start = time.perf_counter()
    worker = _worker()
    address = worker.address if worker is not None else f"local:{os.getpid()}"
    host = socket.gethostname()
    cwd = spec["cwd"]
    if not os.path.isdir(cwd):
        raise FileNotFoundError(f"worker {address} on {host}: working folder {cwd} does not exist (the batch's "
                                f"folders must be on storage every worker mounts at the same path)")
    perfuse = spec["perfuse"]
    if shutil.which(perfuse, path=os.environ.get("PATH")) is None and not os.access(perfuse, os.X_OK):
        raise FileNotFoundError(f"worker {address} on {host}: no perfuse binary {perfuse!r} (install it on "
                                f"every worker, or give --perfuse a path that exists on every worker)")
    env = dict(os.environ)
    env.update(spec.get("env", {}))
    written, skipped, done = [], [], []
    for step in spec["steps"]:
        frames, outputs = step["frames"], step.get("outputs")
        clean_records = step.get("clean_records", False)
        existing = [frame for frame, paths in zip(frames, outputs or []) if _finished(paths, cwd, clean_records)]
        if step.get("farm_skips") and outputs is not None and len(existing) == len(frames):
            skipped += frames
            continue
        argv = [perfuse, *spec.get("global_options", []), *step["argv"]]
        try:
            result = subprocess.run(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, capture_output=True,
                                    text=True, timeout=spec.get("timeout"))
        except subprocess.TimeoutExpired as error:
            _log_failure(worker, {"key": spec["key"], "frames": frames, "worker": address,
                                  "error": f"timed out after {error.timeout} s"})
            error.frames, error.worker = frames, address
            raise
        if result.returncode != 0:
            stderr = result.stderr[-STDERR_TAIL:]
            _log_failure(worker, {"key": spec["key"], "frames": frames, "worker": address,
                                  "returncode": result.returncode, "error": stderr.strip()})
            error = subprocess.CalledProcessError(result.returncode, argv, output=result.stdout[-STDERR_TAIL:],
                                                  stderr=stderr)
            error.frames, error.worker = frames, address
            raise error
        if outputs is None:
            done += frames
            continue
        missing = [path for paths in outputs for path in paths if not os.path.isfile(os.path.join(cwd, path))]
        if missing:  # the verb said it succeeded: a missing output is its bug, reported as a failure
            error = subprocess.CalledProcessError(
                0, argv, output=result.stdout,
                stderr=f"exited 0 but did not write {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}")
            error.frames, error.worker = frames, address
            raise error
        skipped += existing
        written += [frame for frame in frames if frame not in existing]
    return {"key": spec["key"], "worker": address, "host": host, "seconds": time.perf_counter() - start,
            "written": written, "skipped": skipped, "done": done}
