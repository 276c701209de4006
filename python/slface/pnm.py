"""Binary PPM (P6) and PGM (P5) files as numpy arrays, with no image library: enough for tests
and examples on a machine with numpy alone. A file may hold several images one after another
(as netpbm allows); a `# key=value` comment in a header is kept as that image's metadata."""

import numpy as np

__all__ = ["read_pnm", "read_pnm_stream", "write_pnm"]


def _header(stream, path):
    """(magic, width, height, maxval, comments) of the next image in `stream`, or None at the end."""
    fields, comments, token = [], {}, b""
    while len(fields) < 4:
        ch = stream.read(1)
        if not ch:
            if not fields and not token:
                return None
            raise ValueError("%s: truncated PPM/PGM header" % path)
        if ch == b"#" and not token:
            line = stream.readline().decode("utf-8", "replace").strip()
            key, sep, value = line.partition("=")
            if sep:
                comments[key.strip()] = value.strip()
            continue
        if ch.isspace():
            if token:
                fields.append(token)
                token = b""
            continue
        token += ch
        if len(token) > 20:
            raise ValueError("%s: not a PPM/PGM header" % path)
    # The single whitespace after maxval was consumed by the loop above.
    magic = fields[0]
    if magic not in (b"P5", b"P6"):
        raise ValueError("%s: not a binary PPM (P6) or PGM (P5) (starts with %r)" % (path, magic[:2]))
    try:
        width, height, maxval = int(fields[1]), int(fields[2]), int(fields[3])
    except ValueError:
        raise ValueError("%s: bad PPM/PGM header %r" % (path, b" ".join(fields))) from None
    if maxval != 255 or width <= 0 or height <= 0:
        raise ValueError("%s: only 8-bit PPM/PGM with a positive size is read (got %dx%d, maxval %d)"
                         % (path, width, height, maxval))
    return magic, width, height, comments


def _image(stream, path):
    header = _header(stream, path)
    if header is None:
        return None
    magic, width, height, comments = header
    channels = 3 if magic == b"P6" else 1
    size = width * height * channels
    raw = stream.read(size)
    if len(raw) != size:
        raise ValueError("%s: truncated pixel data (%d of %d bytes)" % (path, len(raw), size))
    image = np.frombuffer(raw, np.uint8).reshape((height, width, 3) if channels == 3 else (height, width))
    return image, comments


def read_pnm(path):
    """The first image of a binary PPM (P6, -> height x width x 3 RGB) or PGM (P5, -> height x
    width) file with maxval 255, as a read-only uint8 array. ValueError for anything else."""
    with open(path, "rb") as f:
        got = _image(f, path)
    if got is None:
        raise ValueError("%s: empty file" % path)
    return got[0]


def read_pnm_stream(stream, name="<stream>"):
    """Yields (image, comments) for each image of a binary stream of PPM/PGM images (a file or
    a pipe opened in binary mode); comments is {key: value} of the header's `# key=value` lines."""
    while True:
        got = _image(stream, name)
        if got is None:
            return
        yield got


def write_pnm(path, image):
    """Writes a uint8 height x width (PGM) or height x width x 3 (RGB, PPM) array."""
    image = np.ascontiguousarray(image)
    if image.dtype != np.uint8 or not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ValueError("write_pnm takes uint8 height x width or height x width x 3, not %s %s"
                         % (image.dtype, image.shape))
    with open(path, "wb") as f:
        f.write(b"%s\n%d %d\n255\n" % (b"P5" if image.ndim == 2 else b"P6", image.shape[1], image.shape[0]))
        f.write(image.tobytes())
