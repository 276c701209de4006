/*
 * slface.h -- the stable C ABI of libslface (link with -lslface_c).
 *
 * libslface watches a signer's face in sign-language video and writes ELAN annotation tiers.
 * This header is the whole C interface; it compiles as C99 and as C++, and no C++ exception,
 * STL, OpenCV or dlib type crosses it.
 *
 * Conventions (those of libgit2 and ONNX Runtime):
 *  - Functions that can fail return an int: SLFACE_OK (0) on success, a negative
 *    slface_status on failure. slface_last_error() then describes the failure.
 *  - A failed call leaves its out-parameters untouched and leaks nothing.
 *  - Objects are opaque handles made by slface_x_create()/returned by an analysis and freed by
 *    slface_x_destroy(), which accepts NULL.
 *  - Option structs start with `unsigned int version`; initialise them with the ..._INIT macro
 *    or the ..._options_init() function. Fields are only ever appended, so a caller compiled
 *    against an older header keeps working.
 *  - Strings are NUL-terminated UTF-8; paths are UTF-8 (passed as bytes to the OS on POSIX).
 *    Counts and indices are size_t. Angles are degrees, coordinates are image pixels with x to
 *    the right and y downwards.
 *  - Thread safety: an slface_analyzer is used by one thread at a time (create one per thread);
 *    slface_track objects are immutable and may be read from several threads at once.
 *    slface_last_error() is per thread.
 */
#ifndef SLFACE_SLFACE_H
#define SLFACE_SLFACE_H

#include <stddef.h>
#include <stdint.h>

#include "slface/version.h"

/* SLFACE_C_API marks the functions exported by libslface_c. The library itself is built with
 * SLFACE_C_BUILDING and hidden visibility; define SLFACE_C_STATIC_DEFINE when linking a static
 * build. */
#if defined(SLFACE_C_STATIC_DEFINE)
#define SLFACE_C_API
#elif defined(_WIN32)
#if defined(SLFACE_C_BUILDING)
#define SLFACE_C_API __declspec(dllexport)
#else
#define SLFACE_C_API __declspec(dllimport)
#endif
#elif defined(__GNUC__) || defined(__clang__)
#define SLFACE_C_API __attribute__((visibility("default")))
#else
#define SLFACE_C_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------ */
/* Version                                                                                    */

/* The version of the running library ("MAJOR.MINOR.PATCH"); compare with SLFACE_VERSION_STRING,
 * the version this program was compiled against. Static storage, never NULL. */
SLFACE_C_API const char *slface_version(void);

/* The running library's MAJOR * 10000 + MINOR * 100 + PATCH; compare with SLFACE_VERSION_NUMBER. */
SLFACE_C_API unsigned int slface_version_number(void);

/* ------------------------------------------------------------------------------------------ */
/* Errors                                                                                     */

/* What a function returns. The values are pinned: they never change within a major version.
 * -1 .. -6 and -99 are those of the C++ API's slface::ErrorCode. */
typedef enum slface_status {
    SLFACE_OK = 0,
    SLFACE_E_INVALID_ARGUMENT = -1, /* a NULL pointer, a bad size, an unknown name or value */
    SLFACE_E_IO = -2,               /* a file is missing, unreadable or cannot be written */
    SLFACE_E_DECODE = -3,           /* a file exists but is not a decodable image or video */
    SLFACE_E_MODEL = -4,            /* a model file is missing or malformed */
    SLFACE_E_EXISTS = -5,           /* an output file exists and overwriting was not allowed */
    SLFACE_E_CANCELLED = -6,        /* the progress callback asked to stop */
    SLFACE_E_VERSION = -7,          /* an options struct's version is not one this library knows */
    SLFACE_E_NOMEM = -8,            /* out of memory */
    SLFACE_E_INTERNAL = -99         /* a bug or an unexpected failure inside the library */
} slface_status;

/* The message of the last failed call on the calling thread (UTF-8), or "" when no call on this
 * thread has failed since it started or since slface_clear_error(). Successful calls do not
 * clear it. Never NULL. The pointer stays valid until the next failing slface call or
 * slface_clear_error() on the same thread; copy the text to keep it. */
SLFACE_C_API const char *slface_last_error(void);

/* Clears this thread's last error message (slface_last_error() then returns ""). */
SLFACE_C_API void slface_clear_error(void);

/* The name of a status code ("SLFACE_OK", "SLFACE_E_IO", ...; "SLFACE_E_UNKNOWN" for a value that
 * is not an slface_status). Static storage, never NULL. */
SLFACE_C_API const char *slface_status_name(int status);

