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
 *    or the ..._options_init() function. The ABI only grows: a struct, function or value of
 *    this header never changes once released. Options that grow come as a new struct with a
 *    new name and new functions taking it (slface_analyzer_options2 and
 *    slface_analyzer_create2 beside slface_analyzer_options and slface_analyzer_create); the
 *    old ones keep their layout and accept exactly the versions they accepted, so a program
 *    built against an older header keeps working, even one that checks that a "future"
 *    version is refused.
 *  - Strings are NUL-terminated UTF-8; paths are UTF-8 (passed as bytes to the OS on POSIX).
 *    Counts and indices are size_t. Angles are degrees, coordinates are image pixels with x to
 *    the right and y downwards.
 *  - Thread safety: an slface_analyzer is used by one thread at a time (create one per thread);
 *    slface_track objects are immutable and may be read from several threads at once.
 *    slface_head_pose, slface_landmark_ensemble and slface_state_classifier objects are
 *    immutable after creation: several threads may use one at once. An slface_stream is used
 *    by one thread at a time, together with its analyzer. slface_last_error() is per thread.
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

/* ========================================================================================== */
/* Added in 0.2: the components on their own, the analyzer's grown options, streaming, the    */
/* points and features of a track, and the complete ELAN export.                              */

/* ------------------------------------------------------------------------------------------ */
/* The analyzer's options, version 2                                                          */

#define SLFACE_ANALYZER_OPTIONS2_VERSION 1

/* Options of slface_analyzer_create2(): those of slface_analyzer_options, then the choices of
 * the landmark method, the state models and the smoothing, and the whole-video analysis every
 * track of the analyzer gets (the head-pose direction tiers, the head movements, the blinks:
 * `slface annotate`'s options of the same names). Initialise with
 * SLFACE_ANALYZER_OPTIONS2_INIT or slface_analyzer_options2_init: the analysis fields hold the
 * library's defaults (not "0 = default"). */
typedef struct slface_analyzer_options2 {
    unsigned int version;             /* SLFACE_ANALYZER_OPTIONS2_VERSION */
    const char *shape_predictor_path; /* as in slface_analyzer_options */
    const char *models_dir;           /* as in slface_analyzer_options */
    const char *pose_method;          /* "pnp" or "svr"; NULL or "" = "pnp" */
    int smoothing;                    /* 1 = low-pass filter the angle tracks (default), 0 = off */
    int verify_interval;              /* as in slface_analyzer_options; -1 = default */
    int redetect_interval;            /* as in slface_analyzer_options; -1 = default */
    /* Where the 22 extended points come from: "ensemble" (per group of points, the method the
     * library's table picks), "lem" or "dlib"; NULL or "" = "ensemble". */
    const char *landmark_method;
    /* The facial-state models file (as slface train-states writes it); NULL or "" = the
     * states.txt of the models folder when it exists (else no states); "none" = no states. A
     * file given here that is missing is SLFACE_E_IO at creation. */
    const char *state_models;
    /* Frames of the states' median filter: an odd number >= 1 (1 = none), 0 = none, -1 =
     * default (5). */
    int median_window;
    /* The low-pass filter's cut-off in cycles per frame, 0 < c < 0.5; 0 = default (0.2). */
    double smoothing_cutoff;
    /* The HeadYaw, HeadPitch and HeadRoll tiers: each smoothed angle quantised into negative /
     * neutral / positive runs. All >= 0. */
    double yaw_threshold_deg;   /* |yaw| below this is "frontal" (10) */
    double pitch_threshold_deg; /* |pitch| below this is "level" (10) */
    double roll_threshold_deg;  /* |roll| below this is "upright" (8) */
    double hysteresis_deg;      /* a label changes only this far past a threshold (2) */
    double min_duration_ms;     /* shorter runs merge into their neighbours (200) */
    /* The HeadMovement tier. All >= 0; min_swings >= 1. */
    double nod_swing_deg;       /* a nod's pitch swings, peak to trough, at least this (5) */
    double shake_swing_deg;     /* a shake's yaw swings, peak to trough, at least this (5) */
    int min_swings;             /* alternating swings for a nod or a shake (2) */
    double tilt_threshold_deg;  /* roll held this far from the signer's own is a tilt (8) */
    double turn_threshold_deg;  /* yaw held this far from the signer's own is a turn (10) */
    double min_hold_ms;         /* a tilt or a turn lasts at least this (400) */
    /* The Blink tier: closures shorter than min_blink_ms are noise, longer than max_blink_ms
     * are "closed" (50, 500; 0 <= min <= max). */
    double min_blink_ms;
    double max_blink_ms;
} slface_analyzer_options2;

