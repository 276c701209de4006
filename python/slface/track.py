"""A whole video's results (slface_track) as numpy arrays."""

import ctypes
from dataclasses import dataclass

import numpy as np

from . import _cdefs as d
from ._handle import Handle
from ._lib import check, lib, path_arg

ELEMENTS = ("eyebrow", "eye", "mouth_v", "mouth_h")  # slface_element order
ANGLES = ("yaw", "pitch", "roll")
# slface_region order: the columns of Track.visibility ("left" and "right" as seen in the image)
REGIONS = ("mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face")
# slface_face_source order: FACE_SOURCES[track.face_source[i]] names how frame i's face was found
FACE_SOURCES = ("none", "detected", "tracked", "held", "profile")


@dataclass(frozen=True)
class Segment:
    """A labelled time span of a track (an annotation of one of its tiers): [start_ms, end_ms)."""
    start_ms: float
    end_ms: float
    value: str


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
    measured: covered, see Track.visibility; or no model); confidence: float64 N x 4 in [0, 1] (0 when unknown); elements: the
    column names ("eyebrow", "eye", "mouth_v", "mouth_h"); labels: per element, the tuple of its
    state names (() when the track has no states for it), so labels[e][codes[i, e]] is a name."""

    def __init__(self, codes, confidence, labels):
        codes.flags.writeable = False
        confidence.flags.writeable = False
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


def feature_names():
    """The names of the facial features (columns of Track.features), in order ("B0", ..., "Mi";
    see slface::FeatureIndex in <slface/features/features.hpp>)."""
    names = []
    for i in range(lib.slface_feature_count()):
        names.append(lib.slface_feature_name(i).decode("ascii"))
    return tuple(names)


def occlusion_vocabulary():
    """The values the Occlusion tier can take (its ELAN controlled vocabulary), in order:
    "face", then what is covered of mouth, eyes and brows joined with " + " ("mouth",
    "left eye", "eyes + brows", ...)."""
    values = []
    while True:
        value = lib.slface_occlusion_vocabulary(len(values))
        if value is None:
            return tuple(values)
        values.append(value.decode("utf-8"))


def _readonly(arrays):
    for a in arrays.values():
        a.flags.writeable = False
    return arrays


def _read_frames(handle, start, n):
    frame = d.Frame()
    index = np.zeros(n, np.int64)
    time_ms = np.zeros(n, np.float64)
    has_face = np.zeros(n, bool)
    boxes = np.full((n, 4), np.nan, np.float32)
    pose = np.full((n, 3), np.nan, np.float64)
    smoothed = np.full((n, 3), np.nan, np.float64)
    for i in range(n):
        check(lib.slface_track_frame(handle, start + i, ctypes.byref(frame)))
        index[i], time_ms[i], has_face[i] = frame.index, frame.time_ms, bool(frame.has_face)
        if frame.has_face:
            b = frame.box
            boxes[i] = (b.x, b.y, b.width, b.height)
        pose[i] = (frame.yaw, frame.pitch, frame.roll)
        smoothed[i] = (frame.smoothed_yaw, frame.smoothed_pitch, frame.smoothed_roll)
    return _readonly(dict(index=index, time_ms=time_ms, has_face=has_face, boxes=boxes, pose=pose,
                          smoothed=smoothed))


def _read_points(handle, start, n):
    shape = np.full((n, d.SHAPE_POINT_COUNT, 2), np.nan, np.float32)
    extended = np.full((n, d.EXTENDED_POINT_COUNT, 2), np.nan, np.float32)
    sources = np.zeros((n, d.EXTENDED_POINT_COUNT), np.int32)
    s, e = np.zeros((d.SHAPE_POINT_COUNT, 2), np.float32), np.zeros((d.EXTENDED_POINT_COUNT, 2), np.float32)
    has = ctypes.c_int()
    for i in range(n):
        check(lib.slface_track_points(handle, start + i, s.ctypes.data, e.ctypes.data, sources[i].ctypes.data,
                                      ctypes.byref(has)))
        if has.value:
            shape[i], extended[i] = s, e
    return _readonly(dict(shape=shape, extended=extended, sources=sources))


def _read_features(handle, start, n):
    columns = lib.slface_feature_count()
    features = np.full((n, columns), np.nan, np.float64)
    count = ctypes.c_size_t()
    for i in range(n):
        check(lib.slface_track_features(handle, start + i, features[i].ctypes.data, columns, ctypes.byref(count)))
    return _readonly(dict(features=features))


def _read_confidence(handle, start, n):
    face_source = np.zeros(n, np.int32)
    pose_confidence = np.zeros(n, np.float64)
    visibility = np.full((n, d.REGION_COUNT), np.nan, np.float32)
    source, conf, has = ctypes.c_int(), ctypes.c_double(), ctypes.c_int()
    for i in range(n):
        check(lib.slface_track_face_source(handle, start + i, ctypes.byref(source)))
        check(lib.slface_track_pose_confidence(handle, start + i, ctypes.byref(conf)))
        check(lib.slface_track_visibility(handle, start + i, visibility[i].ctypes.data, ctypes.byref(has)))
        face_source[i], pose_confidence[i] = source.value, conf.value
    return _readonly(dict(face_source=face_source, pose_confidence=pose_confidence, visibility=visibility))


_GROUPS = {"frames": _read_frames, "points": _read_points, "features": _read_features,
           "confidence": _read_confidence}
_GROUP_OF = {"index": "frames", "time_ms": "frames", "has_face": "frames", "boxes": "frames", "pose": "frames",
             "smoothed": "frames", "shape": "points", "extended": "points", "sources": "points",
             "features": "features", "face_source": "confidence", "pose_confidence": "confidence",
             "visibility": "confidence"}
# The group each version of the C ABI added, by its first function: a snapshot of an older
# library leaves the group out (its attributes then do not exist).
_GROUP_NEEDS = {"confidence": "slface_track_visibility"}


def _groups():
    return [g for name, g in _GROUPS.items() if name not in _GROUP_NEEDS or lib.has(_GROUP_NEEDS[name])]


class Frames:
    """A snapshot of per-frame arrays (what Stream.final() returns): the array attributes of
    Track (index, time_ms, has_face, boxes, pose, smoothed, shape, extended, sources,
    features, and with a libslface_c of 0.3 or later face_source, pose_confidence,
    visibility) of the track's frames from `start` on, read at once."""

    def __init__(self, handle, start=0):
        n = max(lib.slface_track_frame_count(handle) - start, 0)
        for group in _groups():
            self.__dict__.update(group(handle, start, n))
        self.feature_names = feature_names()

    def __len__(self):
        return len(self.index)