/* ------------------------------------------------------------------------------------------ */
/* Plain data                                                                                  */

/* A point in image pixels. */
typedef struct slface_point {
    float x;
    float y;
} slface_point;

/* An axis-aligned box in image pixels: top-left corner and size. */
typedef struct slface_box {
    float x;
    float y;
    float width;
    float height;
} slface_box;

/* The number of points of each landmark set in slface_face. */
#define SLFACE_SHAPE_POINT_COUNT 68
#define SLFACE_BASE_POINT_COUNT 8
#define SLFACE_EXTENDED_POINT_COUNT 22

/* The order of slface_face.base (that of slface::BasePoint in <slface/landmarks.hpp>).
 * "Image-left" is the side of the image a viewer sees on the left (the signer's right). */
enum slface_base_point {
    SLFACE_BASE_FACE_CENTRE = 0,     /* centroid of the inner-face points (dlib 17..67) */
    SLFACE_BASE_LEFT_EYE_INNER = 1,  /* inner corner of the image-left eye (dlib 39) */
    SLFACE_BASE_RIGHT_EYE_INNER = 2, /* inner corner of the image-right eye (dlib 42) */
    SLFACE_BASE_MOUTH_LEFT = 3,      /* image-left mouth corner (dlib 48) */
    SLFACE_BASE_MOUTH_RIGHT = 4,     /* image-right mouth corner (dlib 54) */
    SLFACE_BASE_LEFT_EYE_OUTER = 5,  /* outer corner of the image-left eye (dlib 36) */
    SLFACE_BASE_RIGHT_EYE_OUTER = 6, /* outer corner of the image-right eye (dlib 45) */
    SLFACE_BASE_NOSE = 7             /* nose tip (dlib 30) */
};

/* The first index of each group of slface_face.extended (that of slface::ExtendedPoint, the
 * paper's Figure 1b). Within each eyebrow and eye the points run from the image's left to its
 * right, on both sides:
 *   0..4   eyebrow on the image's left (signer's right), b1..b5
 *   5..9   eyebrow on the image's right (signer's left), b1..b5
 *   10..13 eye on the image's left: e1 left corner, e2 right corner, e3 upper lid, e4 lower lid
 *   14..17 eye on the image's right: e1, e2, e3, e4 as above
 *   18..21 mouth: m1 left corner, m2 right corner, m3 upper lip, m4 lower lip */
enum slface_extended_point {
    SLFACE_EXT_LEFT_BROW = 0,
    SLFACE_EXT_RIGHT_BROW = 5,
    SLFACE_EXT_LEFT_EYE = 10,
    SLFACE_EXT_RIGHT_EYE = 14,
    SLFACE_EXT_MOUTH = 18
};

/* One face found in a still image. Its layout is frozen within a major version (results come
 * as arrays of it); data added later comes through new functions.
 *
 * Angles are degrees, in the image the camera saw:
 *   yaw   > 0 when the nose turns toward the image's right side;
 *   pitch > 0 when the face tilts up (the nose moves up in the image);
 *   roll  > 0 when the head tilts counter-clockwise as seen in the image (the eye on the
 *             image's right side is higher). */
typedef struct slface_face {
    slface_box box;    /* the detected face box */
    double score;      /* the detector's confidence (larger is surer; dlib's HOG score) */
    double yaw;        /* unfiltered head pose */
    double pitch;
    double roll;
    slface_point shape[SLFACE_SHAPE_POINT_COUNT];       /* dlib / iBUG 300-W 68-point order */
    slface_point base[SLFACE_BASE_POINT_COUNT];         /* see enum slface_base_point */
    slface_point extended[SLFACE_EXTENDED_POINT_COUNT]; /* see enum slface_extended_point */
} slface_face;

/* How the bytes of an image are laid out: 8 bits per channel, rows top to bottom, each row
 * `stride` bytes apart. Values are pinned. Functions take it as an int (see
 * slface_analyze_image). */
typedef enum slface_pixel_format {
    SLFACE_PIXEL_GRAY8 = 0,  /* 1 byte per pixel: luma */
    SLFACE_PIXEL_RGB24 = 1,  /* 3 bytes per pixel: R, G, B */
    SLFACE_PIXEL_BGR24 = 2,  /* 3 bytes per pixel: B, G, R (OpenCV's order) */
    SLFACE_PIXEL_RGBA32 = 3, /* 4 bytes per pixel: R, G, B, A (alpha ignored) */
    SLFACE_PIXEL_BGRA32 = 4  /* 4 bytes per pixel: B, G, R, A (alpha ignored) */
} slface_pixel_format;

