"""Finding and loading libslface_c, and the C functions with their argument types.

The library is looked for, in this order:
  1. $SLFACE_C_LIBRARY: the path of a libslface_c.so (a build tree's build/lib/libslface_c.so,
     or an installed one). When set it must exist; nothing else is tried.
  2. The dynamic loader, by the library's soname (libslface_c.so.0): LD_LIBRARY_PATH, the
     ld.so cache and /usr/lib (an install to /usr/local needs `ldconfig` once, as root).
  3. ctypes.util.find_library("slface_c").
The first that loads is used; `slface.library_path()` tells which.
"""

import ctypes
import ctypes.util
import os
import sys

from . import _cdefs as d
from .errors import LibraryNotFoundError, error_for

SONAME_MAJOR = 0


def _candidates():
    path = os.environ.get("SLFACE_C_LIBRARY")
    if path:
        if not os.path.exists(path):
            raise LibraryNotFoundError("SLFACE_C_LIBRARY=%s does not exist" % path)
        return [path]
    if sys.platform == "darwin":
        names = ["libslface_c.%d.dylib" % SONAME_MAJOR, "libslface_c.dylib"]
    elif sys.platform == "win32":
        names = ["slface_c.dll"]
    else:
        names = ["libslface_c.so.%d" % SONAME_MAJOR, "libslface_c.so"]
    found = ctypes.util.find_library("slface_c")
    return names + ([found] if found else [])


def _open():
    tried = []
    for candidate in _candidates():
        try:
            return ctypes.CDLL(candidate), candidate
        except OSError as e:
            tried.append(str(e))
    raise LibraryNotFoundError(
        "libslface_c not found (%s): set SLFACE_C_LIBRARY to its path (e.g. build/lib/libslface_c.so), "
        "or install libslface and run ldconfig" % "; ".join(tried))


class _Library:
    """The loaded libslface_c: its functions with argument types set, looked up on first use so
    that a library older than this package still serves what it has."""

    def __init__(self):
        self.dll, self.path = _open()

    def __getattr__(self, name):
        sig = d.SIGNATURES.get(name)
        if sig is None:
            raise AttributeError(name)
        try:
            fn = getattr(self.dll, name)
        except AttributeError:
            raise NotImplementedError("%s has no %s(): that libslface_c is older than this Python package"
                                      % (self.path, name)) from None
        fn.restype, fn.argtypes = sig
        setattr(self, name, fn)
        return fn

    def has(self, name):
        """Whether the loaded library exports `name`."""
        return hasattr(self.dll, name)


lib = _Library()


def last_error():
    """This thread's last error message (slface_last_error())."""
    return lib.slface_last_error().decode("utf-8", "replace")


def status_name(code):
    """The C name of a status code ("SLFACE_E_IO", ...)."""
    return lib.slface_status_name(code).decode("ascii")


def check(status):
    """Raises the slface.Error subclass of a failed C call's status, with slface_last_error()."""
    if status != d.OK:
        raise error_for(status, status_name(status), last_error())
    return status


def path_arg(path, what="path"):
    """A path (str, bytes or os.PathLike) as the bytes the C ABI takes."""
    if isinstance(path, bytes):
        return path
    try:
        return os.fsencode(os.fspath(path))
    except TypeError:
        raise TypeError("%s must be a str, bytes or os.PathLike, not %s" % (what, type(path).__name__)) from None


def text_arg(value, what):
    """A str option as UTF-8 bytes (None stays None: the library's default)."""
    if value is None:
        return None
    if not isinstance(value, str):
        raise TypeError("%s must be a str, not %s" % (what, type(value).__name__))
    return value.encode("utf-8")