#define SLFACE_ANALYZER_OPTIONS2_INIT                                                                 \
    {                                                                                                 \
        SLFACE_ANALYZER_OPTIONS2_VERSION, NULL, NULL, NULL, 1, -1, -1, NULL, NULL, -1, 0.0, 10.0, 10.0, \
            8.0, 2.0, 200.0, 5.0, 5.0, 2, 8.0, 10.0, 400.0, 50.0, 500.0                                 \
    }

/* Fills *opts with the defaults, as SLFACE_ANALYZER_OPTIONS2_INIT does.
 *   opts     [out] must not be NULL. Untouched on failure.
 *   version  [in]  SLFACE_ANALYZER_OPTIONS2_VERSION (1).
 * Returns SLFACE_OK, SLFACE_E_INVALID_ARGUMENT (opts NULL) or SLFACE_E_VERSION. */
SLFACE_C_API int slface_analyzer_options2_init(slface_analyzer_options2 *opts, unsigned int version);

/* slface_analyzer_create with the options of version 2.
 *   out   [out] receives the new analyzer (free with slface_analyzer_destroy); must not be NULL.
 *               Untouched on failure.
 *   opts  [in]  read during the call only; NULL = all defaults (as slface_analyzer_create).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (out NULL, an unknown pose or landmark method, a
 * bad smoothing, interval, median window, cut-off or analysis value, naming it),
 * SLFACE_E_VERSION, SLFACE_E_IO (the state_models file is missing), SLFACE_E_MODEL (a model is
 * missing or malformed), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_analyzer_create2(slface_analyzer **out, const slface_analyzer_options2 *opts);

/* ------------------------------------------------------------------------------------------ */
/* Pixels                                                                                     */

/* The functions below that take an image take it as slface_analyze_image does: `data`, read
 * during the call only; `width`, `height` > 0 and at most SLFACE_MAX_IMAGE_PIXELS together;
 * `stride` >= width * bytes per pixel; `format` an slface_pixel_format value as an int. RGB
 * and RGBA images are converted to BGR, BGRA to BGR, GRAY8 is used as grey. Bad values are
 * SLFACE_E_INVALID_ARGUMENT with the message slface_analyze_image gives. */

/* ------------------------------------------------------------------------------------------ */
/* Head pose on its own                                                                       */

/* A head-pose estimator (wraps slface::HeadPoseEstimator): yaw and pitch by the chosen method,
 * roll from the eye line. Immutable: several threads may use one at once. */
typedef struct slface_head_pose slface_head_pose;

/* Makes an estimator.
 *   out         [out] receives it (free with slface_head_pose_destroy); must not be NULL.
 *                     Untouched on failure.
 *   method      [in]  "pnp" (cv::solvePnP against a 3D mean face) or "svr" (the paper's
 *                     regressions); NULL or "" = "pnp".
 *   model_path  [in]  the method's model file (pnp: a mean face, models/mean_face_68.txt;
 *                     svr: a "slface svr head pose v1" file); NULL or "" = the one in
 *                     models_dir.
 *   models_dir  [in]  the folder of libslface's models; NULL or "" = as slface_analyzer_options
 *                     says (the analyzer of the same models_dir and pose_method estimates the
 *                     same angles).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (out NULL, an unknown method), SLFACE_E_MODEL
 * (the model is missing or malformed), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_head_pose_create(slface_head_pose **out, const char *method, const char *model_path,
                                         const char *models_dir);

/* Frees an estimator. NULL is ignored. */
SLFACE_C_API void slface_head_pose_destroy(slface_head_pose *pose);

/* The method's name ("pnp", "svr"); NULL for NULL. Valid as long as the estimator. */
SLFACE_C_API const char *slface_head_pose_method(const slface_head_pose *pose);

/* The pose of one face, from its image and its 68 points (e.g. slface_face.shape, or points of
 * another landmark detector in dlib's order). Angles as in slface_face.
 *   pose      [in]  must not be NULL.
 *   data, width, height, stride, format  [in] the image the points were placed on (see
 *                   "Pixels"; svr looks at the skin colour, pnp only at the image's size).
 *   shape     [in]  SLFACE_SHAPE_POINT_COUNT points; must not be NULL.
 *   box       [in]  the face box (svr uses it); NULL = the bounding box of `shape`. Give the
 *                   box the points were found in (slface_face.box, slface_frame.box) to get
 *                   the angles of the analyzer.
 *   yaw, pitch, roll  [out] degrees; must not be NULL. Untouched on failure.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT, SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_head_pose_estimate(const slface_head_pose *pose, const uint8_t *data, int width,
                                           int height, size_t stride, int format, const slface_point *shape,
                                           const slface_box *box, double *yaw, double *pitch, double *roll);

/* ------------------------------------------------------------------------------------------ */
/* The landmark ensemble on its own                                                           */

