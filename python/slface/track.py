"""A whole video's results (slface_track) as numpy arrays."""

import ctypes
from dataclasses import dataclass

import numpy as np

from . import _cdefs as d
from ._handle import Handle
from ._lib import check, lib, path_arg

ELEMENTS = ("eyebrow", "eye", "mouth_v", "mouth_h")  # slface_element order
ANGLES = ("yaw", "pitch", "roll")


@dataclass(frozen=True)
class VideoInfo:
    """The video a track came from: frame size, the container's nominal frame rate, the end
    time of the last frame."""
    width: int
    height: int
    fps: float
    duration_ms: float


@dataclass(frozen=True)
class DecodeInfo:
    """How much of its video a track covers: the frames decoded, the container's frame count (0
    when unknown), and whether decoding stopped well before it (a truncated or damaged file)."""
    frames_decoded: int
    container_frames: int
    ended_early: bool


class States:
    """The facial states of every frame of a track (median-filtered, as the state models say).

    codes: int32 N x 4, each element's state index in its label set, -1 = unknown (no face, not
    measured, or no model); confidence: float64 N x 4 in [0, 1] (0 when unknown); elements: the
    column names ("eyebrow", "eye", "mouth_v", "mouth_h"); labels: per element, the tuple of its
    state names (() when the track has no states for it), so labels[e][codes[i, e]] is a name."""

    def __init__(self, codes, confidence, labels):
        self.codes = codes
        self.confidence = confidence
        self.labels = labels
        self.elements = ELEMENTS

    def __len__(self):
        return len(self.codes)

    def names(self, element):
        """The state names of one element (a name of `elements` or its column) for every frame,
        as an array of str, "unknown" where the code is -1."""
        e = ELEMENTS.index(element) if isinstance(element, str) else int(element)
        table = np.array(list(self.labels[e]) + ["unknown"], dtype=object)
        return table[self.codes[:, e]]  # -1 picks the last entry, "unknown"

    def frame(self, i):
        """{element: (state name or None when unknown, confidence)} of frame i."""
        out = {}
        for e, element in enumerate(ELEMENTS):
            code = int(self.codes[i, e])
            out[element] = (self.labels[e][code] if code >= 0 else None, float(self.confidence[i, e]))
        return out