def _array(name):
    def get(self):
        group = _GROUP_OF[name]
        if group not in self._cache:
            self._cache[group] = _GROUPS[group](self._live(), 0, len(self))
        return self._cache[group][name]
    return property(get)


def state_labels(name_fn, handle):
    """Per element, the tuple of state names name_fn(handle, element, state) gives until NULL."""
    labels = []
    for e in range(d.ELEMENT_COUNT):
        names = []
        while True:
            name = name_fn(handle, e, len(names))
            if name is None:
                break
            names.append(name.decode("utf-8"))
        labels.append(tuple(names))
    return tuple(labels)


class Track(Handle):
    """A whole video's results, immutable, as made by Analyzer.analyze_video or Stream.finish.
    Use as a context manager or call close(); arrays read from it stay valid after close().

    Arrays (read-only; read on first use, then cached), N = len(track):
      index     int64 N: frame numbers in decoding order
      time_ms   float64 N: presentation times
      has_face  bool N
      boxes     float32 N x 4: (x, y, width, height), NaN where there is no face
      pose      float64 N x 3: (yaw, pitch, roll) unfiltered, degrees, NaN without a face
      smoothed  float64 N x 3: the low-pass filtered pose (equal to pose with smoothing off)
      shape     float32 N x 68 x 2: dlib's points, NaN without a face
      extended  float32 N x 22 x 2: the paper's points (the analyzer's landmark method)
      sources   int32 N x 22: who placed each of the 22 (SOURCE_DLIB 0, SOURCE_LEM 1)
      features  float64 N x F: the facial features before the baseline (names: feature_names),
                NaN where unmeasured
      states    States: per-frame state codes, names and confidences
      face_source      int32 N: how the face was found, an index into FACE_SOURCES ("none",
                       "detected", "tracked", "held" through an occlusion, "profile")
      pose_confidence  float64 N in [0, 1]: how far the pose can be trusted (below
                       POSE_TRUSTED, 0.5, it is flagged); 0 without a pose
      visibility       float32 N x 6: per region (REGIONS: mouth, left_eye, right_eye,
                       left_brow, right_brow, face) the probability that it is visible,
                       covered below COVERED_BELOW (0.5), where a covered element's state is
                       unknown; NaN where the frame has no visibility (no face, no landmarks)
    and occlusions: the Occlusion tier as a list of Segment (start_ms, end_ms, value).
    The last four need a libslface_c of 0.3 or later (else NotImplementedError).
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

    index = _array("index")
    time_ms = _array("time_ms")
    has_face = _array("has_face")
    boxes = _array("boxes")
    pose = _array("pose")
    smoothed = _array("smoothed")
    shape = _array("shape")
    extended = _array("extended")
    sources = _array("sources")
    features = _array("features")
    face_source = _array("face_source")
    pose_confidence = _array("pose_confidence")
    visibility = _array("visibility")

    @property
    def occlusions(self):
        """The Occlusion tier: a list of Segment, in time order, as write_eaf writes it."""
        if "occlusions" not in self._cache:
            handle, out = self._live(), d.Segment()
            segments = []
            for k in range(lib.slface_track_occlusion_count(handle)):
                check(lib.slface_track_occlusion(handle, k, ctypes.byref(out)))
                segments.append(Segment(out.start_ms, out.end_ms, out.value.decode("utf-8")))
            self._cache["occlusions"] = tuple(segments)
        return list(self._cache["occlusions"])

    @property
    def feature_names(self):
        return feature_names()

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
        return States(codes, confidence, state_labels(lib.slface_track_state_name, self._handle))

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

    def write_eaf(self, path, overwrite=False, time_series=True, merge_into=None, replace_ours=False):
        """Writes the track as ELAN tiers, as `slface annotate VIDEO -o path` does: HeadYaw,
        HeadPitch, HeadRoll, HeadMovement, the facial-state tiers (when the track has states),
        Blink and (libslface_c 0.3 or later) Occlusion, linked to the video: the track's own analysis, made with its Analyzer's
        options (thresholds, event and blink options are Analyzer options).

        overwrite: replace existing outputs (else ExistsError); time_series: also write
        <name>_timeseries.csv and <name>_tsconf.xml beside the .eaf, linked from it; merge_into:
        an existing .eaf to add the tiers to (a copy of it written to `path`; the same path
        merges in place, keeping <file>.bak); replace_ours: with merge_into, replace tiers an
        earlier libslface run wrote and nobody edited since. Every check comes first and the
        files are written atomically: on failure nothing is left behind and existing files are
        unchanged. With a libslface_c older than 0.2: the .eaf alone, no merge."""
        if not lib.has("slface_track_write_eaf2"):
            if merge_into is not None or replace_ours:
                raise NotImplementedError("%s is older than 0.2: write_eaf cannot merge" % lib.path)
            opts = d.EafOptions()
            check(lib.slface_eaf_options_init(ctypes.byref(opts), d.EAF_OPTIONS_VERSION))
            write = lib.slface_track_write_eaf
        else:
            opts = d.EafOptions2()
            check(lib.slface_eaf_options2_init(ctypes.byref(opts), d.EAF_OPTIONS2_VERSION))
            opts.time_series = 1 if time_series else 0
            opts.merge_into = None if merge_into is None else path_arg(merge_into, "merge_into")
            opts.replace_ours = 1 if replace_ours else 0
            write = lib.slface_track_write_eaf2
        opts.overwrite = 1 if overwrite else 0
        check(write(self._live(), path_arg(path), ctypes.byref(opts)))
