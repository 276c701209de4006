"""The C ABI's constants, structs and function signatures (<slface/slface.h>), for ctypes."""

import ctypes as c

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

SHAPE_POINT_COUNT = 68
BASE_POINT_COUNT = 8
EXTENDED_POINT_COUNT = 22
ELEMENT_COUNT = 4

ANALYZER_OPTIONS_VERSION = 1
EAF_OPTIONS_VERSION = 1


class Point(c.Structure):
    _fields_ = [("x", c.c_float), ("y", c.c_float)]


class Box(c.Structure):
    _fields_ = [("x", c.c_float), ("y", c.c_float), ("width", c.c_float), ("height", c.c_float)]


class Face(c.Structure):
    _fields_ = [("box", Box), ("score", c.c_double),
                ("yaw", c.c_double), ("pitch", c.c_double), ("roll", c.c_double),
                ("shape", Point * SHAPE_POINT_COUNT),
                ("base", Point * BASE_POINT_COUNT),
                ("extended", Point * EXTENDED_POINT_COUNT)]


class Frame(c.Structure):
    _fields_ = [("index", c.c_int64), ("time_ms", c.c_double), ("has_face", c.c_int), ("box", Box),
                ("yaw", c.c_double), ("pitch", c.c_double), ("roll", c.c_double),
                ("smoothed_yaw", c.c_double), ("smoothed_pitch", c.c_double), ("smoothed_roll", c.c_double)]


class AnalyzerOptions(c.Structure):
    _fields_ = [("version", c.c_uint),
                ("shape_predictor_path", c.c_char_p),
                ("models_dir", c.c_char_p),
                ("pose_method", c.c_char_p),
                ("smoothing", c.c_int),
                ("verify_interval", c.c_int),
                ("redetect_interval", c.c_int)]


class EafOptions(c.Structure):
    _fields_ = [("version", c.c_uint),
                ("overwrite", c.c_int),
                ("yaw_threshold_deg", c.c_double),
                ("pitch_threshold_deg", c.c_double),
                ("roll_threshold_deg", c.c_double),
                ("min_duration_ms", c.c_double)]


PROGRESS_FN = c.CFUNCTYPE(c.c_int, c.c_int64, c.c_int64, c.c_void_p)

_p = c.POINTER
_vp = c.c_void_p

# name: (restype, argtypes)
SIGNATURES = {
    "slface_version": (c.c_char_p, []),
    "slface_version_number": (c.c_uint, []),
    "slface_last_error": (c.c_char_p, []),
    "slface_clear_error": (None, []),
    "slface_status_name": (c.c_char_p, [c.c_int]),
    "slface_analyzer_options_init": (c.c_int, [_p(AnalyzerOptions), c.c_uint]),
    "slface_analyzer_create": (c.c_int, [_p(_vp), _p(AnalyzerOptions)]),
    "slface_analyzer_destroy": (None, [_vp]),
    "slface_analyze_image": (c.c_int, [_vp, _vp, c.c_int, c.c_int, c.c_size_t, c.c_int,
                                       _p(_p(Face)), _p(c.c_size_t)]),
    "slface_analyze_video": (c.c_int, [_vp, c.c_char_p, PROGRESS_FN, _vp, _p(_vp)]),
    "slface_track_destroy": (None, [_vp]),
    "slface_track_frame_count": (c.c_size_t, [_vp]),
    "slface_track_faces_found": (c.c_size_t, [_vp]),
    "slface_track_frame": (c.c_int, [_vp, c.c_size_t, _p(Frame)]),
    "slface_track_state": (c.c_int, [_vp, c.c_size_t, c.c_int, _p(c.c_int), _p(c.c_double)]),
    "slface_track_state_name": (c.c_char_p, [_vp, c.c_int, c.c_int]),
    "slface_track_video_info": (c.c_int, [_vp, _p(c.c_int), _p(c.c_int), _p(c.c_double), _p(c.c_double)]),
    "slface_track_decode_info": (c.c_int, [_vp, _p(c.c_int64), _p(c.c_int64), _p(c.c_int)]),
    "slface_eaf_options_init": (c.c_int, [_p(EafOptions), c.c_uint]),
    "slface_track_write_eaf": (c.c_int, [_vp, c.c_char_p, _p(EafOptions)]),
}
