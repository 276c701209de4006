"""libslface from Python, through ctypes and the C ABI (<slface/slface.h>). Standard library only.

    import slface
    with slface.Analyzer() as analyzer:
        data, width, height, fmt = slface.load_pnm("face.ppm")
        for face in analyzer.analyze_image(data, width, height, fmt):
            print(face.box, face.yaw, face.pitch, face.roll)
        with analyzer.analyze_video("signer.mp4") as track:
            track.write_eaf("signer.eaf")

The shared library is found from $SLFACE_C_LIBRARY, else in a build directory of the source tree
this file belongs to (build*/lib/), else by ctypes.util.find_library("slface_c").

Every failure raises slface.Error, which carries the C status code (`code`, `name`) and the
library's message (slface_last_error()). The raw C functions, with their argument types set,
are on `slface.lib`.
"""

import ctypes
import ctypes.util
import glob
import math
import os
import sys

__all__ = [
    "Analyzer", "Error", "Face", "Frame", "Track", "lib", "load_pnm", "version", "version_number",
    "OK", "E_INVALID_ARGUMENT", "E_IO", "E_DECODE", "E_MODEL", "E_EXISTS", "E_CANCELLED",
    "E_VERSION", "E_NOMEM", "E_INTERNAL",
    "PIXEL_GRAY8", "PIXEL_RGB24", "PIXEL_BGR24", "PIXEL_RGBA32", "PIXEL_BGRA32",
]

# ---------------------------------------------------------------------------------------- codes

OK = 0
E_INVALID_ARGUMENT = -1
E_IO = -2
E_DECODE = -3
E_MODEL = -4
E_EXISTS = -5
E_CANCELLED = -6
E_VERSION = -7
E_NOMEM = -8
E_INTERNAL = -99

PIXEL_GRAY8 = 0
PIXEL_RGB24 = 1
PIXEL_BGR24 = 2
PIXEL_RGBA32 = 3
PIXEL_BGRA32 = 4

_CHANNELS = {PIXEL_GRAY8: 1, PIXEL_RGB24: 3, PIXEL_BGR24: 3, PIXEL_RGBA32: 4, PIXEL_BGRA32: 4}
_FORMAT_NAMES = {"gray": PIXEL_GRAY8, "grey": PIXEL_GRAY8, "gray8": PIXEL_GRAY8, "rgb": PIXEL_RGB24,
                 "rgb24": PIXEL_RGB24, "bgr": PIXEL_BGR24, "bgr24": PIXEL_BGR24, "rgba": PIXEL_RGBA32,
                 "rgba32": PIXEL_RGBA32, "bgra": PIXEL_BGRA32, "bgra32": PIXEL_BGRA32}

ANALYZER_OPTIONS_VERSION = 1
EAF_OPTIONS_VERSION = 1
SHAPE_POINT_COUNT = 68
BASE_POINT_COUNT = 8
EXTENDED_POINT_COUNT = 22


class Error(Exception):
    """A failed libslface call: `code` is the C status (slface.E_IO, ...), `name` its name
    ("SLFACE_E_IO"), `message` the library's description."""

    def __init__(self, code, message):
        self.code = code
        self.name = _status_name(code)
        self.message = message
        super().__init__("%s (%s, %d)" % (message, self.name, code))


# --------------------------------------------------------------------------------- the C structs

class _Point(ctypes.Structure):
    _fields_ = [("x", ctypes.c_float), ("y", ctypes.c_float)]


class _Box(ctypes.Structure):
    _fields_ = [("x", ctypes.c_float), ("y", ctypes.c_float),
                ("width", ctypes.c_float), ("height", ctypes.c_float)]


class _Face(ctypes.Structure):
    _fields_ = [("box", _Box), ("score", ctypes.c_double), ("yaw", ctypes.c_double), ("pitch", ctypes.c_double),
                ("roll", ctypes.c_double),
                ("shape", _Point * SHAPE_POINT_COUNT),
                ("base", _Point * BASE_POINT_COUNT),
                ("extended", _Point * EXTENDED_POINT_COUNT)]