/* Locates the 22 extended points (wraps slface::LandmarkEnsemble). Holds no model; immutable:
 * several threads may use one at once. */
typedef struct slface_landmark_ensemble slface_landmark_ensemble;

/* Who supplied one of the 22 points. Values are pinned (those of slface::PointSource). */
typedef enum slface_point_source {
    SLFACE_SOURCE_DLIB = 0, /* FaceLandmarks::derive_from_shape on dlib's 68 points */
    SLFACE_SOURCE_LEM = 1   /* the pixel-based Landmark Ensemble Method */
} slface_point_source;

/* Makes an ensemble.
 *   out     [out] receives it (free with slface_landmark_ensemble_destroy); must not be NULL.
 *                 Untouched on failure.
 *   method  [in]  "ensemble" (per group of points, the method the library's table picks),
 *                 "lem" (LEM wherever it measures a group, dlib's points elsewhere) or "dlib";
 *                 NULL or "" = "ensemble", the analyzer's default.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (out NULL, an unknown method), SLFACE_E_NOMEM,
 * SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_landmark_ensemble_create(slface_landmark_ensemble **out, const char *method);

/* Frees an ensemble. NULL is ignored. */
SLFACE_C_API void slface_landmark_ensemble_destroy(slface_landmark_ensemble *ensemble);

/* The method's name ("ensemble", "lem", "dlib"); NULL for NULL. Static storage. */
SLFACE_C_API const char *slface_landmark_ensemble_method(const slface_landmark_ensemble *ensemble);

/* The 22 extended points of one face (order: enum slface_extended_point), from its image and
 * its 68 points. The LEM stages look at the regions the 68 points outline (no face box is
 * needed); the mouth stage needs colour, so on a GRAY8 image LEM never measures the mouth.
 *   ensemble  [in]  must not be NULL.
 *   data, width, height, stride, format  [in] the image the points were placed on ("Pixels").
 *   shape     [in]  SLFACE_SHAPE_POINT_COUNT points in dlib's order; must not be NULL.
 *   extended  [out] SLFACE_EXTENDED_POINT_COUNT points, every one filled (a point LEM could
 *                   not measure holds dlib's); must not be NULL.
 *   source    [out] SLFACE_EXTENDED_POINT_COUNT slface_point_source values as int; may be NULL.
 * Both untouched on failure. The analyzer's slface_face.extended of a face equals this for
 * the same image and slface_face.shape, with the analyzer's landmark method.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT, SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_landmark_ensemble_locate(const slface_landmark_ensemble *ensemble, const uint8_t *data,
                                                 int width, int height, size_t stride, int format,
                                                 const slface_point *shape, slface_point *extended, int *source);

/* ------------------------------------------------------------------------------------------ */
/* Facial features                                                                            */

/* The number of geometric features (Luzardo et al. equations 9-20 and the inner-lip gap) this
 * header knows; slface_feature_count() is the running library's, which may be larger (features
 * are only appended: an index keeps its meaning). */
#define SLFACE_FEATURE_COUNT 19

/* The running library's number of features (>= SLFACE_FEATURE_COUNT of the header it was built
 * with). */
SLFACE_C_API size_t slface_feature_count(void);

/* The short stable name of feature `i` ("B0", "B1_0", ..., "E_1", "Mw", "M1".."M4", "Mi"; see
 * slface::FeatureIndex in <slface/features/features.hpp> for what each measures), or NULL when
 * i >= slface_feature_count(). Static storage. */
SLFACE_C_API const char *slface_feature_name(size_t i);

/* The features of one face from its 22 extended points and, optionally, its 68 points (the
 * inner-lip gap "Mi" needs dlib's inner lip; without `shape` it is unmeasured). The analyzer
 * computes a frame's features exactly so, from the frame's 22 points and 68 points.
 *   extended  [in]  SLFACE_EXTENDED_POINT_COUNT points; must not be NULL.
 *   shape     [in]  SLFACE_SHAPE_POINT_COUNT points, or NULL.
 *   values    [out] receives min(capacity, slface_feature_count()) values, NaN where a feature
 *                   is unmeasured (its inputs missing or degenerate: a zero mouth height, eye
 *                   corners on top of each other...). Must not be NULL when capacity > 0.
 *   capacity  [in]  the length of `values` (e.g. SLFACE_FEATURE_COUNT).
 *   count     [out] the number of values written; may be NULL.
 * Both untouched on failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_facial_features(const slface_point *extended, const slface_point *shape, double *values,
                                        size_t capacity, size_t *count);

/* ------------------------------------------------------------------------------------------ */
/* Facial states on their own                                                                 */

