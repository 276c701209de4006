"""A video analysed from frames the caller decodes (C ABI 0.2: slface_stream)."""

import ctypes
import math

from ._arrays import image_pixels
from ._handle import Handle
from ._lib import check, lib, path_arg
from .track import Frames, Track


class Stream(Handle):
    """The analyzer's pipeline fed frame by frame, exactly as Analyzer.analyze_video runs it:
    push(image, time_ms) each frame, read final() for the frames whose results are final so far,
    then finish() into the Track analyze_video makes of the same frames. Made by
    Analyzer.stream(); used by one thread at a time with its analyzer, which runs one stream at
    a time and must stay open while the stream is used."""

    _destroy_name = "slface_stream_destroy"
    _what = "stream"

    def __init__(self, analyzer, media_path=None, fps=0.0, container_frames=0):
        super().__init__()
        if not isinstance(fps, (int, float)) or isinstance(fps, bool) or not math.isfinite(fps) or fps < 0:
            raise ValueError("fps must be a finite number >= 0 (0 = unknown), not %r" % (fps,))
        if not isinstance(container_frames, int) or isinstance(container_frames, bool) or container_frames < 0:
            raise ValueError("container_frames must be an int >= 0 (0 = unknown), not %r" % (container_frames,))
        self._analyzer = analyzer  # kept alive: the stream uses it
        handle = ctypes.c_void_p()
        check(lib.slface_stream_create(analyzer._live(), None if media_path is None else path_arg(media_path),
                                       float(fps), container_frames, ctypes.byref(handle)))
        self._handle = handle
        self._pushed = 0

    @property
    def latency(self):
        """How many frames a pushed frame waits before its results are final (the smoothing looks
        ahead): frame i is final once frame i + latency is pushed, or at finish()."""
        return lib.slface_stream_latency(self._live())

    @property
    def frames_pushed(self):
        return self._pushed

    def push(self, image, time_ms, format=None):
        """Analyses the next frame: `image` a numpy uint8 array (any strides; format as in
        Analyzer.analyze_image, e.g. "bgr" for OpenCV's frames), shown at `time_ms` (ms from
        the start, greater than the previous frame's; for analyze_video's results, the
        decoder's presentation time, OpenCV's CAP_PROP_POS_MSEC)."""
        px = image_pixels(image, format, "frame")
        self._analyzer._live()
        check(lib.slface_stream_push(self._live(), px.pointer, px.width, px.height, px.stride, px.format,
                                     float(time_ms)))
        self._pushed += 1

    def final(self, start=0):
        """The frames final so far from frame `start` on (the ones not yet read, say), as Frames:
        arrays as Track has them (index, boxes, pose, smoothed, points, features; no states
        yet, since they need the whole video)."""
        if start < 0:
            raise ValueError("start must be >= 0, not %d" % start)
        handle = lib.slface_stream_track(self._live())
        return Frames(handle, start)

    def finish(self):
        """Ends the stream (it takes no more frames) and returns the whole video's Track, with
        states, head movements and blinks; the caller owns it."""
        handle = ctypes.c_void_p()
        check(lib.slface_stream_finish(self._live(), ctypes.byref(handle)))
        return Track(handle)
