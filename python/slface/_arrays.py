"""numpy in: images of any strides as the (pointer, width, height, stride, format) the C ABI
takes, and point sets as contiguous float32; checked here, with messages naming the argument."""

import numpy as np

from . import _cdefs as d

FORMATS = {"gray": d.PIXEL_GRAY8, "grey": d.PIXEL_GRAY8, "rgb": d.PIXEL_RGB24, "bgr": d.PIXEL_BGR24,
           "rgba": d.PIXEL_RGBA32, "bgra": d.PIXEL_BGRA32}
FORMAT_NAMES = {d.PIXEL_GRAY8: "gray", d.PIXEL_RGB24: "rgb", d.PIXEL_BGR24: "bgr", d.PIXEL_RGBA32: "rgba",
                d.PIXEL_BGRA32: "bgra"}
CHANNELS = {d.PIXEL_GRAY8: 1, d.PIXEL_RGB24: 3, d.PIXEL_BGR24: 3, d.PIXEL_RGBA32: 4, d.PIXEL_BGRA32: 4}
DEFAULT_FORMAT = {1: d.PIXEL_GRAY8, 3: d.PIXEL_RGB24, 4: d.PIXEL_RGBA32}


class Pixels:
    """An image as the C ABI takes it. `array` keeps the memory `pointer` points into alive."""

    __slots__ = ("array", "pointer", "width", "height", "stride", "format")

    def __init__(self, array, width, height, stride, fmt):
        self.array = array
        self.pointer = array.ctypes.data
        self.width, self.height, self.stride, self.format = width, height, stride, fmt


def pixel_format(format, channels, what="image"):
    """The slface_pixel_format of `format` (a name or a PIXEL_* value; None = by the channels)."""
    if format is None:
        return DEFAULT_FORMAT[channels]
    if isinstance(format, str):
        fmt = FORMATS.get(format.lower())
        if fmt is None:
            raise ValueError("unknown pixel format %r: use 'gray', 'rgb', 'bgr', 'rgba' or 'bgra'" % format)
    elif isinstance(format, (int, np.integer)) and not isinstance(format, bool) and int(format) in CHANNELS:
        fmt = int(format)
    else:
        raise ValueError("unknown pixel format %r: use 'gray', 'rgb', 'bgr', 'rgba' or 'bgra' "
                         "(or slface.PIXEL_*)" % (format,))
    if CHANNELS[fmt] != channels:
        raise ValueError("pixel format %r has %d channel%s; the %s has %d" % (
            FORMAT_NAMES[fmt], CHANNELS[fmt], "s" if CHANNELS[fmt] > 1 else "", what, channels))
    return fmt


def image_pixels(image, format=None, what="image"):
    """`image` (a numpy uint8 array, height x width grey or height x width x 1/3/4 channels, any
    strides) as Pixels. Rows may be any positive distance apart (a crop is passed without a
    copy); other layouts (negative strides, a channel or column step) are copied to contiguous."""
    if not isinstance(image, np.ndarray):
        raise TypeError("%s must be a numpy.ndarray of uint8 (height x width [x channels]), not %s"
                        % (what, type(image).__name__))
    if image.dtype != np.uint8:
        raise TypeError("%s has dtype %s; libslface takes uint8 pixels (0..255)" % (what, image.dtype))
    if image.ndim == 2:
        channels = 1
    elif image.ndim == 3 and image.shape[2] in (1, 3, 4):
        channels = image.shape[2]
    elif image.ndim == 3:
        raise ValueError("%s has %d channels (shape %s); libslface takes 1 (grey), 3 (RGB/BGR) or "
                         "4 (RGBA/BGRA)" % (what, image.shape[2], image.shape))
    else:
        raise ValueError("%s has %d dimension%s (shape %s); libslface takes height x width (grey) or "
                         "height x width x channels" % (what, image.ndim, "" if image.ndim == 1 else "s",
                                                        image.shape))
    fmt = pixel_format(format, channels, what)
    height, width = image.shape[0], image.shape[1]
    if height == 0 or width == 0:
        raise ValueError("%s has no pixels (shape %s)" % (what, image.shape))
    row = width * channels
    dense_row = image.strides[1] == channels and (channels == 1 or image.strides[2] == 1)
    if height == 1 and dense_row:
        return Pixels(image, width, height, row, fmt)
    if not (dense_row and image.strides[0] >= row):
        image = np.ascontiguousarray(image)
    return Pixels(image, width, height, image.strides[0], fmt)


def points(value, count, what):
    """`value` as a contiguous float32 count x 2 array (x, y in pixels)."""
    try:
        array = np.asarray(value, dtype=np.float32)
    except (TypeError, ValueError):
        raise TypeError("%s must be a %d x 2 array of numbers (x, y), not %s" % (what, count, type(value).__name__)) \
            from None
    if array.shape != (count, 2):
        raise ValueError("%s must have shape (%d, 2) (x, y per point), not %s" % (what, count, array.shape))
    if not np.all(np.isfinite(array)):
        raise ValueError("%s has a NaN or infinite coordinate" % what)
    return np.ascontiguousarray(array)


def box(value, what="box"):
    """`value` (x, y, width, height) as four floats."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError("%s must be (x, y, width, height), not %s" % (what, type(value).__name__)) from None
    if array.shape != (4,):
        raise ValueError("%s must be (x, y, width, height): 4 numbers, not shape %s" % (what, array.shape))
    if not np.all(np.isfinite(array)):
        raise ValueError("%s has a NaN or infinite value" % what)
    return tuple(float(v) for v in array)
