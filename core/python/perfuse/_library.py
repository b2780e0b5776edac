"""Finds and loads libperfuse.so, the C ABI (core/c_api/perfuse.h) the binding wraps.

Search order:
1. $PERFUSE_LIBRARY, a file path. When it is set it is the only place tried, so a wrong value is an
   error rather than a silent fallback to another build.
2. <repo>/build/lib/libperfuse.so, where `make build` puts it (this package is <repo>/core/python/perfuse).
3. <package>/lib/libperfuse.so, for a Blender add-on zip that bundles the library.
4. <libdir>/libperfuse.so for an installed package at <libdir>/python3/dist-packages/perfuse
   (core/CMakeLists.txt installs both under ${CMAKE_INSTALL_LIBDIR}).
5. ctypes.util.find_library("perfuse"): the dynamic loader's own search (ldconfig, LD_LIBRARY_PATH).
"""

import ctypes
import ctypes.util
import os
from pathlib import Path

LIBRARY_FILE = "libperfuse.so"
ENVIRONMENT_VARIABLE = "PERFUSE_LIBRARY"

_PACKAGE_DIR = Path(__file__).resolve().parent


class PerfuseLibraryNotFound(ImportError):
    """libperfuse.so could not be loaded; the message lists every place tried and why each failed."""

    def __init__(self, attempts):
        self.attempts = list(attempts)  # (place, reason) pairs, in search order
        lines = [f"cannot load {LIBRARY_FILE}, the Perfuse C library. Tried:"]
        lines += [f"  {place}: {reason}" for place, reason in self.attempts]
        lines.append(f"Build it (`make build`) or set {ENVIRONMENT_VARIABLE} to the path of {LIBRARY_FILE}.")
        super().__init__("\n".join(lines))


def candidate_paths():
    """The file paths tried after $PERFUSE_LIBRARY, in order (existing or not)."""
    candidates = []
    repo = _PACKAGE_DIR.parents[2]  # <repo>/core/python/perfuse
    if _PACKAGE_DIR.parent.name == "python" and _PACKAGE_DIR.parents[1].name == "core":
        candidates.append(repo / "build" / "lib" / LIBRARY_FILE)
    candidates.append(_PACKAGE_DIR / "lib" / LIBRARY_FILE)
    if _PACKAGE_DIR.parent.name in ("dist-packages", "site-packages"):
        candidates.append(_PACKAGE_DIR.parents[2] / LIBRARY_FILE)  # <libdir>/python3/dist-packages/perfuse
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
    """Loads libperfuse.so (see the module docstring for where it looks); raises PerfuseLibraryNotFound."""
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

    name = ctypes.util.find_library("perfuse")
    if name is None:
        attempts.append(('ctypes.util.find_library("perfuse")', "not found by the dynamic loader"))
    else:
        try:
            return ctypes.CDLL(name)
        except OSError as error:
            attempts.append((f'ctypes.util.find_library("perfuse") = {name}', f"not loadable: {error}"))
    raise PerfuseLibraryNotFound(attempts)
