"""What every CLI integration test shares: running the built `perfuse` and Debian's `oiiotool`.

Environment (set by ctest): PERFUSE_CLI (the built command), PERFUSE_OIIOTOOL (Debian's oiiotool).
"""
import os
import subprocess

CLI = os.environ.get("PERFUSE_CLI", "build/bin/perfuse")
OIIOTOOL = os.environ.get("PERFUSE_OIIOTOOL", "oiiotool")


def perfuse(*args, check_rc=None, timeout=None):
    """Runs `perfuse ARGS` (no stdin); with check_rc, asserts the exit code (showing stdout and stderr)."""
    result = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL,
                            timeout=timeout)
    if check_rc is not None:
        assert result.returncode == check_rc, (result.returncode, result.stdout, result.stderr)
    return result


def oiiotool(*args):
    """Runs `oiiotool ARGS`, which must succeed, and returns its stdout."""
    return subprocess.run([OIIOTOOL, *map(str, args)], check=True, capture_output=True, text=True).stdout
