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

# ------------------------------------------------------------------ added in 0.2 of the C ABI

ANALYZER_OPTIONS2_VERSION = 1
EAF_OPTIONS2_VERSION = 1
FEATURE_COUNT = 19  # of the header this package follows; slface_feature_count() is the library's

SOURCE_DLIB = 0
SOURCE_LEM = 1


class AnalyzerOptions2(c.Structure):
    _fields_ = AnalyzerOptions._fields_ + [
        ("landmark_method", c.c_char_p),
        ("state_models", c.c_char_p),
        ("median_window", c.c_int),
        ("smoothing_cutoff", c.c_double),
        ("yaw_threshold_deg", c.c_double),
        ("pitch_threshold_deg", c.c_double),
        ("roll_threshold_deg", c.c_double),
        ("hysteresis_deg", c.c_double),
        ("min_duration_ms", c.c_double),
        ("nod_swing_deg", c.c_double),
        ("shake_swing_deg", c.c_double),
        ("min_swings", c.c_int),
        ("tilt_threshold_deg", c.c_double),
        ("turn_threshold_deg", c.c_double),
        ("min_hold_ms", c.c_double),
        ("min_blink_ms", c.c_double),
        ("max_blink_ms", c.c_double)]


class EafOptions2(c.Structure):
    _fields_ = [("version", c.c_uint),
                ("overwrite", c.c_int),
                ("time_series", c.c_int),
                ("merge_into", c.c_char_p),
                ("replace_ours", c.c_int)]


class StatePrediction(c.Structure):
    _fields_ = [("state", c.c_int), ("confidence", c.c_double)]


_image = [_vp, c.c_int, c.c_int, c.c_size_t, c.c_int]  # data, width, height, stride, format
_dp = _p(c.c_double)

SIGNATURES.update({
    "slface_analyzer_options2_init": (c.c_int, [_p(AnalyzerOptions2), c.c_uint]),
    "slface_analyzer_create2": (c.c_int, [_p(_vp), _p(AnalyzerOptions2)]),
    "slface_head_pose_create": (c.c_int, [_p(_vp), c.c_char_p, c.c_char_p, c.c_char_p]),
    "slface_head_pose_destroy": (None, [_vp]),
    "slface_head_pose_method": (c.c_char_p, [_vp]),
    "slface_head_pose_estimate": (c.c_int, [_vp] + _image + [_vp, _p(Box), _dp, _dp, _dp]),
    "slface_landmark_ensemble_create": (c.c_int, [_p(_vp), c.c_char_p]),
    "slface_landmark_ensemble_destroy": (None, [_vp]),
    "slface_landmark_ensemble_method": (c.c_char_p, [_vp]),
    "slface_landmark_ensemble_locate": (c.c_int, [_vp] + _image + [_vp, _vp, _vp]),
    "slface_feature_count": (c.c_size_t, []),
    "slface_feature_name": (c.c_char_p, [c.c_size_t]),
    "slface_facial_features": (c.c_int, [_vp, _vp, _vp, c.c_size_t, _p(c.c_size_t)]),
    "slface_state_classifier_load": (c.c_int, [_p(_vp), c.c_char_p]),
    "slface_state_classifier_destroy": (None, [_vp]),
    "slface_state_classifier_has_element": (c.c_int, [_vp, c.c_int]),
    "slface_state_classifier_state_name": (c.c_char_p, [_vp, c.c_int, c.c_int]),
    "slface_state_classifier_classify": (c.c_int, [_vp, _vp, c.c_size_t, c.c_size_t, c.c_size_t, _vp, c.c_int,
                                                   _vp]),
    "slface_stream_create": (c.c_int, [_vp, c.c_char_p, c.c_double, c.c_int64, _p(_vp)]),
    "slface_stream_destroy": (None, [_vp]),
    "slface_stream_push": (c.c_int, [_vp] + _image + [c.c_double]),
    "slface_stream_latency": (c.c_int, [_vp]),
    "slface_stream_track": (_vp, [_vp]),
    "slface_stream_finish": (c.c_int, [_vp, _p(_vp)]),
    "slface_track_points": (c.c_int, [_vp, c.c_size_t, _vp, _vp, _vp, _p(c.c_int)]),
    "slface_track_features": (c.c_int, [_vp, c.c_size_t, _vp, c.c_size_t, _p(c.c_size_t)]),
    "slface_eaf_options2_init": (c.c_int, [_p(EafOptions2), c.c_uint]),
    "slface_track_write_eaf2": (c.c_int, [_vp, c.c_char_p, _p(EafOptions2)]),
})

# ------------------------------------------------------------------ added in 0.3 of the C ABI

FACE_SOURCE_NONE = 0
FACE_SOURCE_DETECTED = 1
FACE_SOURCE_TRACKED = 2
FACE_SOURCE_HELD = 3
FACE_SOURCE_PROFILE = 4
REGION_COUNT = 6
COVERED_BELOW = 0.5
POSE_TRUSTED = 0.5


class Segment(c.Structure):
    _fields_ = [("start_ms", c.c_double), ("end_ms", c.c_double), ("value", c.c_char_p)]


SIGNATURES.update({
    "slface_track_face_source": (c.c_int, [_vp, c.c_size_t, _p(c.c_int)]),
    "slface_track_pose_confidence": (c.c_int, [_vp, c.c_size_t, _dp]),
    "slface_track_visibility": (c.c_int, [_vp, c.c_size_t, _vp, _p(c.c_int)]),
    "slface_track_occlusion_count": (c.c_size_t, [_vp]),
    "slface_track_occlusion": (c.c_int, [_vp, c.c_size_t, _p(Segment)]),
    "slface_occlusion_vocabulary": (c.c_char_p, [c.c_size_t]),
})

ANALYZER_OPTIONS3_VERSION = 1


class AnalyzerOptions3(c.Structure):
    _fields_ = AnalyzerOptions2._fields_ + [
        ("detect_occlusion", c.c_int),
        ("threads", c.c_int),
        ("max_frames", c.c_int64),
        ("spill_after_frames", c.c_int64),
        ("spill_dir", c.c_char_p)]


SIGNATURES.update({
    "slface_analyzer_options3_init": (c.c_int, [_p(AnalyzerOptions3), c.c_uint]),
    "slface_analyzer_create3": (c.c_int, [_p(_vp), _p(AnalyzerOptions3)]),
})