class _Frame(ctypes.Structure):
    _fields_ = [("index", ctypes.c_int64), ("time_ms", ctypes.c_double), ("has_face", ctypes.c_int),
                ("box", _Box),
                ("yaw", ctypes.c_double), ("pitch", ctypes.c_double), ("roll", ctypes.c_double),
                ("smoothed_yaw", ctypes.c_double), ("smoothed_pitch", ctypes.c_double),
                ("smoothed_roll", ctypes.c_double)]


class AnalyzerOptions(ctypes.Structure):
    """slface_analyzer_options (for the raw functions on `lib`)."""
    _fields_ = [("version", ctypes.c_uint),
                ("shape_predictor_path", ctypes.c_char_p),
                ("models_dir", ctypes.c_char_p),
                ("pose_method", ctypes.c_char_p),
                ("smoothing", ctypes.c_int),
                ("verify_interval", ctypes.c_int),
                ("redetect_interval", ctypes.c_int)]


class EafOptions(ctypes.Structure):
    """slface_eaf_options (for the raw functions on `lib`)."""
    _fields_ = [("version", ctypes.c_uint),
                ("overwrite", ctypes.c_int),
                ("yaw_threshold_deg", ctypes.c_double),
                ("pitch_threshold_deg", ctypes.c_double),
                ("roll_threshold_deg", ctypes.c_double),
                ("min_duration_ms", ctypes.c_double)]


PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p)

# ------------------------------------------------------------------------------ the shared library


def _library_names():
    if sys.platform == "darwin":
        return ["libslface_c.dylib", "libslface_c.*.dylib"]
    if sys.platform == "win32":
        return ["slface_c.dll"]
    return ["libslface_c.so", "libslface_c.so.*"]


def _sanitized(build):
    try:
        with open(os.path.join(build, "CMakeCache.txt"), encoding="utf-8", errors="replace") as f:
            return any(line.strip() in ("SLFACE_SANITIZE:BOOL=ON", "SLFACE_SANITIZE:BOOL=TRUE") for line in f)
    except OSError:
        return False


def _find_library():
    path = os.environ.get("SLFACE_C_LIBRARY")
    if path:
        if not os.path.exists(path):
            raise OSError("SLFACE_C_LIBRARY=%s does not exist" % path)
        return path
    # examples/python/slface.py -> the source tree's build directories.
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    builds = sorted(os.path.basename(d) for d in glob.glob(os.path.join(root, "build*")) if os.path.isdir(d))
    for build in sorted(builds, key=lambda name: name != "build"):  # build/ first
        build = os.path.join(root, build)
        if _sanitized(build):
            continue  # an ASan build cannot be loaded into a plain interpreter
        for sub in ("lib", "bin", ""):
            for name in _library_names():
                found = sorted(glob.glob(os.path.join(build, sub, name)))
                if found:
                    return found[0]
    found = ctypes.util.find_library("slface_c")
    if found:
        return found
    raise OSError("libslface_c not found: set SLFACE_C_LIBRARY to its path, build the source tree, "
                  "or install it")