/* The facial-state models of a whole face (wraps slface::StateClassifier): the per-video
 * baseline, each element's PCA and classifier, the median filter. Immutable: several threads
 * may classify with one at once. */
typedef struct slface_state_classifier slface_state_classifier;

/* One frame's estimate for one element. */
typedef struct slface_state_prediction {
    int state;         /* the state's index in its label set, or -1 when unknown (no face, the
                          element not measured, or no model for it) */
    double confidence; /* in [0, 1]; 0 when unknown */
} slface_state_prediction;

/* Loads a models file.
 *   out   [out] receives the classifier (free with slface_state_classifier_destroy); must not
 *               be NULL. Untouched on failure.
 *   path  [in]  a models file (as slface train-states writes it); NULL or "" = the states.txt
 *               of the models folder ($SLFACE_MODELS_DIR, else the installed models), the file
 *               an analyzer with default options uses.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (out NULL), SLFACE_E_IO (the file is missing),
 * SLFACE_E_MODEL (malformed), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_state_classifier_load(slface_state_classifier **out, const char *path);

/* Frees a classifier. NULL is ignored. */
SLFACE_C_API void slface_state_classifier_destroy(slface_state_classifier *classifier);

/* Whether the classifier has a model for `element` (an slface_element): 1 or 0 (0 for NULL or
 * an element out of range). */
SLFACE_C_API int slface_state_classifier_has_element(const slface_state_classifier *classifier, int element);

/* The name of state `state` of `element` ("raised", "closed", ...; "unknown" for -1), or NULL
 * when the classifier has no model for the element or `state` is out of range. Static storage.
 * The names of a track made with the same models are the same (slface_track_state_name). */
SLFACE_C_API const char *slface_state_classifier_state_name(const slface_state_classifier *classifier, int element,
                                                            int state);

/* The states of one video's frames from their features, as the analyzer estimates them: the
 * baseline over the frames with a face, each element's model, the median filter over
 * `median_window` frames.
 *   classifier     [in]  must not be NULL.
 *   features       [in]  frames rows of `columns` values (row r at features + r * row_stride):
 *                        feature i of frame r in column i (slface_feature_name), NaN where
 *                        unmeasured. May be NULL when frames is 0.
 *   frames         [in]  the number of frames, in time order.
 *   columns        [in]  1 .. slface_feature_count(); features past `columns` are unmeasured.
 *   row_stride     [in]  doubles from one row's start to the next's, >= columns.
 *   has_face       [in]  frames values, 0 for a frame without a face (its features are not
 *                        read, it is left out of the baseline and stays unknown), else 1; NULL
 *                        = every frame has a face.
 *   median_window  [in]  an odd number >= 1 (1 = no filter), 0 = none, -1 = the classifier's
 *                        own (the models file's median window; 5 for a file without one).
 *   out            [out] frames * SLFACE_ELEMENT_COUNT predictions: out[r * SLFACE_ELEMENT_COUNT
 *                        + element]. Must not be NULL when frames > 0. Untouched on failure.
 * The rows of slface_track_features of a track, with has_face from slface_track_frame, give
 * that track's states (slface_track_state) when the models and the median window are the
 * analyzer's (slface_analyzer_options2.median_window, 5 by default).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (NULL, columns or row_stride out of range, a
 * bad median window), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_state_classifier_classify(const slface_state_classifier *classifier, const double *features,
                                                  size_t frames, size_t columns, size_t row_stride,
                                                  const uint8_t *has_face, int median_window,
                                                  slface_state_prediction *out);

/* ------------------------------------------------------------------------------------------ */
/* Streaming                                                                                  */

/* One video analysed frame by frame, from frames the caller decodes (a camera, a player,
 * another decoder): the analyzer's pipeline exactly as slface_analyze_video runs it (wraps
 * slface::FrameStream). Used by one thread at a time, with its analyzer, which must outlive it
 * and runs one stream at a time. */
typedef struct slface_stream slface_stream;

