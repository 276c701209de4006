"""The pipeline (slface_analyzer): faces in still images, and whole videos into Tracks."""

import ctypes
import weakref

import numpy as np

from . import _cdefs as d
from ._arrays import image_pixels
from ._handle import Handle
from ._lib import check, lib, path_arg, text_arg
from .track import Track


class Faces:
    """Every face of a still image, largest first, as arrays (N faces; copies that outlive the
    analyzer). boxes: float32 N x 4 (x, y, width, height); scores: float64 N (the detector's
    confidence); pose: float64 N x 3 (yaw, pitch, roll, degrees, unfiltered); shape: float32
    N x 68 x 2 (dlib's points); base: N x 8 x 2; extended: N x 22 x 2 (the paper's points), in
    the orders of <slface/slface.h>."""

    def __init__(self, faces, count):
        self.boxes = np.zeros((count, 4), np.float32)
        self.scores = np.zeros(count, np.float64)
        self.pose = np.zeros((count, 3), np.float64)
        self.shape = np.zeros((count, d.SHAPE_POINT_COUNT, 2), np.float32)
        self.base = np.zeros((count, d.BASE_POINT_COUNT, 2), np.float32)
        self.extended = np.zeros((count, d.EXTENDED_POINT_COUNT, 2), np.float32)
        for i in range(count):
            f = faces[i]
            self.boxes[i] = (f.box.x, f.box.y, f.box.width, f.box.height)
            self.scores[i] = f.score
            self.pose[i] = (f.yaw, f.pitch, f.roll)
            for name in ("shape", "base", "extended"):
                getattr(self, name)[i] = _points(getattr(f, name))

    def __len__(self):
        return len(self.boxes)

    def __repr__(self):
        return "Faces(%d: %s)" % (len(self), ", ".join(
            "box=(%.0f, %.0f, %.0f, %.0f) yaw=%.1f pitch=%.1f roll=%.1f" % (tuple(b) + tuple(p))
            for b, p in zip(self.boxes, self.pose)))


def _points(c_array):
    """A ctypes array of slface_point as a float32 n x 2 numpy array (a copy)."""
    raw = ctypes.string_at(ctypes.addressof(c_array), ctypes.sizeof(c_array))
    return np.frombuffer(raw, np.float32).reshape(-1, 2)


def _progress_callback(progress, raised):
    """A C progress callback calling progress(done, total); True or an exception cancels."""
    if progress is None:
        return d.PROGRESS_FN()

    def trampoline(done, total, _user):
        try:
            return 1 if progress(done, total) else 0
        except BaseException as e:  # noqa: B036 -- re-raised after the C call returns
            raised.append(e)
            return 1

    return d.PROGRESS_FN(trampoline)


_PATH_OPTIONS = ("shape_predictor_path", "models_dir", "state_models", "spill_dir")


def _options(values):
    """The newest analyzer options struct the loaded library has (slface_analyzer_options3 since
    0.3, options2 since 0.2, else v1), filled from keyword options named as its fields, and the
    create function taking it."""
    if lib.has("slface_analyzer_create3"):
        opts, create = d.AnalyzerOptions3(), lib.slface_analyzer_create3
        check(lib.slface_analyzer_options3_init(ctypes.byref(opts), d.ANALYZER_OPTIONS3_VERSION))
    elif lib.has("slface_analyzer_create2"):
        opts, create = d.AnalyzerOptions2(), lib.slface_analyzer_create2
        check(lib.slface_analyzer_options2_init(ctypes.byref(opts), d.ANALYZER_OPTIONS2_VERSION))
    else:
        opts, create = d.AnalyzerOptions(), lib.slface_analyzer_create
        check(lib.slface_analyzer_options_init(ctypes.byref(opts), d.ANALYZER_OPTIONS_VERSION))
    types = dict(d.AnalyzerOptions3._fields_)
    known = dict(opts._fields_)
    for name, value in values.items():
        if name == "version" or name not in types:
            raise TypeError("Analyzer() got an unknown option %r" % name)
        if name not in known:
            since = "0.2" if name in dict(d.AnalyzerOptions2._fields_) else "0.3"
            raise NotImplementedError("%s is older than %s: no analyzer option %s" % (lib.path, since, name))
        if value is None:
            continue  # the library's default
        if types[name] is ctypes.c_char_p:
            value = path_arg(value, name) if name in _PATH_OPTIONS else text_arg(value, name)
        elif types[name] in (ctypes.c_int, ctypes.c_int64):
            value = int(value)
        else:
            value = float(value)
        setattr(opts, name, value)
    return opts, create