/* ------------------------------------------------------------------------------------------ */
/* The analyzer                                                                               */

/* The pipeline (face tracker, landmark detector, head-pose estimator, smoothing) with its
 * models loaded; wraps slface::VideoAnalyzer. Not thread-safe: one per thread. */
typedef struct slface_analyzer slface_analyzer;

#define SLFACE_ANALYZER_OPTIONS_VERSION 1

/* Options of slface_analyzer_create(). */
typedef struct slface_analyzer_options {
    unsigned int version;             /* SLFACE_ANALYZER_OPTIONS_VERSION */
    /* dlib's shape_predictor_68_face_landmarks.dat; NULL or "" = $SLFACE_SHAPE_PREDICTOR, else
     * /usr/share/dlib/shape_predictor_68_face_landmarks.dat. */
    const char *shape_predictor_path;
    /* The folder of libslface's own models; NULL or "" = $SLFACE_MODELS_DIR, else the models
     * installed beside the library (<libdir>/../share/slface/models); SLFACE_E_MODEL naming the
     * folder when they are missing. */
    const char *models_dir;
    /* The yaw/pitch estimator: "pnp" or "svr"; NULL or "" = the library's default ("pnp"). */
    const char *pose_method;
    /* 1 = low-pass filter the angle tracks of videos (default), 0 = off. */
    int smoothing;
    /* Check a tracked face with the detector every this many frames; 0 = never, -1 = default. */
    int verify_interval;
    /* Re-run the full-frame detector every this many tracked frames; 0 = never, -1 = default. */
    int redetect_interval;
} slface_analyzer_options;

#define SLFACE_ANALYZER_OPTIONS_INIT \
    { SLFACE_ANALYZER_OPTIONS_VERSION, NULL, NULL, NULL, 1, -1, -1 }

/* Fills *opts with the defaults of struct version `version` (pass
 * SLFACE_ANALYZER_OPTIONS_VERSION), as SLFACE_ANALYZER_OPTIONS_INIT does; for callers that
 * cannot use the macro.
 *   opts     [out] the struct to fill; must not be NULL. Untouched on failure.
 *   version  [in]  a version this library knows (1 .. its SLFACE_ANALYZER_OPTIONS_VERSION).
 * Returns SLFACE_OK, SLFACE_E_INVALID_ARGUMENT (opts NULL) or SLFACE_E_VERSION. */
SLFACE_C_API int slface_analyzer_options_init(slface_analyzer_options *opts, unsigned int version);

/* Loads the models and makes an analyzer. Loading takes about a second and some 100 MB: make
 * one and reuse it.
 *   out   [out] receives the new analyzer, owned by the caller (free with
 *               slface_analyzer_destroy); must not be NULL. Untouched on failure.
 *   opts  [in]  options, read during the call only; NULL = all defaults.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (out NULL, an unknown pose_method, a bad
 * smoothing / interval value), SLFACE_E_VERSION (opts->version unknown), SLFACE_E_MODEL (a model
 * is missing or malformed), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_analyzer_create(slface_analyzer **out, const slface_analyzer_options *opts);

/* Frees an analyzer and the results it owns (the faces of slface_analyze_image). NULL is
 * ignored. Tracks made by it stay valid. */
SLFACE_C_API void slface_analyzer_destroy(slface_analyzer *analyzer);

/* The most pixels (width * height) an image may have: 64 megapixels (slface::max_image_pixels;
 * the same limit applies to video frames, checked when a video is opened). */
#define SLFACE_MAX_IMAGE_PIXELS 64000000

/* Every face in a still image, largest first.
 *   analyzer  [in]  must not be NULL.
 *   data      [in]  the pixels, read during the call only (not kept, not modified); must not be
 *                   NULL. The library reads (height - 1) * stride + width * bytes per pixel
 *                   bytes from it.
 *   width, height [in] in pixels, both > 0, width * height at most SLFACE_MAX_IMAGE_PIXELS.
 *   stride    [in]  bytes from one row's start to the next's, >= width * bytes per pixel.
 *   format    [in]  the layout of a pixel: an slface_pixel_format value. It is an int so that
 *                   any value a caller passes is checked (an unknown one is
 *                   SLFACE_E_INVALID_ARGUMENT) rather than loaded as an out-of-range enum.
 *                   Compatibility: earlier versions of this header declared the parameter
 *                   slface_pixel_format. In C an enum whose values fit an int has the size
 *                   and is passed exactly as an int on the platforms libslface supports (the
 *                   x86-64 System V, AAPCS64 and Windows x64 calling conventions), so binaries
 *                   built against the old header call this one unchanged, and sources passing
 *                   SLFACE_PIXEL_... constants or slface_pixel_format variables compile as
 *                   before (C and C++ convert them to int implicitly).
 *   faces     [out] receives an array of *count faces, or NULL when none was found. Owned by
 *                   the analyzer: valid until the next slface_analyze_image call on the same
 *                   analyzer or its destruction. Must not be NULL. Untouched on failure.
 *   count     [out] receives the number of faces (0 when none was found: not an error). Must
 *                   not be NULL. Untouched on failure.
 * On failure the faces of the previous successful call stay valid.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (a NULL pointer, a size <= 0 or over
 * SLFACE_MAX_IMAGE_PIXELS, a stride too small or whose span overflows size_t, an unknown
 * format), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_analyze_image(slface_analyzer *analyzer, const uint8_t *data, int width,
                                      int height, size_t stride, int format,
                                      const slface_face **faces, size_t *count);

/* ------------------------------------------------------------------------------------------ */
/* Videos and tracks                                                                          */

