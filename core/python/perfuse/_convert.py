"""Conversions at the ABI edge: Python text and paths to UTF-8 bytes, statuses to exceptions.

The argument conversions are pure Python, shared by both backends; only last_error and check talk to the
C library (imported when first needed, so the numpy backend can use the rest without it)."""

import operator
import os

from .errors import error_for

_C_INT_MIN, _C_INT_MAX = -(2**31), 2**31 - 1


def text_in(value, parameter):
    """`value` (str) as NUL-terminated UTF-8 bytes; TypeError naming `parameter` otherwise."""
    if not isinstance(value, str):
        raise TypeError(f"{parameter} must be a str, not {type(value).__name__}")
    if "\0" in value:
        raise ValueError(f"{parameter} must not contain NUL characters: {value!r}")
    return value.encode("utf-8")


def optional_text_in(value, parameter):
    """text_in, or None (C NULL) for None."""
    return None if value is None else text_in(value, parameter)


def path_in(path, parameter="path"):
    """A str, bytes or os.PathLike path as bytes (str encoded UTF-8; undecodable names round-trip)."""
    try:
        path = os.fspath(path)
    except TypeError:
        raise TypeError(f"{parameter} must be a str or os.PathLike, not {type(path).__name__}") from None
    encoded = path if isinstance(path, bytes) else path.encode("utf-8", "surrogateescape")
    if b"\0" in encoded:
        raise ValueError(f"{parameter} must not contain NUL characters: {path!r}")
    return encoded


def optional_path_in(path, parameter):
    """path_in, or None (C NULL) for None."""
    return None if path is None else path_in(path, parameter)


def int_in(value, parameter):
    """`value` as a C int; ctypes would silently truncate one out of range. The library checks meaning."""
    try:
        number = operator.index(value)
    except TypeError:
        raise TypeError(f"{parameter} must be an int, not {type(value).__name__}") from None
    if not _C_INT_MIN <= number <= _C_INT_MAX:
        raise ValueError(f"{parameter} must fit a C int, got {number}")
    return number


def text_out(value):
    """Library-owned UTF-8 bytes (or NULL → None) as str."""
    return None if value is None else value.decode("utf-8", "replace")


def last_error(status=None, filename=None):
    """The exception for this thread's last error (or `status` when given)."""
    from . import _native

    code = _native.lib.perfuse_last_error() if status is None else status
    message = text_out(_native.lib.perfuse_last_error_message()) or f"Perfuse error {int(code)}"
    return error_for(code, message, filename)


def check(status, filename=None):
    """Raises the PerfuseError for a failed status; returns None for PERFUSE_OK."""
    if status != 0:
        raise last_error(status, filename)
