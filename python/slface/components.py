"""The four components on their own (C ABI 0.2): HeadPose, LandmarkEnsemble, FacialFeatures,
StateClassifier. Each gives, for the same input, the numbers the full pipeline gives."""

import ctypes

import numpy as np

from . import _cdefs as d
from ._arrays import box as box_arg
from ._arrays import image_pixels, points
from ._handle import Handle
from ._lib import check, lib, path_arg, text_arg
from .track import ELEMENTS, States, feature_names, state_labels

SOURCE_NAMES = ("dlib", "lem")  # slface_point_source order
_PREDICTION = np.dtype([("state", np.int32), ("confidence", np.float64)], align=True)  # slface_state_prediction


class HeadPose(Handle):
    """A head-pose estimator: yaw and pitch by `method` ("pnp": solvePnP against a 3D mean face,
    the default; "svr": the paper's regressions), roll from the eye line. model_path: the
    method's model file (None = the one in models_dir); models_dir: libslface's models (None =
    as the Analyzer finds them). Immutable: several threads may use one at once."""

    _destroy_name = "slface_head_pose_destroy"
    _what = "head-pose estimator"

    def __init__(self, method=None, model_path=None, models_dir=None):
        super().__init__()
        handle = ctypes.c_void_p()
        check(lib.slface_head_pose_create(
            ctypes.byref(handle), text_arg(method, "method"),
            None if model_path is None else path_arg(model_path, "model_path"),
            None if models_dir is None else path_arg(models_dir, "models_dir")))
        self._handle = handle

    @property
    def method(self):
        return lib.slface_head_pose_method(self._live()).decode("ascii")

    def estimate(self, image, shape, box=None, format=None):
        """(yaw, pitch, roll) in degrees, float64 array of 3, of the face whose 68 points (dlib's
        order, 68 x 2) are `shape` in `image` (numpy uint8, any strides; format as in
        Analyzer.analyze_image). box: (x, y, width, height) the points were found in (svr uses
        it; give the analyzer's box to get its angles), None = the points' bounding box."""
        px = image_pixels(image, format)
        pts = points(shape, d.SHAPE_POINT_COUNT, "shape")
        c_box = None if box is None else ctypes.byref(d.Box(*box_arg(box)))
        yaw, pitch, roll = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
        check(lib.slface_head_pose_estimate(self._live(), px.pointer, px.width, px.height, px.stride, px.format,
                                            pts.ctypes.data, c_box, ctypes.byref(yaw), ctypes.byref(pitch),
                                            ctypes.byref(roll)))
        return np.array([yaw.value, pitch.value, roll.value])


class Landmarks:
    """The 22 extended points of one face: points float32 22 x 2 (order of <slface/slface.h>),
    sources int32 22 (SOURCE_DLIB 0 or SOURCE_LEM 1: who placed each), source_names."""

    __slots__ = ("points", "sources")

    def __init__(self, pts, sources):
        self.points, self.sources = pts, sources

    @property
    def source_names(self):
        return tuple(SOURCE_NAMES[s] for s in self.sources)


class LandmarkEnsemble(Handle):
    """Locates the paper's 22 extended points from an image and dlib's 68: `method` "ensemble"
    (per group of points, the method the library's table picks; the default), "lem" or "dlib".
    Holds no model; immutable: several threads may use one at once."""

    _destroy_name = "slface_landmark_ensemble_destroy"
    _what = "landmark ensemble"

    def __init__(self, method=None):
        super().__init__()
        handle = ctypes.c_void_p()
        check(lib.slface_landmark_ensemble_create(ctypes.byref(handle), text_arg(method, "method")))
        self._handle = handle

    @property
    def method(self):
        return lib.slface_landmark_ensemble_method(self._live()).decode("ascii")

    def locate(self, image, shape, format=None):
        """Landmarks of the face whose 68 points are `shape` (68 x 2) in `image` (numpy uint8,
        any strides). On a grey image LEM never measures the mouth (it needs colour)."""
        px = image_pixels(image, format)
        pts = points(shape, d.SHAPE_POINT_COUNT, "shape")
        extended = np.zeros((d.EXTENDED_POINT_COUNT, 2), np.float32)
        sources = np.zeros(d.EXTENDED_POINT_COUNT, np.int32)
        check(lib.slface_landmark_ensemble_locate(self._live(), px.pointer, px.width, px.height, px.stride,
                                                  px.format, pts.ctypes.data, extended.ctypes.data,
                                                  sources.ctypes.data))
        return Landmarks(extended, sources)


