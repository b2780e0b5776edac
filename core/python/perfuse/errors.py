"""Perfuse's errors: one exception class per PerfuseError code, each also the matching builtin.

Every failure the library reports raises a PerfuseError subclass carrying `.code` (an ErrorCode) and
`.message` (perfuse_last_error_message: one line naming the file, channel or parameter). Each subclass
also derives from the builtin an ordinary Python caller would catch:

    ErrorCode           class                   also a
    INVALID_ARGUMENT    InvalidArgumentError    ValueError
    FILE_NOT_FOUND      MissingFileError        FileNotFoundError (so OSError)
    FILE_READ           FileReadError           OSError
    FILE_WRITE          FileWriteError          OSError
    CHANNEL_NOT_FOUND   ChannelNotFoundError    LookupError
    COLOR_SPACE         ColorSpaceError         ValueError
    OUT_OF_MEMORY       OutOfMemoryError        MemoryError
    INTERNAL            InternalError           (PerfuseError only)

File errors set `.filename` to the path involved when the binding knows it.

One more class has no C code: NativeLibraryRequired (also a NotImplementedError), raised by the numpy
backend (perfuse.backend()) for what only the native library does — saving maps, colour transforms,
image formats and EXR layouts its reader does not decode. Its message names the operation or file and
why the native library did not load; its .code is INTERNAL.
"""

import enum


class ErrorCode(enum.IntEnum):
    """Mirrors PerfuseError in perfuse.h."""

    OK = 0
    INVALID_ARGUMENT = 1
    FILE_NOT_FOUND = 2
    FILE_READ = 3
    FILE_WRITE = 4
    CHANNEL_NOT_FOUND = 5
    COLOR_SPACE = 6
    OUT_OF_MEMORY = 7
    INTERNAL = 8


class PerfuseError(Exception):
    """A failure reported by the Perfuse library; `.code` is an ErrorCode, `.message` its text."""

    code = ErrorCode.INTERNAL

    def __init__(self, message, code=None):
        super().__init__(message)  # one argument: OSError bases must not read it as (errno, strerror)
        self.message = message
        if code is not None:
            self.code = ErrorCode(code)

    def __str__(self):
        return self.message


class InvalidArgumentError(PerfuseError, ValueError):
    code = ErrorCode.INVALID_ARGUMENT


class MissingFileError(PerfuseError, FileNotFoundError):
    code = ErrorCode.FILE_NOT_FOUND


class FileReadError(PerfuseError, OSError):
    code = ErrorCode.FILE_READ


class FileWriteError(PerfuseError, OSError):
    code = ErrorCode.FILE_WRITE


class ChannelNotFoundError(PerfuseError, LookupError):
    code = ErrorCode.CHANNEL_NOT_FOUND


class ColorSpaceError(PerfuseError, ValueError):
    code = ErrorCode.COLOR_SPACE


class OutOfMemoryError(PerfuseError, MemoryError):
    code = ErrorCode.OUT_OF_MEMORY


class InternalError(PerfuseError):
    code = ErrorCode.INTERNAL


class NativeLibraryRequired(PerfuseError, NotImplementedError):
    """An operation only libperfuse.so does, asked of the numpy backend."""

    code = ErrorCode.INTERNAL


_CLASSES = {
    cls.code: cls
    for cls in (
        InvalidArgumentError,
        MissingFileError,
        FileReadError,
        FileWriteError,
        ChannelNotFoundError,
        ColorSpaceError,
        OutOfMemoryError,
        InternalError,
    )
}


def error_for(code, message, filename=None):
    """The exception for a PerfuseError `code` (an unknown code gives InternalError keeping the number)."""
    cls = _CLASSES.get(code)
    if cls is None:
        return InternalError(f"{message} (unexpected Perfuse error code {int(code)})")
    error = cls(message)
    if filename is not None and isinstance(error, OSError):
        error.filename = filename
    return error
