"""How the numpy backend fails: one exception per problem, built here so that the error callback of
perfuse.set_error_callback sees each one before it is raised, as the C library's callback does."""

_callback = [None]  # callback(code: ErrorCode, message: str), or None


def set_callback(callback):
    _callback[0] = callback


def error(cls, message, filename=None):
    """The exception `cls(message)` (a PerfuseError subclass), with .filename for file errors; calls the
    error callback first. Use as `raise error(...)`."""
    exception = cls(message)
    if filename is not None and isinstance(exception, OSError):
        exception.filename = filename
    callback = _callback[0]
    if callback is not None:
        try:
            callback(exception.code, message)
        except Exception:  # as in the native binding: a callback's exception is printed and ignored
            import traceback

            traceback.print_exc()
    return exception


def native_required(what):
    """NativeLibraryRequired for `what` (an operation or a file), saying why the native library is not in
    use (perfuse.backend())."""
    from .. import _backend
    from ..errors import NativeLibraryRequired

    return error(NativeLibraryRequired, f"{what}: needs the native library (libperfuse.so); {_backend.why_not_native()}")