/* Starts a stream.
 *   analyzer    [in]  must not be NULL.
 *   media_path  [in]  the video the frames come from, for the EAF's media link
 *                     (slface_track_write_eaf links the .eaf to it); NULL or "" = none.
 *   fps         [in]  the nominal frame rate (the container's; slface_track_video_info gives it
 *                     back); it sets the end of the last frame (last time + 1000 / fps). 0 =
 *                     unknown: the last frame then lasts 40 ms, as in slface_analyze_video.
 *                     Must be finite and >= 0.
 *   container_frames [in] the container's frame count when known (OpenCV's
 *                     CAP_PROP_FRAME_COUNT: the stream's nb_frames, else its duration times
 *                     fps), else 0. Kept as slface_track_decode_info's container_frames (and
 *                     written to the EAF header): a stream that ends more than 5% (at least 3
 *                     frames) short of it is flagged ended_early. Must be >= 0.
 *   out         [out] receives the stream (free with slface_stream_destroy); must not be
 *                     NULL. Untouched on failure.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT, SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_stream_create(slface_analyzer *analyzer, const char *media_path, double fps,
                                      int64_t container_frames, slface_stream **out);

/* Frees a stream (and the frames it holds). NULL is ignored. */
SLFACE_C_API void slface_stream_destroy(slface_stream *stream);

/* Analyses the next frame.
 *   stream     [in] must not be NULL, not finished.
 *   data, width, height, stride, format  [in] the frame ("Pixels"). Every frame of one stream
 *                   should have the same size.
 *   time_ms    [in] when the frame is shown, in ms from the start of the video; finite and
 *                   greater than the previous frame's. For the results of slface_analyze_video
 *                   give the times its decoder gives: the frame's presentation time stamp
 *                   minus the stream's start time, in ms (OpenCV's CAP_PROP_POS_MSEC).
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (a bad image or time, a finished stream),
 * SLFACE_E_NOMEM, SLFACE_E_INTERNAL. A failed push adds no frame. */
SLFACE_C_API int slface_stream_push(slface_stream *stream, const uint8_t *data, int width, int height,
                                    size_t stride, int format, double time_ms);

/* Latency: the frames a pushed frame waits before its results are final, because the
 * smoothing of the angles looks ahead: the filter's half width, 5 frames with the default
 * smoothing (order 5: 11 taps), 0 with smoothing off. Frame i is final once frame i + latency
 * has been pushed, or at slface_stream_finish. (-1 for NULL.) */
SLFACE_C_API int slface_stream_latency(const slface_stream *stream);

/* The frames whose results are final so far, in order: a track of frames 0 ..
 * slface_track_frame_count - 1 with boxes, poses (smoothed too), points and features, and no
 * states yet (slface_track_state gives -1; states need the whole video). Owned by the stream:
 * valid until the next slface_stream_push, slface_stream_finish or slface_stream_destroy; read
 * it with the slface_track_... functions, never destroy it. NULL for NULL. */
SLFACE_C_API const slface_track *slface_stream_track(const slface_stream *stream);

/* Ends the stream: the last frames become final, then the whole-video steps run (the states
 * with the analyzer's models, the direction segments, the head movements, the blinks, with
 * the analyzer's options: slface::VideoAnalyzer::finish_track), and the result is the track
 * slface_analyze_video makes of the same frames.
 *   stream  [in]  must not be NULL, not finished, with at least one frame pushed.
 *   out     [out] receives the track, owned by the caller (free with slface_track_destroy);
 *                 must not be NULL. Untouched on failure.
 * After success the stream is finished: it takes no more frames. It is finished too after a
 * failure in the whole-video steps (NOMEM, INTERNAL), which take its frames without a copy;
 * slface_stream_track then gives an empty track. Returns SLFACE_OK;
 * SLFACE_E_INVALID_ARGUMENT (NULL, no frame, finished), SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_stream_finish(slface_stream *stream, slface_track **out);

/* ------------------------------------------------------------------------------------------ */
/* The points and features of a track                                                         */

/* The landmarks of frame `i`. Each out-pointer may be NULL when that value is not wanted.
 *   track     [in]  must not be NULL.
 *   i         [in]  0 .. slface_track_frame_count(track) - 1.
 *   shape     [out] SLFACE_SHAPE_POINT_COUNT points: dlib's 68.
 *   extended  [out] SLFACE_EXTENDED_POINT_COUNT points: the 22 of the analyzer's landmark method.
 *   source    [out] SLFACE_EXTENDED_POINT_COUNT slface_point_source values as int.
 *   has_face  [out] 1 when the frame has a face (and so points), else 0.
 * Without a face the points are all zero and the sources SLFACE_SOURCE_DLIB. All untouched on
 * failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_points(const slface_track *track, size_t i, slface_point *shape, slface_point *extended,
                                     int *source, int *has_face);

/* The geometric features of frame `i`, before the per-video baseline, as
 * slface_facial_features computes them from the frame's points (NaN where unmeasured; all NaN
 * without a face). Since 0.3, in a frame with a covered region (slface_track_visibility), that
 * region's features are unmeasured (NaN), and a covered eye's openness is the other eye's.
 *   track     [in]  must not be NULL.
 *   i         [in]  0 .. slface_track_frame_count(track) - 1.
 *   values    [out] min(capacity, slface_feature_count()) values; must not be NULL when
 *                   capacity > 0.
 *   capacity  [in]  the length of `values`.
 *   count     [out] the number written; may be NULL.
 * Both untouched on failure. Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_features(const slface_track *track, size_t i, double *values, size_t capacity,
                                       size_t *count);

/* ------------------------------------------------------------------------------------------ */
/* The complete ELAN export                                                                   */

