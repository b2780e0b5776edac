"""The lifetime every library object of the binding shares: one reference to a C handle, released by
close(), by a `with` block, or when garbage-collected."""


class OwnedHandle:
    """Base of Map and Rig: holds `_handle` and the function that releases it."""

    _what = "perfuse object"  # for the closed-object message

    def _own(self, handle, release):
        self._handle = handle
        self._release = release  # kept: module globals may be gone at interpreter exit
        return self

    def close(self):
        """Releases this object's reference to its handle (views that hold their own keep it). Idempotent."""
        handle, self._handle = getattr(self, "_handle", None), None
        if handle is not None:
            self._release(handle)

    @property
    def closed(self):
        return getattr(self, "_handle", None) is None

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def _live(self):
        if self.closed:
            raise ValueError(f"operation on a closed {self._what}")
        return self._handle