/* The whole video's per-frame results (wraps slface::Track). Immutable. */
typedef struct slface_track slface_track;

/* Called during slface_analyze_video every few frames and once at the end, on the calling
 * thread.
 *   frames_done   frames decoded so far;
 *   frames_total  the container's frame count estimate, 0 when unknown (may be off by a few);
 *   user          the pointer given to slface_analyze_video.
 * Return 0 to go on, nonzero to cancel (slface_analyze_video then returns SLFACE_E_CANCELLED).
 * It must not call other slface functions on the same analyzer. */
typedef int (*slface_progress_fn)(int64_t frames_done, int64_t frames_total, void *user);

/* Decodes a video and runs the pipeline on every frame, in memory bounded by the frame count
 * (no landmarks are kept).
 *   analyzer  [in]  must not be NULL.
 *   path      [in]  the video file (UTF-8); must not be NULL.
 *   progress  [in]  NULL = no progress reports and no cancellation.
 *   user      [in]  passed to progress as is; may be NULL.
 *   out       [out] receives the new track, owned by the caller (free with
 *                   slface_track_destroy); must not be NULL. Untouched on failure (no track is
 *                   made when the run is cancelled).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT, SLFACE_E_IO (the file is missing or
 * unreadable), SLFACE_E_DECODE (not a video, or frames larger than SLFACE_MAX_IMAGE_PIXELS:
 * refused when the video is opened), SLFACE_E_CANCELLED, SLFACE_E_NOMEM,
 * SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_analyze_video(slface_analyzer *analyzer, const char *path,
                                      slface_progress_fn progress, void *user, slface_track **out);

/* Frees a track. NULL is ignored. */
SLFACE_C_API void slface_track_destroy(slface_track *track);

/* One frame of a track. Its layout is frozen within a major version. */
typedef struct slface_frame {
    int64_t index;         /* 0-based frame number in decoding order */
    double time_ms;        /* presentation time from the container */
    int has_face;          /* 1 when the signer's face was found in this frame, else 0 */
    slface_box box;        /* the face box; all zero when has_face is 0 */
    double yaw;            /* unfiltered pose; NaN when has_face is 0 */
    double pitch;
    double roll;
    double smoothed_yaw;   /* low-pass filtered pose (equal to the unfiltered one when the */
    double smoothed_pitch; /* analyzer's smoothing is off); NaN when not available */
    double smoothed_roll;
} slface_frame;

/* The number of frames of a track (0 for NULL). */
SLFACE_C_API size_t slface_track_frame_count(const slface_track *track);

/* The number of frames of a track in which the face was found (0 for NULL). */
SLFACE_C_API size_t slface_track_faces_found(const slface_track *track);

/* Frame `i` of a track.
 *   track  [in]  must not be NULL.
 *   i      [in]  0 .. slface_track_frame_count(track) - 1.
 *   out    [out] filled with the frame; must not be NULL. Untouched on failure.
 * Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_frame(const slface_track *track, size_t i, slface_frame *out);

/* The facial elements whose states a track holds (paper Table 4). Values are pinned. */
typedef enum slface_element {
    SLFACE_ELEMENT_EYEBROW = 0,
    SLFACE_ELEMENT_EYE = 1,
    SLFACE_ELEMENT_MOUTH_VERTICAL = 2,
    SLFACE_ELEMENT_MOUTH_HORIZONTAL = 3,
    SLFACE_ELEMENT_COUNT = 4
} slface_element;

