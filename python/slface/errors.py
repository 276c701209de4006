"""The exceptions of libslface calls: one class per slface_status, under slface.Error.

Every failed C call raises the class of its status, carrying `code` (the slface_status value),
`name` ("SLFACE_E_IO") and `message` (slface_last_error()). InvalidArgumentError is also a
ValueError, NoMemoryError a MemoryError, so generic handlers catch them.

Arguments the binding itself checks before calling the library (a numpy array of the wrong
dtype or shape, a wrong type) raise plain TypeError / ValueError naming the argument.
"""

__all__ = [
    "Error", "InvalidArgumentError", "IoError", "DecodeError", "ModelError", "ExistsError",
    "CancelledError", "VersionError", "NoMemoryError", "InternalError", "LibraryNotFoundError",
]


class Error(Exception):
    """A failed libslface call: `code` is the C status (slface.E_IO, ...), `name` its C name,
    `message` the library's description (slface_last_error())."""

    code = None

    def __init__(self, code, name, message):
        self.code = code
        self.name = name
        self.message = message
        super().__init__("%s (%s)" % (message, name))


class InvalidArgumentError(Error, ValueError):
    """SLFACE_E_INVALID_ARGUMENT: a bad size, an unknown name or value, a closed handle."""
    code = -1


class IoError(Error):
    """SLFACE_E_IO: a file is missing, unreadable or cannot be written."""
    code = -2


class DecodeError(Error):
    """SLFACE_E_DECODE: a file exists but is not a decodable image or video."""
    code = -3


class ModelError(Error):
    """SLFACE_E_MODEL: a model file is missing or malformed."""
    code = -4


class ExistsError(Error):
    """SLFACE_E_EXISTS: an output file exists and overwriting was not allowed."""
    code = -5


class CancelledError(Error):
    """SLFACE_E_CANCELLED: the progress callback asked to stop."""
    code = -6


class VersionError(Error):
    """SLFACE_E_VERSION: an options struct's version is not one the library knows."""
    code = -7


class NoMemoryError(Error, MemoryError):
    """SLFACE_E_NOMEM: out of memory."""
    code = -8


class InternalError(Error):
    """SLFACE_E_INTERNAL: a bug or an unexpected failure inside the library."""
    code = -99


class LibraryNotFoundError(ImportError):
    """libslface_c could not be loaded (raised when `import slface` runs)."""


_BY_CODE = {cls.code: cls for cls in (InvalidArgumentError, IoError, DecodeError, ModelError, ExistsError,
                                      CancelledError, VersionError, NoMemoryError, InternalError)}


def error_for(code, name, message):
    """The exception of status `code` (slface.Error itself for a code this package does not know)."""
    cls = _BY_CODE.get(code)
    if cls is None:
        return Error(code, name, message)
    return cls(code, name, message)