#define SLFACE_EAF_OPTIONS2_VERSION 1

/* Options of slface_track_write_eaf2(): where the tiers go, as `slface annotate` writes them.
 * What the tiers hold is the track's: its whole-video analysis was made with the analyzer's
 * options (slface_analyzer_options2), so the export maps it and computes nothing. */
typedef struct slface_eaf_options2 {
    unsigned int version;       /* SLFACE_EAF_OPTIONS2_VERSION */
    /* 1 = replace existing output files (the .eaf, or the merge's output when it is another
     * file than merge_into, and the time-series pair); 0 = fail with SLFACE_E_EXISTS. */
    int overwrite;
    /* 1 = also write <name>_timeseries.csv (the smoothed angles and the features ELAN's
     * time-series viewer shows) and <name>_tsconf.xml beside <name>.eaf, linked from it, as
     * `slface annotate` does (default); 0 = the .eaf alone. */
    int time_series;
    /* NULL or "" = write a new document. Else an existing .eaf: the tiers are added to a copy
     * of it, keeping everything it has, written to eaf_path (slface::merge_eaf). eaf_path may
     * be the same file: merged in place, the original kept as <file>.bak (or .bak.1, ...). */
    const char *merge_into;
    /* With merge_into: 1 = replace tiers an earlier libslface run wrote and nobody edited since;
     * 0 = a tier name the file already has is SLFACE_E_EXISTS (default). */
    int replace_ours;
} slface_eaf_options2;

#define SLFACE_EAF_OPTIONS2_INIT { SLFACE_EAF_OPTIONS2_VERSION, 0, 1, NULL, 0 }

/* Fills *opts with the defaults, as SLFACE_EAF_OPTIONS2_INIT does.
 *   opts     [out] must not be NULL. Untouched on failure.
 *   version  [in]  SLFACE_EAF_OPTIONS2_VERSION (1).
 * Returns SLFACE_OK, SLFACE_E_INVALID_ARGUMENT or SLFACE_E_VERSION. */
SLFACE_C_API int slface_eaf_options2_init(slface_eaf_options2 *opts, unsigned int version);

/* Writes the track as ELAN tiers, as `slface annotate VIDEO -o eaf_path` does with the same
 * options: HeadYaw, HeadPitch, HeadRoll, HeadMovement, the facial-state tiers when the track
 * has states, Blink and (since 0.3) Occlusion (the track's own analysis, as its analyzer made it), with the
 * time-series pair linked (time_series), into a new file or merged into merge_into. Every check comes before anything is written (an existing output
 * without overwrite, a merge the file would refuse); the files are written atomically, the
 * time series first: when the .eaf then fails, the time-series files written are removed.
 *   track     [in] must not be NULL.
 *   eaf_path  [in] the output file (UTF-8); its folder must exist. Must not be NULL.
 *   opts      [in] read during the call only; NULL = defaults.
 * Returns SLFACE_OK; SLFACE_E_INVALID_ARGUMENT (NULL), SLFACE_E_VERSION, SLFACE_E_EXISTS (an output exists and overwrite
 * is 0; a tier of the merge_into file clashes), SLFACE_E_IO (cannot read or write, e.g. the
 * folder or the merge_into file is missing), SLFACE_E_DECODE (merge_into is not an EAF file),
 * SLFACE_E_NOMEM, SLFACE_E_INTERNAL. */
SLFACE_C_API int slface_track_write_eaf2(const slface_track *track, const char *eaf_path,
                                         const slface_eaf_options2 *opts);

/* ========================================================================================== */
/* Added in 0.3: how far each frame can be trusted: how the face was found, the pose's        */
/* confidence, what of the face was seen, and the Occlusion tier.                             */