def _load():
    dll = ctypes.CDLL(_find_library())
    c = ctypes
    sigs = {
        "slface_version": (c.c_char_p, []),
        "slface_version_number": (c.c_uint, []),
        "slface_last_error": (c.c_char_p, []),
        "slface_clear_error": (None, []),
        "slface_status_name": (c.c_char_p, [c.c_int]),
        "slface_analyzer_options_init": (c.c_int, [c.POINTER(AnalyzerOptions), c.c_uint]),
        "slface_analyzer_create": (c.c_int, [c.POINTER(c.c_void_p), c.POINTER(AnalyzerOptions)]),
        "slface_analyzer_destroy": (None, [c.c_void_p]),
        "slface_analyze_image": (c.c_int, [c.c_void_p, c.c_void_p, c.c_int, c.c_int, c.c_size_t, c.c_int,
                                           c.POINTER(c.POINTER(_Face)), c.POINTER(c.c_size_t)]),
        "slface_analyze_video": (c.c_int, [c.c_void_p, c.c_char_p, PROGRESS_FN, c.c_void_p,
                                           c.POINTER(c.c_void_p)]),
        "slface_track_destroy": (None, [c.c_void_p]),
        "slface_track_frame_count": (c.c_size_t, [c.c_void_p]),
        "slface_track_faces_found": (c.c_size_t, [c.c_void_p]),
        "slface_track_frame": (c.c_int, [c.c_void_p, c.c_size_t, c.POINTER(_Frame)]),
        "slface_track_state": (c.c_int, [c.c_void_p, c.c_size_t, c.c_int, c.POINTER(c.c_int),
                                         c.POINTER(c.c_double)]),
        "slface_track_state_name": (c.c_char_p, [c.c_void_p, c.c_int, c.c_int]),
        "slface_track_video_info": (c.c_int, [c.c_void_p, c.POINTER(c.c_int), c.POINTER(c.c_int),
                                              c.POINTER(c.c_double), c.POINTER(c.c_double)]),
        "slface_track_decode_info": (c.c_int, [c.c_void_p, c.POINTER(c.c_int64), c.POINTER(c.c_int64),
                                               c.POINTER(c.c_int)]),
        "slface_eaf_options_init": (c.c_int, [c.POINTER(EafOptions), c.c_uint]),
        "slface_track_write_eaf": (c.c_int, [c.c_void_p, c.c_char_p, c.POINTER(EafOptions)]),
    }
    for name, (restype, argtypes) in sigs.items():
        fn = getattr(dll, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return dll


lib = _load()


def _status_name(code):
    return lib.slface_status_name(code).decode("ascii")


def last_error():
    """This thread's last error message (slface_last_error())."""
    return lib.slface_last_error().decode("utf-8", "replace")


def _check(status):
    if status != OK:
        raise Error(status, last_error())
    return status


def _path(path):
    if isinstance(path, bytes):
        return path
    return os.fsencode(os.fspath(path))


def version():
    """The running library's version string."""
    return lib.slface_version().decode("ascii")


def version_number():
    """The running library's MAJOR * 10000 + MINOR * 100 + PATCH."""
    return lib.slface_version_number()


# ------------------------------------------------------------------------------------ the results

class Face:
    """One face of a still image (a copy: it outlives the analyzer).

    box: (x, y, width, height) in pixels; score: the detector's confidence; yaw, pitch, roll: degrees (see slface.h for the signs);
    shape: the 68 dlib points; base: the 8 base points; extended: the 22 extended points, each a
    list of (x, y), in the orders of slface.h."""

    __slots__ = ("box", "score", "yaw", "pitch", "roll", "shape", "base", "extended")

    def __init__(self, c_face):
        b = c_face.box
        self.box = (b.x, b.y, b.width, b.height)
        self.score = c_face.score
        self.yaw, self.pitch, self.roll = c_face.yaw, c_face.pitch, c_face.roll
        self.shape = [(p.x, p.y) for p in c_face.shape]
        self.base = [(p.x, p.y) for p in c_face.base]
        self.extended = [(p.x, p.y) for p in c_face.extended]

    def __repr__(self):
        return "Face(box=(%.0f, %.0f, %.0f, %.0f), yaw=%.1f, pitch=%.1f, roll=%.1f)" % (
            self.box + (self.yaw, self.pitch, self.roll))


class Frame:
    """One frame of a track. Angles are None where the C struct has NaN (no face)."""

    __slots__ = ("index", "time_ms", "has_face", "box", "yaw", "pitch", "roll",
                 "smoothed_yaw", "smoothed_pitch", "smoothed_roll")

    def __init__(self, f):
        def value(x):
            return None if math.isnan(x) else x
        self.index = f.index
        self.time_ms = f.time_ms
        self.has_face = bool(f.has_face)
        self.box = (f.box.x, f.box.y, f.box.width, f.box.height) if f.has_face else None
        self.yaw, self.pitch, self.roll = value(f.yaw), value(f.pitch), value(f.roll)
        self.smoothed_yaw = value(f.smoothed_yaw)
        self.smoothed_pitch = value(f.smoothed_pitch)
        self.smoothed_roll = value(f.smoothed_roll)

    def __repr__(self):
        return "Frame(index=%d, time_ms=%.1f, has_face=%s, yaw=%s, pitch=%s, roll=%s)" % (
            self.index, self.time_ms, self.has_face, self.yaw, self.pitch, self.roll)


class _Handle:
    """An owned handle of the C ABI, freed by close(), by leaving a with block, or when collected."""

    _destroy = None  # the C function that frees the handle
    _what = "handle"

    def __init__(self, handle):
        self._handle = handle

    def close(self):
        if self._handle:
            type(self)._destroy(self._handle)
            self._handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def _live(self):
        if not self._handle:
            raise ValueError("the %s is closed" % self._what)
        return self._handle


class Track(_Handle):
    """A whole video's results (slface_track). Use as a context manager or call close()."""

    _what = "track"
    _destroy = lib.slface_track_destroy

    def __len__(self):
        return lib.slface_track_frame_count(self._live())

    def __getitem__(self, i):
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("frame %d of %d" % (i, n))
        out = _Frame()
        _check(lib.slface_track_frame(self._handle, i, ctypes.byref(out)))
        return Frame(out)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    @property
    def faces_found(self):
        return lib.slface_track_faces_found(self._live())

    ELEMENTS = ("eyebrow", "eye", "mouth_v", "mouth_h")

    def states(self, i):
        """Frame i's facial states: {element: (state name or None when unknown, confidence)}."""
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("frame %d of %d" % (i, n))
        out = {}
        for e, name in enumerate(self.ELEMENTS):
            state, conf = ctypes.c_int(), ctypes.c_double()
            _check(lib.slface_track_state(self._handle, i, e, ctypes.byref(state), ctypes.byref(conf)))
            label = lib.slface_track_state_name(self._handle, e, state.value) if state.value >= 0 else None
            out[name] = (label.decode() if label else None, conf.value)
        return out

    def video_info(self):
        """(width, height, fps, duration_ms) of the video."""
        w, h, fps, dur = ctypes.c_int(), ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
        _check(lib.slface_track_video_info(self._live(), ctypes.byref(w), ctypes.byref(h),
                                           ctypes.byref(fps), ctypes.byref(dur)))
        return w.value, h.value, fps.value, dur.value

    def decode_info(self):
        """(frames_decoded, container_frames, ended_early): the frames decoded, the container's
        frame count (0 when unknown) and whether decoding stopped well before it (a truncated
        or damaged file)."""
        decoded, in_container, early = ctypes.c_int64(), ctypes.c_int64(), ctypes.c_int()
        _check(lib.slface_track_decode_info(self._live(), ctypes.byref(decoded), ctypes.byref(in_container),
                                            ctypes.byref(early)))
        return decoded.value, in_container.value, bool(early.value)

    def write_eaf(self, path, overwrite=False, yaw_threshold=None, pitch_threshold=None,
                  roll_threshold=None, min_duration_ms=None):
        """Writes the head-pose, head-movement, facial-state and blink tiers as an ELAN .eaf (atomically; never clobbers an existing
        file unless overwrite). None = the library's default for that option."""
        opts = EafOptions()
        _check(lib.slface_eaf_options_init(ctypes.byref(opts), EAF_OPTIONS_VERSION))
        opts.overwrite = 1 if overwrite else 0
        if yaw_threshold is not None:
            opts.yaw_threshold_deg = yaw_threshold
        if pitch_threshold is not None:
            opts.pitch_threshold_deg = pitch_threshold
        if roll_threshold is not None:
            opts.roll_threshold_deg = roll_threshold
        if min_duration_ms is not None:
            opts.min_duration_ms = min_duration_ms
        _check(lib.slface_track_write_eaf(self._live(), _path(path), ctypes.byref(opts)))


# ---------------------------------------------------------------------------------- the analyzer

class Analyzer(_Handle):
    """The pipeline with its models loaded (slface_analyzer). Not thread-safe: one per thread.
    Use as a context manager or call close().

    Options (None = the library's default): shape_predictor_path, models_dir, pose_method
    ("pnp" or "svr"), smoothing (bool), verify_interval, redetect_interval (ints >= 0, 0 = never)."""

    def __init__(self, shape_predictor_path=None, models_dir=None, pose_method=None, smoothing=True,
                 verify_interval=None, redetect_interval=None):
        super().__init__(None)
        opts = AnalyzerOptions()
        _check(lib.slface_analyzer_options_init(ctypes.byref(opts), ANALYZER_OPTIONS_VERSION))
        if shape_predictor_path is not None:
            opts.shape_predictor_path = _path(shape_predictor_path)
        if models_dir is not None:
            opts.models_dir = _path(models_dir)
        if pose_method is not None:
            opts.pose_method = pose_method.encode("utf-8")
        opts.smoothing = 1 if smoothing else 0
        if verify_interval is not None:
            opts.verify_interval = verify_interval
        if redetect_interval is not None:
            opts.redetect_interval = redetect_interval
        handle = ctypes.c_void_p()
        _check(lib.slface_analyzer_create(ctypes.byref(handle), ctypes.byref(opts)))
        self._handle = handle

    _what = "analyzer"
    _destroy = lib.slface_analyzer_destroy

    def analyze_image(self, data, width, height, format=PIXEL_RGB24, stride=None):
        """Every face in an image, largest first, as a list of Face.

        data: the pixels (bytes, bytearray, memoryview or any buffer), rows top to bottom;
        format: slface.PIXEL_* or "gray" / "rgb" / "bgr" / "rgba" / "bgra"; stride: bytes per
        row (default width * channels). data=None is passed to the library as NULL."""
        fmt = _FORMAT_NAMES.get(format.lower(), -1) if isinstance(format, str) else format
        channels = _CHANNELS.get(fmt, 1)
        if stride is None:
            stride = max(width, 0) * channels
        keep = None
        if data is None:
            pointer = None
        else:
            view = memoryview(data).cast("B")
            needed = stride * (height - 1) + width * channels if width > 0 and height > 0 else 0
            if len(view) < needed:
                raise Error(E_INVALID_ARGUMENT, "analyze_image: data has %d bytes; %d x %d pixels with stride "
                                                "%d need %d" % (len(view), width, height, stride, needed))
            if view.readonly:
                keep = ctypes.create_string_buffer(view.tobytes(), len(view)) if not isinstance(data, bytes) \
                    else ctypes.c_char_p(data)
            else:
                keep = (ctypes.c_uint8 * len(view)).from_buffer(view)
            pointer = ctypes.cast(keep, ctypes.c_void_p)
        faces = ctypes.POINTER(_Face)()
        count = ctypes.c_size_t()
        _check(lib.slface_analyze_image(self._live(), pointer, width, height, stride, fmt,
                                        ctypes.byref(faces), ctypes.byref(count)))
        return [Face(faces[i]) for i in range(count.value)]

    def analyze_video(self, path, progress=None):
        """Runs the pipeline over a video and returns its Track.

        progress(frames_done, frames_total) is called every few frames; returning True cancels
        (Error with code E_CANCELLED); an exception raised in it cancels too and is re-raised."""
        raised = []

        def trampoline(done, total, _user):
            try:
                return 1 if progress(done, total) else 0
            except BaseException as e:  # noqa: B036 -- re-raised below, after the C call returns
                raised.append(e)
                return 1

        callback = PROGRESS_FN(trampoline) if progress else PROGRESS_FN()
        handle = ctypes.c_void_p()
        status = lib.slface_analyze_video(self._live(), _path(path), callback, None, ctypes.byref(handle))
        if raised:
            if handle:
                lib.slface_track_destroy(handle)
            raise raised[0]
        _check(status)
        return Track(handle)


# ------------------------------------------------------------------------------ PPM / PGM reading

def load_pnm(path):
    """Reads a binary PPM (P6) or PGM (P5) with maxval 255.
    Returns (data: bytes, width, height, format) with format PIXEL_RGB24 or PIXEL_GRAY8."""
    with open(path, "rb") as f:
        raw = f.read()
    fields = []
    pos = 0
    while len(fields) < 4:
        while pos < len(raw) and raw[pos:pos + 1].isspace():
            pos += 1
        if raw[pos:pos + 1] == b"#":
            while pos < len(raw) and raw[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(raw) and not raw[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise ValueError("%s: truncated PPM/PGM header" % path)
        fields.append(raw[start:pos])
    pos += 1  # the single whitespace after maxval
    magic, width, height, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    if magic not in (b"P6", b"P5") or maxval != 255:
        raise ValueError("%s: not a binary 8-bit PPM (P6) or PGM (P5)" % path)
    channels = 3 if magic == b"P6" else 1
    data = raw[pos:pos + width * height * channels]
    if len(data) != width * height * channels:
        raise ValueError("%s: truncated pixel data" % path)
    return data, width, height, PIXEL_RGB24 if channels == 3 else PIXEL_GRAY8
