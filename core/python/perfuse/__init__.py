"""Perfuse: dynamic facial blood flow for digital faces — the Python binding of libperfuse.so.

Importing the package picks a backend (perfuse._backend; perfuse.backend() says which and why):
- native: the C library through ctypes (see perfuse._library for where it looks);
- numpy: pure Python and numpy, where no native build fits the OS or CPU (or $PERFUSE_BACKEND=numpy).
  It reads rigs and OpenEXR maps, evaluates rigs (haemoglobin, every graph output, wheel weights) and
  per-vertex divergence, equal to the native results within float rounding (docs/python_fallback.md);
  what only the library does (saving maps, colour transforms, other image formats) raises
  NativeLibraryRequired naming it.
The public API is the same on both. Every failure raises a PerfuseError subclass (see perfuse.errors)
that is also the matching builtin, e.g. a missing file raises perfuse.MissingFileError, which is a
FileNotFoundError.

    import perfuse
    with perfuse.load("albedo.exr") as albedo:
        albedo.transform("CIE XYZ D65")
        xyz = albedo.array          # zero-copy float32 view, (channels, height, width)
"""

import ctypes

from . import _backend, _version
from ._convert import check, int_in, text_out
from ._library import PerfuseLibraryNotFound
from ._map_base import PixelType
from .errors import (
    ChannelNotFoundError,
    ColorSpaceError,
    ErrorCode,
    FileReadError,
    FileWriteError,
    InternalError,
    InvalidArgumentError,
    MissingFileError,
    NativeLibraryRequired,
    OutOfMemoryError,
    PerfuseError,
)

_native = _backend.native
if _native is not None:
    from .color import color_spaces
    from .map import Map, load, load_quantity
    from .rig import Divergence, Rig, geometric_haemoglobin
else:
    from ._numpy import Divergence, Map, Rig, color_spaces, geometric_haemoglobin, load, load_quantity
    from ._numpy import report as _numpy_report

__all__ = [
    "ChannelNotFoundError", "ColorSpaceError", "Divergence", "ErrorCode", "FileReadError", "FileWriteError", "InternalError",
    "InvalidArgumentError", "Map", "MissingFileError", "NativeLibraryRequired", "OutOfMemoryError", "PerfuseError",
    "PerfuseLibraryNotFound", "PixelType", "Rig", "backend", "color_spaces", "geometric_haemoglobin", "load",
    "load_quantity",
    "set_error_callback", "set_threads", "version", "version_info",
]


def backend():
    """Which implementation this process uses: "native (PATH of libperfuse.so)" or "numpy (WHY: what
    $PERFUSE_BACKEND asked, or why the library did not load)"."""
    return _backend.describe()


def version():
    """The library's version string, e.g. "0.1.0" (the package's own under the numpy backend)."""
    if _native is None:
        return _version.VERSION
    return text_out(_native.lib.perfuse_version_string())


def version_info():
    """The library's version as a (major, minor, patch) tuple of ints."""
    if _native is None:
        return _version.VERSION_INFO
    parts = [ctypes.c_int() for _ in range(3)]
    _native.lib.perfuse_version(*(ctypes.byref(part) for part in parts))
    return tuple(part.value for part in parts)


def set_threads(count):
    """Sets how many threads the library's image operations use; 0 means all cores. (The numpy backend
    runs on the calling thread; it checks `count` alone.)"""
    count = int_in(count, "count")
    if _native is None:
        if count < 0:
            raise _numpy_report.error(InvalidArgumentError,
                                      f"thread count must be 0 (all cores) or positive, got {count}")
        return
    check(_native.lib.perfuse_set_threads(count))


_error_callback = None  # the live ctypes trampoline: it must outlive its registration


def set_error_callback(callback):
    """Calls callback(code: ErrorCode, message: str) on every library error, on the failing thread,
    before the exception is raised; None removes it. Exceptions it raises are printed and ignored
    (they cannot cross the C ABI)."""
    global _error_callback
    if _native is None:
        _numpy_report.set_callback(callback)
        return
    if callback is None:
        trampoline = _native.ErrorCallback()  # NULL
    else:
        def forward(user_data, code, message):
            try:
                code = ErrorCode(code)
            except ValueError:
                pass
            callback(code, text_out(message))

        trampoline = _native.ErrorCallback(forward)
    _native.lib.perfuse_set_error_callback(trampoline, None)
    _error_callback = trampoline