class Track(Handle):
    """A whole video's results, immutable, as made by Analyzer.analyze_video or Stream.finish.
    Use as a context manager or call close(); arrays read from it stay valid after close().

    Arrays (read on first use, then cached), N = len(track):
      index     int64 N: frame numbers in decoding order
      time_ms   float64 N: presentation times
      has_face  bool N
      boxes     float32 N x 4: (x, y, width, height), NaN where there is no face
      pose      float64 N x 3: (yaw, pitch, roll) unfiltered, degrees, NaN without a face
      smoothed  float64 N x 3: the low-pass filtered pose (equal to pose with smoothing off)
      states    States: per-frame state codes, names and confidences
    """

    _destroy_name = "slface_track_destroy"
    _what = "track"

    def __init__(self, handle):
        super().__init__(handle)
        self._cache = {}

    def __len__(self):
        return lib.slface_track_frame_count(self._live())

    @property
    def faces_found(self):
        """The number of frames in which the face was found."""
        return lib.slface_track_faces_found(self._live())

    def _frames(self):
        if "frames" not in self._cache:
            n = len(self)
            frame = d.Frame()
            index = np.zeros(n, np.int64)
            time_ms = np.zeros(n, np.float64)
            has_face = np.zeros(n, bool)
            boxes = np.full((n, 4), np.nan, np.float32)
            pose = np.full((n, 3), np.nan, np.float64)
            smoothed = np.full((n, 3), np.nan, np.float64)
            for i in range(n):
                check(lib.slface_track_frame(self._handle, i, ctypes.byref(frame)))
                index[i], time_ms[i], has_face[i] = frame.index, frame.time_ms, bool(frame.has_face)
                if frame.has_face:
                    b = frame.box
                    boxes[i] = (b.x, b.y, b.width, b.height)
                pose[i] = (frame.yaw, frame.pitch, frame.roll)
                smoothed[i] = (frame.smoothed_yaw, frame.smoothed_pitch, frame.smoothed_roll)
            for a in (index, time_ms, has_face, boxes, pose, smoothed):
                a.flags.writeable = False
            self._cache["frames"] = dict(index=index, time_ms=time_ms, has_face=has_face, boxes=boxes,
                                         pose=pose, smoothed=smoothed)
        return self._cache["frames"]

    index = property(lambda self: self._frames()["index"])
    time_ms = property(lambda self: self._frames()["time_ms"])
    has_face = property(lambda self: self._frames()["has_face"])
    boxes = property(lambda self: self._frames()["boxes"])
    pose = property(lambda self: self._frames()["pose"])
    smoothed = property(lambda self: self._frames()["smoothed"])

    @property
    def states(self):
        if "states" not in self._cache:
            self._cache["states"] = self._read_states()
        return self._cache["states"]

    def _read_states(self):
        n = len(self)
        codes = np.full((n, d.ELEMENT_COUNT), -1, np.int32)
        confidence = np.zeros((n, d.ELEMENT_COUNT), np.float64)
        state, conf = ctypes.c_int(), ctypes.c_double()
        for i in range(n):
            for e in range(d.ELEMENT_COUNT):
                check(lib.slface_track_state(self._handle, i, e, ctypes.byref(state), ctypes.byref(conf)))
                codes[i, e], confidence[i, e] = state.value, conf.value
        labels = []
        for e in range(d.ELEMENT_COUNT):
            names = []
            while True:
                name = lib.slface_track_state_name(self._handle, e, len(names))
                if name is None:
                    break
                names.append(name.decode("utf-8"))
            labels.append(tuple(names))
        codes.flags.writeable = False
        confidence.flags.writeable = False
        return States(codes, confidence, tuple(labels))

    @property
    def video(self):
        """VideoInfo of the video the track came from."""
        w, h, fps, dur = ctypes.c_int(), ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
        check(lib.slface_track_video_info(self._live(), ctypes.byref(w), ctypes.byref(h), ctypes.byref(fps),
                                          ctypes.byref(dur)))
        return VideoInfo(w.value, h.value, fps.value, dur.value)

    @property
    def decode(self):
        """DecodeInfo: how much of its video the track covers."""
        decoded, in_container, early = ctypes.c_int64(), ctypes.c_int64(), ctypes.c_int()
        check(lib.slface_track_decode_info(self._live(), ctypes.byref(decoded), ctypes.byref(in_container),
                                           ctypes.byref(early)))
        return DecodeInfo(decoded.value, in_container.value, bool(early.value))

    def write_eaf(self, path, overwrite=False, yaw_threshold=None, pitch_threshold=None,
                  roll_threshold=None, min_duration_ms=None):
        """Writes the track as an ELAN .eaf linked to its video: HeadYaw, HeadPitch, HeadRoll,
        HeadMovement, the facial-state tiers (when the track has states) and Blink. Atomic; an
        existing file is refused (ExistsError) unless overwrite. None = the library's default
        for that option (thresholds in degrees, min_duration_ms in milliseconds)."""
        opts = d.EafOptions()
        check(lib.slface_eaf_options_init(ctypes.byref(opts), d.EAF_OPTIONS_VERSION))
        opts.overwrite = 1 if overwrite else 0
        for field, value in (("yaw_threshold_deg", yaw_threshold), ("pitch_threshold_deg", pitch_threshold),
                             ("roll_threshold_deg", roll_threshold), ("min_duration_ms", min_duration_ms)):
            if value is not None:
                setattr(opts, field, float(value))
        check(lib.slface_track_write_eaf(self._live(), path_arg(path), ctypes.byref(opts)))