class Analyzer(Handle):
    """The pipeline (face tracker, landmarks, head pose, smoothing, states, and the whole-video
    analysis: direction runs, head movements, blinks) with its models loaded: about a second and
    100 MB, so make one and reuse it. Not thread-safe: one per thread. Use as a context manager
    or call close() (which also closes its streams).

    Options, keyword only, named as the fields of slface_analyzer_options3 in <slface/slface.h>
    (None or left out = the library's default, that of `slface annotate`):
      shape_predictor_path, models_dir; pose_method ("pnp", "svr"); smoothing (bool),
      smoothing_cutoff (cycles per frame, 0 < c < 0.5); verify_interval, redetect_interval
      (frames, 0 = never); landmark_method ("ensemble", "lem", "dlib"); state_models (a states
      file, "none" = no states), median_window (odd >= 1);
      the HeadYaw/HeadPitch/HeadRoll runs: yaw_threshold_deg, pitch_threshold_deg,
      roll_threshold_deg, hysteresis_deg, min_duration_ms;
      HeadMovement: nod_swing_deg, shake_swing_deg, min_swings, tilt_threshold_deg,
      turn_threshold_deg, min_hold_ms; Blink: min_blink_ms, max_blink_ms;
      (0.3, slface_analyzer_options3) detect_occlusion (bool; False: every part of the face
      counts as seen, as `slface annotate --assume-visible`), threads (0 = automatic, 1 =
      serial), max_frames (0 = all), spill_after_frames (-1 = default, 0 = all in memory),
      spill_dir.
    With a libslface_c older than 0.2 only the first seven exist, older than 0.3 not the last
    five (NotImplementedError for the others). A bad value is the library's InvalidArgumentError; an unknown name TypeError."""

    _destroy_name = "slface_analyzer_destroy"
    _what = "analyzer"

    def __init__(self, **options):
        super().__init__()
        self._streams = weakref.WeakSet()
        opts, create = _options(options)
        handle = ctypes.c_void_p()
        check(create(ctypes.byref(handle), ctypes.byref(opts)))
        self._handle = handle

    def close(self):
        for stream in list(getattr(self, "_streams", ())):
            stream.close()
        super().close()

    def stream(self, media_path=None, fps=0.0, container_frames=0):
        """A Stream: this analyzer's pipeline fed frame by frame (see slface.Stream). media_path:
        the video the frames come from, for the EAF's media link (None = none); fps: its
        nominal frame rate (0 = unknown); container_frames: its frame count when known (0 =
        unknown; a stream ending well short of it is flagged, as Track.decode tells). One
        stream at a time per analyzer."""
        from .stream import Stream
        stream = Stream(self, media_path, fps, container_frames)
        self._streams.add(stream)
        return stream

    def analyze_image(self, image, format=None):
        """Every face in `image`, largest first, as Faces.

        image: a numpy uint8 array, height x width (grey) or height x width x 3 / 4, any strides
        (crops pass without a copy); format: "gray", "rgb", "bgr" (OpenCV's order), "rgba",
        "bgra" or slface.PIXEL_*; None = gray, rgb or rgba by the channel count."""
        px = image_pixels(image, format)
        faces = ctypes.POINTER(d.Face)()
        count = ctypes.c_size_t()
        check(lib.slface_analyze_image(self._live(), px.pointer, px.width, px.height, px.stride, px.format,
                                       ctypes.byref(faces), ctypes.byref(count)))
        return Faces(faces, count.value)

    def analyze_video(self, path, progress=None):
        """Decodes the video at `path`, runs the pipeline on every frame, and returns its Track.

        progress(frames_done, frames_total) is called every few frames (frames_total 0 when
        unknown); returning True cancels (CancelledError); an exception raised in it cancels and
        is re-raised."""
        raised = []
        callback = _progress_callback(progress, raised)
        handle = ctypes.c_void_p()
        status = lib.slface_analyze_video(self._live(), path_arg(path), callback, None, ctypes.byref(handle))
        if raised:
            if handle:
                lib.slface_track_destroy(handle)
            raise raised[0]
        check(status)
        return Track(handle)