/* How the tracker found the face of a frame (slface::TrackSource). Values are pinned. */
typedef enum slface_face_source {
    SLFACE_FACE_SOURCE_NONE = 0,     /* no face in the frame */
    SLFACE_FACE_SOURCE_DETECTED = 1, /* the face detector found it */
    SLFACE_FACE_SOURCE_TRACKED = 2,  /* followed from the previous frame's landmarks */
    SLFACE_FACE_SOURCE_HELD = 3,     /* kept through an occlusion (a hand in front of the face) */
    SLFACE_FACE_SOURCE_PROFILE = 4   /* only the profile detector saw it (a far head turn) */
} slface_face_source;

/* The regions whose visibility a frame reports (slface::FaceRegion), the order of
 * slface_track_visibility's values. "Left" and "right" are the sides of the image (the left eye
 * is the one a viewer sees on the left: the signer's right eye). Values are pinned. */
typedef enum slface_region {
    SLFACE_REGION_MOUTH = 0,
    SLFACE_REGION_LEFT_EYE = 1,
    SLFACE_REGION_RIGHT_EYE = 2,
    SLFACE_REGION_LEFT_BROW = 3,
    SLFACE_REGION_RIGHT_BROW = 4,
    SLFACE_REGION_FACE = 5,
    SLFACE_REGION_COUNT = 6
} slface_region;

/* A region is covered when its visible probability is below this (and its states, the eye's
 * with both eyes covered, are then unknown: slface_track_state gives -1). */
#define SLFACE_COVERED_BELOW 0.5f

/* A pose whose confidence is below this is flagged: estimated from points placed under a hand,
 * or approximated in a far turn; it is kept out of the smoothing and the head movements. */
#define SLFACE_POSE_TRUSTED 0.5

/* How the face of frame `i` was found.
 *   track   [in]  must not be NULL.
 *   i       [in]  0 .. slface_track_frame_count(track) - 1.
 *   source  [out] an slface_face_source (SLFACE_FACE_SOURCE_NONE without a face); must not be
 *                 NULL. Untouched on failure.
 * Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_face_source(const slface_track *track, size_t i, int *source);

/* How far the head pose of frame `i` (slface_frame's yaw, pitch, roll) can be trusted.
 *   track       [in]  must not be NULL.
 *   i           [in]  0 .. slface_track_frame_count(track) - 1.
 *   confidence  [out] in [0, 1]; below SLFACE_POSE_TRUSTED the pose is flagged; 0 without a
 *                     pose. Must not be NULL. Untouched on failure.
 * Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_pose_confidence(const slface_track *track, size_t i, double *confidence);

/* What of the face was seen in frame `i`: per slface_region, the probability that the region is
 * visible (covered below SLFACE_COVERED_BELOW).
 *   track    [in]  must not be NULL.
 *   i        [in]  0 .. slface_track_frame_count(track) - 1.
 *   visible  [out] SLFACE_REGION_COUNT values in slface_region order; all NaN when the frame has
 *                  no visibility (no face, or no landmarks fitted: a far turn), as
 *                  slface_track_features writes NaN for what was not measured. Must not be
 *                  NULL. Untouched on failure.
 *   has      [out] 1 when the frame has a visibility, else 0; may be NULL.
 * Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT (a frame without visibility is not a failure). */
SLFACE_C_API int slface_track_visibility(const slface_track *track, size_t i, float *visible, int *has);

/* A labelled time span of a track (an annotation of one of its tiers). */
typedef struct slface_segment {
    double start_ms;   /* the first frame's time */
    double end_ms;     /* the next frame's time (the last frame: the track's duration) */
    const char *value; /* UTF-8, owned by the track: valid until slface_track_destroy */
} slface_segment;

/* The number of segments of the track's Occlusion tier (runs of frames in which the same parts
 * of the face are covered); 0 for NULL, and 0 in a stream's partial track (they come with
 * slface_stream_finish). */
SLFACE_C_API size_t slface_track_occlusion_count(const slface_track *track);

/* Segment `k` of the track's Occlusion tier, in time order, as slface_track_write_eaf2 writes
 * it; its value is one of slface_occlusion_vocabulary's ("mouth", "left eye", "eyes + brows",
 * "face", ...).
 *   track  [in]  must not be NULL.
 *   k      [in]  0 .. slface_track_occlusion_count(track) - 1.
 *   out    [out] must not be NULL. Untouched on failure.
 * Returns SLFACE_OK or SLFACE_E_INVALID_ARGUMENT. */
SLFACE_C_API int slface_track_occlusion(const slface_track *track, size_t k, slface_segment *out);

