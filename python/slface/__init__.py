"""libslface from Python: head pose, landmarks, facial features and states of a signer's face in
images and video, and ELAN .eaf tiers. A ctypes binding of the C ABI (libslface_c) with numpy
arrays in and out.

    import slface
    with slface.Analyzer() as analyzer:
        faces = analyzer.analyze_image(rgb)         # numpy uint8 H x W x 3, any strides
        faces.pose                                  # N x 3: yaw, pitch, roll (degrees)
        with analyzer.analyze_video("signer.mp4") as track:
            track.pose, track.states.codes          # N x 3, N x 4
            track.write_eaf("signer.eaf")

The library libslface_c is found from $SLFACE_C_LIBRARY, else through the dynamic loader (see
slface._lib and python/README.md). Failures of the library raise slface.Error subclasses
carrying the C status code and slface_last_error()'s message; bad arguments that the binding
checks itself raise TypeError / ValueError naming them.
"""

from ._cdefs import (  # noqa: F401
    OK, E_INVALID_ARGUMENT, E_IO, E_DECODE, E_MODEL, E_EXISTS, E_CANCELLED, E_VERSION, E_NOMEM,
    E_INTERNAL, PIXEL_GRAY8, PIXEL_RGB24, PIXEL_BGR24, PIXEL_RGBA32, PIXEL_BGRA32,
    SHAPE_POINT_COUNT, BASE_POINT_COUNT, EXTENDED_POINT_COUNT, SOURCE_DLIB, SOURCE_LEM,
    FACE_SOURCE_NONE, FACE_SOURCE_DETECTED, FACE_SOURCE_TRACKED, FACE_SOURCE_HELD, FACE_SOURCE_PROFILE,
    COVERED_BELOW, POSE_TRUSTED)
from ._lib import last_error, lib, status_name  # noqa: F401
from .analyzer import Analyzer, Faces  # noqa: F401
from .errors import (  # noqa: F401
    Error, InvalidArgumentError, IoError, DecodeError, ModelError, ExistsError, CancelledError,
    VersionError, NoMemoryError, InternalError, LibraryNotFoundError)
from .pnm import read_pnm, read_pnm_stream, write_pnm  # noqa: F401
from .track import (  # noqa: F401
    ANGLES, ELEMENTS, FACE_SOURCES, REGIONS, DecodeInfo, Frames, Segment, States, Track, VideoInfo, feature_names,
    occlusion_vocabulary)
from .components import FacialFeatures, HeadPose, LandmarkEnsemble, Landmarks, StateClassifier  # noqa: F401
from .stream import Stream  # noqa: F401

__version__ = "0.3.0"


def version():
    """The running libslface_c's version ("MAJOR.MINOR.PATCH")."""
    return lib.slface_version().decode("ascii")


def version_number():
    """The running libslface_c's MAJOR * 10000 + MINOR * 100 + PATCH."""
    return lib.slface_version_number()


def library_path():
    """The libslface_c this package loaded (a path, or the name the loader resolved)."""
    return lib.path


def annotate(video, eaf=None, overwrite=False, time_series=True, merge_into=None, replace_ours=False,
             progress=None, analyzer=None, **options):
    """Analyses a video file into a Track, as `slface annotate` does, and writes it as `eaf`
    when given (Track.write_eaf's overwrite, time_series, merge_into, replace_ours). The
    pipeline is `analyzer`, else an Analyzer(**options) made for this call. The caller owns the
    Track: close it or use it in a `with` block. On failure nothing is written."""
    if analyzer is not None and options:
        raise TypeError("annotate() takes Analyzer options or an analyzer, not both")
    own = analyzer is None
    if own:
        analyzer = Analyzer(**options)
    try:
        track = analyzer.analyze_video(video, progress)
    finally:
        if own:
            analyzer.close()
    if eaf is not None:
        try:
            track.write_eaf(eaf, overwrite=overwrite, time_series=time_series, merge_into=merge_into,
                            replace_ours=replace_ours)
        except BaseException:
            track.close()
            raise
    return track