/* The state of one facial element in frame `i`, median-filtered, as the analyzer's state models
 * (MODELS/states.txt) estimate it.
 *   track       [in]  must not be NULL.
 *   i           [in]  0 .. slface_track_frame_count(track) - 1.
 *   element     [in]  an slface_element below SLFACE_ELEMENT_COUNT.
 *   state       [out] the state's index in its label set (see slface_track_state_name), or -1
 *                     when unknown (no face, the element not measured, or no model); must not
 *                     be NULL.
 *   confidence  [out] in [0, 1], 0 when unknown; may be NULL.
 * Both untouched on failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_state(const slface_track *track, size_t i, int element, int *state,
                                    double *confidence);

/* The name of state `state` of `element` in the track's label set ("raised", "closed", ...;
 * "unknown" for -1), or NULL when the track has no states for the element or `state` is out of
 * range. The string is static: never free it. */
SLFACE_C_API const char *slface_track_state_name(const slface_track *track, int element, int state);

/* The video a track came from. Each out-pointer may be NULL when that value is not wanted.
 *   track        [in]  must not be NULL.
 *   width, height [out] frame size in pixels.
 *   fps          [out] the container's nominal frame rate.
 *   duration_ms  [out] the end time of the last frame.
 * All untouched on failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_video_info(const slface_track *track, int *width, int *height,
                                         double *fps, double *duration_ms);

/* How much of its video a track covers: a truncated or damaged file ends before the container's
 * frame count. Each out-pointer may be NULL when that value is not wanted.
 *   track             [in]  must not be NULL.
 *   frames_decoded    [out] the frames decoded (slface_track_frame_count).
 *   container_frames  [out] the container's frame count (exact in MP4, estimated from the
 *                           duration in WebM and others); 0 when unknown.
 *   ended_early       [out] 1 when decoding stopped more than 5% (at least 3 frames) short of
 *                           container_frames, else 0.
 * All untouched on failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_decode_info(const slface_track *track, int64_t *frames_decoded,
                                          int64_t *container_frames, int *ended_early);

/* ------------------------------------------------------------------------------------------ */
/* ELAN export                                                                                */

#define SLFACE_EAF_OPTIONS_VERSION 1

/* Options of slface_track_write_eaf(): how the smoothed angles become the HeadYaw, HeadPitch and
 * HeadRoll tiers (each angle is quantised into negative / neutral / positive runs). */
typedef struct slface_eaf_options {
    unsigned int version;       /* SLFACE_EAF_OPTIONS_VERSION */
    int overwrite;              /* 1 = replace an existing file, 0 = fail with SLFACE_E_EXISTS */
    double yaw_threshold_deg;   /* |yaw| below this is "frontal" (default 10) */
    double pitch_threshold_deg; /* |pitch| below this is "level" (default 10) */
    double roll_threshold_deg;  /* |roll| below this is "upright" (default 8) */
    double min_duration_ms;     /* shorter runs merge into their neighbours (default 200) */
} slface_eaf_options;

#define SLFACE_EAF_OPTIONS_INIT { SLFACE_EAF_OPTIONS_VERSION, 0, 10.0, 10.0, 8.0, 200.0 }

/* Fills *opts with the defaults of struct version `version`, as SLFACE_EAF_OPTIONS_INIT does.
 *   opts     [out] must not be NULL. Untouched on failure.
 *   version  [in]  1 .. SLFACE_EAF_OPTIONS_VERSION.
 * Returns SLFACE_OK, SLFACE_E_INVALID_ARGUMENT or SLFACE_E_VERSION. */
SLFACE_C_API int slface_eaf_options_init(slface_eaf_options *opts, unsigned int version);

/* Writes the track as an ELAN 3.0 .eaf file linked to the track's video: the head-pose tiers
 * (HeadYaw, HeadPitch, HeadRoll, quantised as the options say), HeadMovement, the facial-state
 * tiers (Eyebrows, Eyes, MouthVertical, MouthHorizontal) when the track has states, and Blink.
 * The file is written atomically (a temporary file in the same folder, then a rename): on
 * failure no file is left behind and an existing one is unchanged.
 *   track     [in] must not be NULL.
 *   eaf_path  [in] the output file (UTF-8); its folder must exist. Must not be NULL.
 *   opts      [in] read during the call only; NULL = defaults (no overwrite).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (NULL, negative thresholds or duration),
 * SLFACE_E_VERSION, SLFACE_E_EXISTS (the file exists and opts->overwrite is 0), SLFACE_E_IO
 * (cannot write, e.g. the folder is missing), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_track_write_eaf(const slface_track *track, const char *eaf_path,
                                        const slface_eaf_options *opts);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SLFACE_SLFACE_H */