/* Value `k` of the Occlusion tier's controlled vocabulary (32 values: "face", then what is
 * covered of mouth, eyes and brows joined with " + "), or NULL when k is past the last. Static
 * storage: never free it. */
SLFACE_C_API const char *slface_occlusion_vocabulary(size_t k);

/* ------------------------------------------------------------------------------------------ */
/* The analyzer's options, version 3                                                          */

#define SLFACE_ANALYZER_OPTIONS3_VERSION 1

/* Options of slface_analyzer_create3(): the fields of slface_analyzer_options2, with the same
 * names, meanings and defaults, then how a video is run (`slface annotate`'s --assume-visible,
 * --threads, --max-frames and --spill-dir). Initialise with SLFACE_ANALYZER_OPTIONS3_INIT or
 * slface_analyzer_options3_init. */
typedef struct slface_analyzer_options3 {
    unsigned int version;             /* SLFACE_ANALYZER_OPTIONS3_VERSION */
    const char *shape_predictor_path; /* the fields of slface_analyzer_options2, in its order */
    const char *models_dir;
    const char *pose_method;
    int smoothing;
    int verify_interval;
    int redetect_interval;
    const char *landmark_method;
    const char *state_models;
    int median_window;
    double smoothing_cutoff;
    double yaw_threshold_deg;
    double pitch_threshold_deg;
    double roll_threshold_deg;
    double hysteresis_deg;
    double min_duration_ms;
    double nod_swing_deg;
    double shake_swing_deg;
    int min_swings;
    double tilt_threshold_deg;
    double turn_threshold_deg;
    double min_hold_ms;
    double min_blink_ms;
    double max_blink_ms;
    /* 1 = look for what covers the face (a hand over the mouth, an eye, a brow; default): a
     * covered element's state is unknown and the Occlusion tier says what is covered. 0 = every
     * region counts as visible in every frame (slface_track_visibility all 1, no Occlusion
     * segments, a pose confidence of 1 wherever 68 points were fitted), so states are
     * classified also under a hand: for video where nothing passes in front of the face. */
    int detect_occlusion;
    /* Threads per video (slface_analyze_video and streams): 0 = automatic (default: 2 on a
     * machine with 2 cores or more), 1 = all on the caller's thread. The results are the same
     * whatever the value. Must be >= 0. */
    int threads;
    /* slface_analyze_video analyses at most this many frames of the video; 0 = all (default).
     * Must be >= 0. (A stream takes the frames it is given.) */
    int64_t max_frames;
    /* A track keeps this many frames' records in memory; a longer video's go to a temporary
     * file in spill_dir (about 1.2 KB a frame, unlinked at once). 0 = all in memory, -1 =
     * default (16384 frames, about 11 minutes at 25 frames per second). */
    int64_t spill_after_frames;
    /* The folder of that temporary file; NULL or "" = $TMPDIR, else /tmp. */
    const char *spill_dir;
} slface_analyzer_options3;

#define SLFACE_ANALYZER_OPTIONS3_INIT                                                                 \
    {                                                                                                 \
        SLFACE_ANALYZER_OPTIONS3_VERSION, NULL, NULL, NULL, 1, -1, -1, NULL, NULL, -1, 0.0, 10.0, 10.0, \
            8.0, 2.0, 200.0, 5.0, 5.0, 2, 8.0, 10.0, 400.0, 50.0, 500.0, 1, 0, 0, -1, NULL             \
    }

/* Fills *opts with the defaults, as SLFACE_ANALYZER_OPTIONS3_INIT does.
 *   opts     [out] must not be NULL. Untouched on failure.
 *   version  [in]  SLFACE_ANALYZER_OPTIONS3_VERSION (1).
 * Returns SLFACE_OK, SLFACE_E_INVALID_ARGUMENT (opts NULL) or SLFACE_E_VERSION. */
SLFACE_C_API int slface_analyzer_options3_init(slface_analyzer_options3 *opts, unsigned int version);

/* slface_analyzer_create2 with the options of version 3.
 *   out   [out] receives the new analyzer (free with slface_analyzer_destroy); must not be NULL.
 *               Untouched on failure.
 *   opts  [in]  read during the call only; NULL = all defaults (as slface_analyzer_create).
 * Returns what slface_analyzer_create2 returns, and SLFACE_E_INVALID_ARGUMENT also for a
 * detect_occlusion other than 0 or 1, a negative threads or max_frames, or a spill_after_frames
 * below -1, naming it. */
SLFACE_C_API int slface_analyzer_create3(slface_analyzer **out, const slface_analyzer_options3 *opts);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SLFACE_SLFACE_H */