class FacialFeatures:
    """The geometric features of Luzardo et al. (equations 9-20 and the inner-lip gap) from the
    22 extended points and, optionally, dlib's 68 (the inner-lip gap "Mi" needs them). Holds
    nothing: `names` are the running library's feature names (the columns)."""

    def __init__(self):
        self.names = feature_names()

    def __call__(self, extended, shape=None):
        return self.compute(extended, shape)

    def compute(self, extended, shape=None):
        """The features of one face (extended 22 x 2, shape 68 x 2 or None) as float64 F, or of
        N faces (N x 22 x 2, N x 68 x 2) as N x F; NaN where a feature is unmeasured."""
        ext = np.asarray(extended, dtype=np.float32)
        if ext.ndim == 3:
            shp = [None] * len(ext) if shape is None else np.asarray(shape, dtype=np.float32)
            if shape is not None and shp.shape[:1] != ext.shape[:1]:
                raise ValueError("shape has %d faces, extended %d" % (len(shp), len(ext)))
            out = np.full((len(ext), len(self.names)), np.nan)
            for i in range(len(ext)):
                out[i] = self._one(ext[i], shp[i])
            return out
        return self._one(ext, shape)

    def _one(self, extended, shape):
        ext = points(extended, d.EXTENDED_POINT_COUNT, "extended")
        shp = None if shape is None else points(shape, d.SHAPE_POINT_COUNT, "shape")
        values = np.full(len(self.names), np.nan)
        count = ctypes.c_size_t()
        check(lib.slface_facial_features(ext.ctypes.data, None if shp is None else shp.ctypes.data,
                                         values.ctypes.data, len(values), ctypes.byref(count)))
        return values


def _feature_rows(features, columns_max):
    """features (N x F float64, F <= columns_max) as (array, rows, columns, row_stride in doubles),
    passing a row stride instead of copying when the columns are contiguous."""
    a = np.asarray(features)
    if a.ndim != 2:
        raise ValueError("features must be frames x features (2-D), not shape %s" % (a.shape,))
    if not 1 <= a.shape[1] <= columns_max:
        raise ValueError("features has %d columns; the library has 1 .. %d" % (a.shape[1], columns_max))
    if a.dtype != np.float64:
        a = a.astype(np.float64)
    item = a.itemsize
    if not (a.strides[1] == item and a.strides[0] > 0 and a.strides[0] % item == 0
            and a.strides[0] // item >= a.shape[1]) and a.shape[0] > 1:
        a = np.ascontiguousarray(a)
    stride = a.strides[0] // item if a.shape[0] > 1 else a.shape[1]
    return a, a.shape[0], a.shape[1], stride


class StateClassifier(Handle):
    """The facial-state models of a whole face: the per-video baseline, each element's PCA and
    classifier, the median filter. path: a models file as `slface train-states` writes it, None
    = the states.txt of the models folder (the analyzer's default). Immutable: several threads
    may classify with one at once.

    elements: the element names; labels: per element, its state names (() without a model)."""

    _destroy_name = "slface_state_classifier_destroy"
    _what = "state classifier"

    def __init__(self, path=None):
        super().__init__()
        handle = ctypes.c_void_p()
        check(lib.slface_state_classifier_load(ctypes.byref(handle),
                                               None if path is None else path_arg(path, "path")))
        self._handle = handle
        self.elements = ELEMENTS
        self.labels = state_labels(lib.slface_state_classifier_state_name, handle)

    def has_element(self, element):
        e = ELEMENTS.index(element) if isinstance(element, str) else int(element)
        return bool(lib.slface_state_classifier_has_element(self._live(), e))

    def classify(self, features, has_face=None, median_window=None):
        """The states of one video's frames (in time order) from their features (frames x F,
        F <= the library's feature count, NaN where unmeasured; Track.features is such a
        matrix), as States. has_face: bool per frame (False: left out of the baseline, unknown),
        None = every frame has a face; median_window: odd >= 1, 0 = none, None = the
        analyzer's default (5)."""
        a, rows, columns, stride = _feature_rows(features, lib.slface_feature_count())
        mask = None
        if has_face is not None:
            mask = np.ascontiguousarray(np.asarray(has_face, dtype=bool), dtype=np.uint8)
            if mask.shape != (rows,):
                raise ValueError("has_face must have one value per frame (%d), not shape %s" % (rows, mask.shape))
        n = rows * d.ELEMENT_COUNT
        out = (d.StatePrediction * max(n, 1))()
        check(lib.slface_state_classifier_classify(
            self._live(), a.ctypes.data if rows else None, rows, columns, stride,
            None if mask is None else mask.ctypes.data, -1 if median_window is None else int(median_window), out))
        raw = np.frombuffer(out, dtype=_PREDICTION, count=n)
        return States(raw["state"].reshape(rows, d.ELEMENT_COUNT).copy(),
                      raw["confidence"].reshape(rows, d.ELEMENT_COUNT).copy(), self.labels)
