"""Perfuse: dynamic facial blood flow for digital faces — the Python binding of libperfuse.so.

Importing the package loads the C library (see perfuse._library for where it looks; it raises
PerfuseLibraryNotFound, an ImportError, when there is none). Every failure the library reports raises
a PerfuseError subclass (see perfuse.errors) that is also the matching builtin, e.g. a missing file
raises perfuse.MissingFileError, which is a FileNotFoundError.

    import perfuse
    with perfuse.load("albedo.exr") as albedo:
        albedo.transform("CIE XYZ D65")
        xyz = albedo.array          # zero-copy float32 view, (channels, height, width)
"""

import ctypes

from ._library import PerfuseLibraryNotFound
from . import _native
from ._convert import check, int_in, text_out
from .color import color_spaces
from .errors import (
    ChannelNotFoundError,
    ColorSpaceError,
    ErrorCode,
    FileReadError,
    FileWriteError,
    InternalError,
    InvalidArgumentError,
    MissingFileError,
    OutOfMemoryError,
    PerfuseError,
)
from .map import Map, PixelType, load, load_quantity
from .rig import Divergence, Rig

__all__ = [
    "ChannelNotFoundError", "ColorSpaceError", "Divergence", "ErrorCode", "FileReadError", "FileWriteError", "InternalError",
    "InvalidArgumentError", "Map", "MissingFileError", "OutOfMemoryError", "PerfuseError",
    "PerfuseLibraryNotFound", "PixelType", "Rig", "color_spaces", "load", "load_quantity", "set_error_callback",
    "set_threads", "version", "version_info",
]


def version():
    """The library's version string, e.g. "0.1.0"."""
    return text_out(_native.lib.perfuse_version_string())


def version_info():
    """The library's version as a (major, minor, patch) tuple of ints."""
    parts = [ctypes.c_int() for _ in range(3)]
    _native.lib.perfuse_version(*(ctypes.byref(part) for part in parts))
    return tuple(part.value for part in parts)


def set_threads(count):
    """Sets how many threads the library's image operations use; 0 means all cores."""
    check(_native.lib.perfuse_set_threads(int_in(count, "count")))


_error_callback = None  # the live ctypes trampoline: it must outlive its registration


def set_error_callback(callback):
    """Calls callback(code: ErrorCode, message: str) on every library error, on the failing thread,
    before the exception is raised; None removes it. Exceptions it raises are printed and ignored
    (they cannot cross the C ABI)."""
    global _error_callback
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
