"""Finds and loads the Perfuse C library, the C ABI (core/c_api/perfuse.h) the binding wraps.

Two libraries export that ABI (docs/host_runtime.md): libperfuse.so, the whole core (OpenImageIO,
OpenColorIO, oneTBB), for pipeline scripts and the farm; and libperfuse_runtime.so, the host runtime,
which needs nothing but the C library, libm and the loader, for a host's process (Blender, Maya,
Houdini), which has its own OpenImageIO, OpenColorIO and oneTBB.

Which one: inside a host — `bpy`, `maya` or `hou` already imported, or $PERFUSE_HOST_RUNTIME=1 — only
the host runtime is looked for, so the full library (and the libraries it brings) never enters the host's
process; elsewhere libperfuse.so first, then the runtime ($PERFUSE_HOST_RUNTIME=0 forces this).

Search order, for each library file in that order:
1. $PERFUSE_LIBRARY, a file path. When it is set it is the only place tried, so a wrong value is an
   error rather than a silent fallback to another build.
2. <repo>/build/lib/FILE, where `make build` puts it (this package is <repo>/core/python/perfuse).
3. <package>/lib/FILE, for a Blender add-on zip that bundles the library.
4. <libdir>/FILE for an installed package at <libdir>/python3/dist-packages/perfuse
   (core/CMakeLists.txt installs both under ${CMAKE_INSTALL_LIBDIR}).
5. ctypes.util.find_library("perfuse" / "perfuse_runtime"): the dynamic loader's own search.
"""

import ctypes
import ctypes.util
import os
import sys
from pathlib import Path

LIBRARY_FILE = "libperfuse.so"
RUNTIME_FILE = "libperfuse_runtime.so"
ENVIRONMENT_VARIABLE = "PERFUSE_LIBRARY"
HOST_VARIABLE = "PERFUSE_HOST_RUNTIME"
HOST_MODULES = ("bpy", "maya", "hou")

_PACKAGE_DIR = Path(__file__).resolve().parent


class PerfuseLibraryNotFound(ImportError):
    """libperfuse.so could not be loaded; the message lists every place tried and why each failed."""

    def __init__(self, attempts):
        self.attempts = list(attempts)  # (place, reason) pairs, in search order
        lines = [f"cannot load {' or '.join(library_files())}, the Perfuse C library. Tried:"]
        lines += [f"  {place}: {reason}" for place, reason in self.attempts]
        lines.append(f"Build it (`make build`) or set {ENVIRONMENT_VARIABLE} to the path of {LIBRARY_FILE}.")
        super().__init__("\n".join(lines))


def in_host():
    """Whether this process is a host's (Blender, Maya, Houdini): then only the host runtime is loaded."""
    value = os.environ.get(HOST_VARIABLE, "").strip().lower()
    if value in ("1", "yes", "true", "on"):
        return True
    if value in ("0", "no", "false", "off"):
        return False
    return any(name in sys.modules for name in HOST_MODULES)


def library_files():
    """The library file names looked for, in order: the runtime only inside a host."""
    return (RUNTIME_FILE,) if in_host() else (LIBRARY_FILE, RUNTIME_FILE)


def candidate_paths():
    """The file paths tried after $PERFUSE_LIBRARY, in order (existing or not)."""
    candidates = []
    repo = _PACKAGE_DIR.parents[2]  # <repo>/core/python/perfuse
    for file in library_files():
        if _PACKAGE_DIR.parent.name == "python" and _PACKAGE_DIR.parents[1].name == "core":
            candidates.append(repo / "build" / "lib" / file)
        candidates.append(_PACKAGE_DIR / "lib" / file)
        if _PACKAGE_DIR.parent.name in ("dist-packages", "site-packages"):
            candidates.append(_PACKAGE_DIR.parents[2] / file)  # <libdir>/python3/dist-packages/perfuse
    return candidates


def _try_file(path, attempts):
    if not path.is_file():
        attempts.append((str(path), "no such file"))
        return None
    try:
        return ctypes.CDLL(str(path))
    except OSError as error:  # found, but the loader refused it (a missing dependency, wrong architecture)
        attempts.append((str(path), f"found but not loadable: {error}"))
        return None


def load_library():
    """Loads the C library (see the module docstring for which and where); raises PerfuseLibraryNotFound."""
    attempts = []
    explicit = os.environ.get(ENVIRONMENT_VARIABLE)
    if explicit:
        library = _try_file(Path(explicit), attempts)
        if library is None:
            attempts[-1] = (f"${ENVIRONMENT_VARIABLE}={explicit}", attempts[-1][1])
            raise PerfuseLibraryNotFound(attempts)
        return library
    attempts.append((f"${ENVIRONMENT_VARIABLE}", "not set"))

    for path in candidate_paths():
        library = _try_file(path, attempts)
        if library is not None:
            return library

    for file in library_files():
        short = file[len("lib"):-len(".so")]
        name = ctypes.util.find_library(short)
        if name is None:
            attempts.append((f'ctypes.util.find_library("{short}")', "not found by the dynamic loader"))
            continue
        try:
            return ctypes.CDLL(name)
        except OSError as error:
            attempts.append((f'ctypes.util.find_library("{short}") = {name}', f"not loadable: {error}"))
    raise PerfuseLibraryNotFound(attempts)
