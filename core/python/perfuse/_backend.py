"""The one backend switch: the native library (libperfuse.so, through ctypes) or the numpy backend
(perfuse._numpy: pure Python and numpy, for a host where no native build fits the OS or CPU).

$PERFUSE_BACKEND chooses:
- unset or "auto": native when the library loads (perfuse._library's search), else numpy, recording why.
  A $PERFUSE_LIBRARY that is set but does not load stays an error (PerfuseLibraryNotFound), as
  perfuse._library promises: a wrong explicit path never falls back silently.
- "native": native, or PerfuseLibraryNotFound.
- "numpy": numpy, without trying the library.

perfuse.backend() reports the choice: "native (PATH)" or "numpy (WHY)".
"""

import os

from . import _library

ENVIRONMENT_VARIABLE = "PERFUSE_BACKEND"
CHOICES = ("auto", "native", "numpy")


def _one_line(failure):
    attempts = getattr(failure, "attempts", None)
    if attempts:
        return f"{' / '.join(_library.library_files())} did not load (" + "; ".join(f"{place}: {why}" for place, why in attempts) + ")"
    return " ".join(str(failure).split())


def _select():
    """(the _native module or None, why the numpy backend is used or None)."""
    value = os.environ.get(ENVIRONMENT_VARIABLE, "")
    choice = value.strip().lower() or "auto"
    if choice not in CHOICES:
        raise ImportError(f"${ENVIRONMENT_VARIABLE}={value!r}: expected one of {', '.join(CHOICES)} (unset: auto)")
    if choice == "numpy":
        return None, f"${ENVIRONMENT_VARIABLE}=numpy"
    try:
        from . import _native
    except ImportError as failure:  # PerfuseLibraryNotFound, or a library without perfuse.h's symbols
        if choice == "native" or os.environ.get(_library.ENVIRONMENT_VARIABLE):
            raise
        return None, _one_line(failure)
    return _native, None


native, _numpy_reason = _select()
NAME = "native" if native is not None else "numpy"


def describe():
    """"native (PATH)" or "numpy (WHY)"."""
    if native is not None:
        return f"native ({native.lib._name})"
    return f"numpy ({_numpy_reason})"


def why_not_native():
    """For NativeLibraryRequired messages: why this operation ran on the numpy backend."""
    if native is None:
        return f"the numpy backend is in use: {_numpy_reason}"
    return "this object is the numpy backend's (perfuse._numpy), used beside the loaded native library"
