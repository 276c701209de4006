"""The owned handles of the C ABI."""

import ctypes

from ._lib import lib


class Handle:
    """An owned C handle, freed by close(), by leaving a `with` block, or when collected.
    Using it after close() raises ValueError naming it."""

    _destroy_name = None  # the C function that frees the handle
    _what = "handle"

    def __init__(self, handle=None):
        self._handle = handle if handle is not None else ctypes.c_void_p()

    def close(self):
        """Frees the C object now (again: no effect)."""
        handle = getattr(self, "_handle", None)
        if handle:
            getattr(lib, self._destroy_name)(handle)
            self._handle = ctypes.c_void_p()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: the library may already be gone
            pass

    def _live(self):
        if not self._handle:
            raise ValueError("the %s is closed" % self._what)
        return self._handle

    @property
    def closed(self):
        return not self._handle
