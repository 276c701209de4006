/*
 * The C ABI's components on their own, from plain C99 (built with -std=c99 -Wall -Wextra
 * -pedantic -Werror): slface_head_pose, slface_landmark_ensemble, slface_facial_features,
 * slface_state_classifier, slface_stream, the track's points and features, the analyzer's
 * options 2 and slface_track_write_eaf2; (0.3) the face source, pose confidence, visibility and
 * Occlusion tier of a track, and the analyzer's options 3. Each component, given what the full pipeline gave it, must give
 * the pipeline's numbers: exactly, since it is the same code on the same input.
 *
 * Prints one line per check and a closing "N passed, M failed"; exits nonzero on any failure.
 *
 * Inputs (made by the fixtures of tests/CMakeLists.txt with tests/tools/to_ppm.cpp):
 *   SLFACE_TEST_BINARY_DIR/fixtures/photos/NAME.ppm  photos of .cache/media as binary PPM;
 *   SLFACE_TEST_BINARY_DIR/fixtures/cap13_60.ppm     the first 60 frames of cap13_edit2.mp4 as
 *       OpenCV decodes them, one PPM after the other, with cap13_60.ppm.times (the frame rate,
 *       then each frame's time in ms as slface::VideoReader takes it).
 * Outputs go to SLFACE_TEST_BINARY_DIR/scratch/capi_components (emptied of what it makes).
 */
#define _POSIX_C_SOURCE 200809L

#include <slface/slface.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#ifndef SLFACE_TEST_BINARY_DIR
#define SLFACE_TEST_BINARY_DIR "."
#endif
#ifndef SLFACE_TEST_MEDIA_DIR
#define SLFACE_TEST_MEDIA_DIR "."
#endif

#define VIDEO_FRAMES 60

/* ------------------------------------------------------------------------------ the harness */

static int passed = 0;
static int failed = 0;

static void check_at(int ok, const char *what, const char *file, int line) {
    if (ok) {
        ++passed;
        printf("ok     %s\n", what);
    } else {
        ++failed;
        printf("FAILED %s  (%s:%d; last error: \"%s\")\n", what, file, line, slface_last_error());
    }
    fflush(stdout);
}
#define CHECK(cond, what) check_at((cond) ? 1 : 0, (what), __FILE__, __LINE__)

static void check_status_at(int got, int want, const char *what, const char *file, int line) {
    char text[512];
    snprintf(text, sizeof text, "%s -> %s%s%s", what, slface_status_name(want), got == want ? "" : " (got ",
             got == want ? "" : slface_status_name(got));
    if (got != want) strncat(text, ")", sizeof text - strlen(text) - 1);
    check_at(got == want, text, file, line);
}
#define CHECK_STATUS(call, want, what)                                \
    do {                                                              \
        int status_;                                                  \
        slface_clear_error();                                         \
        status_ = (call);                                             \
        check_status_at(status_, (want), (what), __FILE__, __LINE__); \
    } while (0)
/* The message of the failure just checked names `word`. */
#define CHECK_NAMES(word, what) CHECK(strstr(slface_last_error(), (word)) != NULL, what ": the message names " word)

/* ---------------------------------------------------------------------------------- helpers */

struct image {
    unsigned char *rgb;
    int width, height;
};

/* The next binary PPM (P6, maxval 255) of `f`; 0 at its end. */
static int read_ppm(FILE *f, struct image *im) {
    char magic[3] = {0, 0, 0};
    int w = 0, h = 0, maxval = 0;
    size_t size;
    im->rgb = NULL;
    if (fscanf(f, "%2s %d %d %d", magic, &w, &h, &maxval) != 4 || strcmp(magic, "P6") != 0 || maxval != 255 ||
        w <= 0 || h <= 0)
        return 0;
    fgetc(f);
    size = (size_t)w * (size_t)h * 3;
    im->rgb = (unsigned char *)malloc(size);
    if (!im->rgb || fread(im->rgb, 1, size, f) != size) {
        free(im->rgb);
        im->rgb = NULL;
        return 0;
    }
    im->width = w;
    im->height = h;
    return 1;
}

static int load_ppm(const char *path, struct image *im) {
    FILE *f = fopen(path, "rb");
    int ok;
    if (!f) return 0;
    ok = read_ppm(f, im);
    fclose(f);
    return ok;
}

static int file_exists(const char *path) {
    struct stat st;
    return stat(path, &st) == 0;
}

static int same_points(const slface_point *a, const slface_point *b, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (a[i].x != b[i].x || a[i].y != b[i].y) return 0;
    return 1;
}

/* Equal, NaN included. */
static int same_values(const double *a, const double *b, size_t n) {
    size_t i;
    for (i = 0; i < n; ++i)
        if (!((isnan(a[i]) && isnan(b[i])) || a[i] == b[i])) return 0;
    return 1;
}

static int write_text(const char *path, const char *text) {
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    fputs(text, f);
    return fclose(f) == 0;
}

/* Whether the file contains `needle` (in its first 1 MB). */
static int file_contains(const char *path, const char *needle) {
    static char text[1 << 20];
    FILE *f = fopen(path, "rb");
    size_t n;
    if (!f) return 0;
    n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
    return strstr(text, needle) != NULL;
}

/* ------------------------------------------------------------------------------------ tests */

static void test_errors(void) {
    slface_head_pose *pose = (slface_head_pose *)&passed;
    slface_landmark_ensemble *ensemble = (slface_landmark_ensemble *)&passed;
    slface_state_classifier *classifier = (slface_state_classifier *)&passed;
    slface_analyzer *analyzer = (slface_analyzer *)&passed;
    slface_analyzer_options2 opts = SLFACE_ANALYZER_OPTIONS2_INIT, from_init;
    slface_eaf_options2 eaf = SLFACE_EAF_OPTIONS2_INIT, eaf_from_init;
    slface_point points[SLFACE_EXTENDED_POINT_COUNT];
    double values[SLFACE_FEATURE_COUNT];
    size_t count = 777;

    memset(points, 0, sizeof points);
    CHECK_STATUS(slface_head_pose_create(NULL, NULL, NULL, NULL), SLFACE_E_INVALID_ARGUMENT, "head_pose_create(out NULL)");
    CHECK_STATUS(slface_head_pose_create(&pose, "nope", NULL, NULL), SLFACE_E_INVALID_ARGUMENT,
                 "head_pose_create(method \"nope\")");
    CHECK_NAMES("nope", "head_pose_create(method \"nope\")");
    CHECK_STATUS(slface_head_pose_create(&pose, "pnp", "/nonexistent/mean_face.txt", NULL), SLFACE_E_MODEL,
                 "head_pose_create(missing model file)");
    CHECK(pose == (slface_head_pose *)&passed, "failed head_pose_create calls leave *out untouched");
    CHECK_STATUS(slface_landmark_ensemble_create(&ensemble, "clm"), SLFACE_E_INVALID_ARGUMENT,
                 "landmark_ensemble_create(method \"clm\")");
    CHECK_NAMES("ensemble", "landmark_ensemble_create(\"clm\")");
    CHECK(ensemble == (slface_landmark_ensemble *)&passed, "landmark_ensemble_create leaves *out untouched");
    CHECK_STATUS(slface_state_classifier_load(&classifier, "/nonexistent/states.txt"), SLFACE_E_IO,
                 "state_classifier_load(missing file)");
    CHECK(classifier == (slface_state_classifier *)&passed, "state_classifier_load leaves *out untouched");
    CHECK_STATUS(slface_state_classifier_load(NULL, NULL), SLFACE_E_INVALID_ARGUMENT, "state_classifier_load(out NULL)");

    CHECK(slface_feature_count() == SLFACE_FEATURE_COUNT, "slface_feature_count() == SLFACE_FEATURE_COUNT");
    CHECK(slface_feature_name(0) && strcmp(slface_feature_name(0), "B0") == 0 &&
              strcmp(slface_feature_name(SLFACE_FEATURE_COUNT - 1), "Mi") == 0,
          "feature names: B0 first, Mi last");
    CHECK(slface_feature_name(SLFACE_FEATURE_COUNT) == NULL, "feature_name(count) is NULL");
    CHECK_STATUS(slface_facial_features(NULL, NULL, values, SLFACE_FEATURE_COUNT, &count), SLFACE_E_INVALID_ARGUMENT,
                 "facial_features(extended NULL)");
    CHECK_STATUS(slface_facial_features(points, NULL, NULL, 3, &count), SLFACE_E_INVALID_ARGUMENT,
                 "facial_features(values NULL, capacity 3)");
    CHECK(count == 777, "failed facial_features calls leave *count untouched");
    CHECK_STATUS(slface_facial_features(points, NULL, values, 4, &count), SLFACE_OK,
                 "facial_features(22 points at the origin, capacity 4)");
    CHECK(count == 4 && isnan(values[0]) && isnan(values[3]), "degenerate points: 4 values written, all NaN");

    /* Options 2. */
    memset(&from_init, 0x5A, sizeof from_init);
    CHECK_STATUS(slface_analyzer_options2_init(&from_init, SLFACE_ANALYZER_OPTIONS2_VERSION), SLFACE_OK,
                 "analyzer_options2_init");
    CHECK(from_init.version == opts.version && from_init.shape_predictor_path == NULL && from_init.models_dir == NULL &&
              from_init.pose_method == NULL && from_init.landmark_method == NULL && from_init.state_models == NULL &&
              from_init.median_window == -1 && from_init.smoothing == 1 && from_init.verify_interval == -1 &&
              from_init.redetect_interval == -1 && from_init.smoothing_cutoff == 0.0,
          "analyzer_options2_init gives what SLFACE_ANALYZER_OPTIONS2_INIT gives");
    CHECK(from_init.yaw_threshold_deg == opts.yaw_threshold_deg && from_init.pitch_threshold_deg == opts.pitch_threshold_deg &&
              from_init.roll_threshold_deg == opts.roll_threshold_deg && from_init.hysteresis_deg == opts.hysteresis_deg &&
              from_init.min_duration_ms == opts.min_duration_ms && from_init.nod_swing_deg == opts.nod_swing_deg &&
              from_init.shake_swing_deg == opts.shake_swing_deg && from_init.min_swings == opts.min_swings &&
              from_init.tilt_threshold_deg == opts.tilt_threshold_deg &&
              from_init.turn_threshold_deg == opts.turn_threshold_deg && from_init.min_hold_ms == opts.min_hold_ms &&
              from_init.min_blink_ms == opts.min_blink_ms && from_init.max_blink_ms == opts.max_blink_ms,
          "analyzer_options2_init's analysis defaults (the C++ ones) are SLFACE_ANALYZER_OPTIONS2_INIT's");
    CHECK_STATUS(slface_analyzer_options2_init(&from_init, 2), SLFACE_E_VERSION, "analyzer_options2_init(version 2)");
    opts.landmark_method = "clmtrackr";
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT,
                 "analyzer_create2(landmark_method \"clmtrackr\")");
    CHECK_NAMES("clmtrackr", "analyzer_create2(landmark_method)");
    opts.landmark_method = NULL;
    opts.median_window = 4;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create2(median_window 4)");
    CHECK_NAMES("median_window", "analyzer_create2(median_window 4)");
    opts.median_window = -1;
    opts.smoothing_cutoff = 0.7;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT,
                 "analyzer_create2(smoothing_cutoff 0.7)");
    opts.smoothing_cutoff = 0.0;
    opts.min_swings = 0;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create2(min_swings 0)");
    CHECK_NAMES("min_swings", "analyzer_create2(min_swings 0)");
    opts.min_swings = 2;
    opts.min_blink_ms = 600;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT,
                 "analyzer_create2(min_blink_ms > max_blink_ms)");
    opts.min_blink_ms = 50;
    opts.hysteresis_deg = -1;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create2(hysteresis -1)");
    CHECK_NAMES("hysteresis_deg", "analyzer_create2(hysteresis -1)");
    opts.hysteresis_deg = 2;
    opts.state_models = "/nonexistent/states.txt";
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_IO, "analyzer_create2(missing state models)");
    opts.state_models = NULL;
    opts.version = 2;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_E_VERSION, "analyzer_create2(version 2)");
    CHECK(analyzer == (slface_analyzer *)&passed, "failed analyzer_create2 calls leave *out untouched");

    CHECK_STATUS(slface_eaf_options2_init(&eaf_from_init, SLFACE_EAF_OPTIONS2_VERSION), SLFACE_OK, "eaf_options2_init");
    CHECK(eaf_from_init.version == eaf.version && eaf_from_init.time_series == 1 && eaf.time_series == 1 &&
              eaf_from_init.merge_into == NULL && eaf_from_init.overwrite == 0 && eaf_from_init.replace_ours == 0,
          "eaf_options2_init gives what SLFACE_EAF_OPTIONS2_INIT gives");
    CHECK_STATUS(slface_eaf_options2_init(NULL, 1), SLFACE_E_INVALID_ARGUMENT, "eaf_options2_init(NULL)");

    CHECK_STATUS(slface_stream_create(NULL, NULL, 25.0, 0, NULL), SLFACE_E_INVALID_ARGUMENT, "stream_create(NULL)");
    CHECK(slface_stream_latency(NULL) == -1 && slface_stream_track(NULL) == NULL, "stream_latency/track(NULL)");
    slface_head_pose_destroy(NULL);
    slface_landmark_ensemble_destroy(NULL);
    slface_state_classifier_destroy(NULL);
    slface_stream_destroy(NULL);
    CHECK(1, "the new destroy functions accept NULL");
}

/* One photo through the analyzer, then each of its faces through the components alone. */
static void check_photo(slface_analyzer *analyzer, const slface_head_pose *pose, const slface_landmark_ensemble *ensemble,
                        const char *name, const struct image *im) {
    const slface_face *faces = NULL;
    size_t count = 0, i;
    int pose_same = 1, pose_same_nobox = 1, points_same = 1, sources_ok = 1, features_ok = 1;
    char text[256];
    const size_t stride = (size_t)im->width * 3;

    snprintf(text, sizeof text, "%s: analyze_image finds a face", name);
    CHECK(slface_analyze_image(analyzer, im->rgb, im->width, im->height, stride, SLFACE_PIXEL_RGB24, &faces, &count) ==
                  SLFACE_OK &&
              count >= 1,
          text);
    for (i = 0; i < count; ++i) {
        const slface_face *f = &faces[i];
        double yaw = 0, pitch = 0, roll = 0, with_shape[SLFACE_FEATURE_COUNT], without[SLFACE_FEATURE_COUNT];
        slface_point extended[SLFACE_EXTENDED_POINT_COUNT];
        int source[SLFACE_EXTENDED_POINT_COUNT], k;
        size_t n = 0;
        if (slface_head_pose_estimate(pose, im->rgb, im->width, im->height, stride, SLFACE_PIXEL_RGB24, f->shape,
                                      &f->box, &yaw, &pitch, &roll) != SLFACE_OK ||
            yaw != f->yaw || pitch != f->pitch || roll != f->roll) {
            printf("       face %lu: head_pose %.6f %.6f %.6f, analyzer %.6f %.6f %.6f\n", (unsigned long)i, yaw, pitch,
                   roll, f->yaw, f->pitch, f->roll);
            pose_same = 0;
        }
        if (slface_head_pose_estimate(pose, im->rgb, im->width, im->height, stride, SLFACE_PIXEL_RGB24, f->shape, NULL,
                                      &yaw, &pitch, &roll) != SLFACE_OK ||
            (strcmp(slface_head_pose_method(pose), "pnp") == 0 && (yaw != f->yaw || pitch != f->pitch)))
            pose_same_nobox = 0;
        if (slface_landmark_ensemble_locate(ensemble, im->rgb, im->width, im->height, stride, SLFACE_PIXEL_RGB24,
                                            f->shape, extended, source) != SLFACE_OK ||
            !same_points(extended, f->extended, SLFACE_EXTENDED_POINT_COUNT))
            points_same = 0;
        for (k = 0; k < SLFACE_EXTENDED_POINT_COUNT; ++k)
            if (source[k] != SLFACE_SOURCE_DLIB && source[k] != SLFACE_SOURCE_LEM) sources_ok = 0;
        /* Without the 68 points only the inner-lip gap (the last feature) is lost. */
        if (slface_facial_features(f->extended, f->shape, with_shape, SLFACE_FEATURE_COUNT, &n) != SLFACE_OK ||
            n != SLFACE_FEATURE_COUNT ||
            slface_facial_features(f->extended, NULL, without, SLFACE_FEATURE_COUNT, &n) != SLFACE_OK ||
            !same_values(with_shape, without, SLFACE_FEATURE_COUNT - 1) || !isnan(without[SLFACE_FEATURE_COUNT - 1]) ||
            isnan(with_shape[0]) || isnan(with_shape[11]))
            features_ok = 0;
    }
    snprintf(text, sizeof text, "%s: head_pose(%s) from each face's pixels, 68 points and box gives the analyzer's angles",
             name, slface_head_pose_method(pose));
    CHECK(count >= 1 && pose_same, text);
    snprintf(text, sizeof text, "%s: head_pose(%s) without the box: yaw and pitch as well for pnp", name,
             slface_head_pose_method(pose));
    CHECK(count >= 1 && pose_same_nobox, text);
    snprintf(text, sizeof text, "%s: landmark_ensemble(%s) gives the analyzer's 22 points", name,
             slface_landmark_ensemble_method(ensemble));
    CHECK(count >= 1 && points_same && sources_ok, text);
    snprintf(text, sizeof text, "%s: facial_features: measured, and without the 68 points only Mi is lost", name);
    CHECK(count >= 1 && features_ok, text);
}

static void test_photos(void) {
    static const char *const names[] = {"audrey", "SeanConnery", "cage", "obama4_crop", "franck_01829", "joconde"};
    slface_analyzer *plain = NULL, *paper = NULL;
    slface_head_pose *pnp = NULL, *svr = NULL;
    slface_landmark_ensemble *ensemble = NULL, *lem = NULL;
    slface_analyzer_options2 opts = SLFACE_ANALYZER_OPTIONS2_INIT;
    size_t i;

    CHECK_STATUS(slface_analyzer_create2(&plain, NULL), SLFACE_OK, "analyzer_create2(defaults)");
    opts.pose_method = "svr";
    opts.landmark_method = "lem";
    CHECK_STATUS(slface_analyzer_create2(&paper, &opts), SLFACE_OK, "analyzer_create2(pose svr, landmarks lem)");
    CHECK_STATUS(slface_head_pose_create(&pnp, NULL, NULL, NULL), SLFACE_OK, "head_pose_create(default: pnp)");
    CHECK_STATUS(slface_head_pose_create(&svr, "svr", NULL, NULL), SLFACE_OK, "head_pose_create(svr)");
    CHECK_STATUS(slface_landmark_ensemble_create(&ensemble, NULL), SLFACE_OK, "landmark_ensemble_create(default)");
    CHECK_STATUS(slface_landmark_ensemble_create(&lem, "lem"), SLFACE_OK, "landmark_ensemble_create(lem)");
    CHECK(pnp && strcmp(slface_head_pose_method(pnp), "pnp") == 0 && ensemble &&
              strcmp(slface_landmark_ensemble_method(ensemble), "ensemble") == 0,
          "the defaults are pnp and ensemble, as the analyzer's");
    if (!plain || !paper || !pnp || !svr || !ensemble || !lem) goto done;

    for (i = 0; i < sizeof names / sizeof names[0]; ++i) {
        char path[1024];
        struct image im;
        snprintf(path, sizeof path, "%s/fixtures/photos/%s.ppm", SLFACE_TEST_BINARY_DIR, names[i]);
        if (!load_ppm(path, &im)) {
            CHECK(0, "a photo fixture is readable");
            printf("       (looked for %s)\n", path);
            continue;
        }
        check_photo(plain, pnp, ensemble, names[i], &im);
        check_photo(paper, svr, lem, names[i], &im);
        /* Bad input to the components: the messages of slface_analyze_image. */
        if (i == 0) {
            double yaw = 7, pitch = 7, roll = 7;
            slface_point shape[SLFACE_SHAPE_POINT_COUNT];
            memset(shape, 0, sizeof shape);
            CHECK_STATUS(slface_head_pose_estimate(pnp, im.rgb, im.width, im.height, 3, SLFACE_PIXEL_RGB24, shape, NULL,
                                                   &yaw, &pitch, &roll),
                         SLFACE_E_INVALID_ARGUMENT, "head_pose_estimate(stride 3)");
            CHECK_NAMES("stride", "head_pose_estimate(stride 3)");
            CHECK_STATUS(slface_head_pose_estimate(pnp, im.rgb, im.width, im.height, (size_t)im.width * 3, 9, shape,
                                                   NULL, &yaw, &pitch, &roll),
                         SLFACE_E_INVALID_ARGUMENT, "head_pose_estimate(pixel format 9)");
            CHECK_NAMES("unknown pixel format 9", "head_pose_estimate(format 9)");
            shape[30].x = (float)NAN;
            CHECK_STATUS(slface_head_pose_estimate(pnp, im.rgb, im.width, im.height, (size_t)im.width * 3,
                                                   SLFACE_PIXEL_RGB24, shape, NULL, &yaw, &pitch, &roll),
                         SLFACE_E_INVALID_ARGUMENT, "head_pose_estimate(a NaN point)");
            CHECK_NAMES("shape[30]", "head_pose_estimate(NaN point)");
            CHECK_STATUS(slface_head_pose_estimate(pnp, im.rgb, im.width, im.height, (size_t)im.width * 3,
                                                   SLFACE_PIXEL_RGB24, NULL, NULL, &yaw, &pitch, &roll),
                         SLFACE_E_INVALID_ARGUMENT, "head_pose_estimate(shape NULL)");
            CHECK(yaw == 7 && pitch == 7 && roll == 7, "failed head_pose_estimate calls leave the angles untouched");
            CHECK_STATUS(slface_landmark_ensemble_locate(ensemble, im.rgb, im.width, im.height, (size_t)im.width * 3,
                                                         SLFACE_PIXEL_RGB24, shape, NULL, NULL),
                         SLFACE_E_INVALID_ARGUMENT, "landmark_ensemble_locate(extended NULL)");
        }
        free(im.rgb);
    }
done:
    slface_landmark_ensemble_destroy(lem);
    slface_landmark_ensemble_destroy(ensemble);
    slface_head_pose_destroy(svr);
    slface_head_pose_destroy(pnp);
    slface_analyzer_destroy(paper);
    slface_analyzer_destroy(plain);
}

/* The frames of cap13_edit2.mp4 through slface_stream; returns the finished track (or NULL)
 * and leaves the frames in `frames`. */
static slface_track *stream_video(slface_analyzer *analyzer, struct image *frames, double *times) {
    char path[1024];
    FILE *f, *t;
    double fps = 0;
    int n = 0, latency, ready_ok = 1, status;
    slface_stream *stream = NULL;
    slface_track *track = NULL, *sentinel = (slface_track *)&n;

    snprintf(path, sizeof path, "%s/fixtures/cap13_60.ppm", SLFACE_TEST_BINARY_DIR);
    f = fopen(path, "rb");
    strncat(path, ".times", sizeof path - strlen(path) - 1);
    t = fopen(path, "r");
    if (!f || !t || fscanf(t, "%lf", &fps) != 1) {
        CHECK(0, "the cap13_edit2 frames fixture is readable");
        if (f) fclose(f);
        if (t) fclose(t);
        return NULL;
    }
    while (n < VIDEO_FRAMES && read_ppm(f, &frames[n]) && fscanf(t, "%lf", &times[n]) == 1) ++n;
    fclose(f);
    fclose(t);
    CHECK(n == VIDEO_FRAMES, "60 frames of cap13_edit2.mp4 read");

    CHECK_STATUS(slface_stream_create(analyzer, "cap13_edit2.mp4", fps, 0, &stream), SLFACE_OK, "stream_create");
    if (!stream) return NULL;
    CHECK_STATUS(slface_stream_finish(stream, &track), SLFACE_E_INVALID_ARGUMENT, "stream_finish before any frame");
    latency = slface_stream_latency(stream);
    CHECK(latency == 5, "stream latency: 5 frames with the default smoothing");
    for (status = 0; status < n; ++status) {
        size_t ready;
        if (slface_stream_push(stream, frames[status].rgb, frames[status].width, frames[status].height,
                               (size_t)frames[status].width * 3, SLFACE_PIXEL_RGB24, times[status]) != SLFACE_OK)
            ready_ok = 0;
        ready = slface_track_frame_count(slface_stream_track(stream));
        if ((int)ready != (status + 1 > latency ? status + 1 - latency : 0)) ready_ok = 0;
    }
    CHECK(ready_ok, "each push succeeds; frame i is final once frame i + latency is pushed");
    CHECK_STATUS(slface_stream_push(stream, frames[0].rgb, frames[0].width, frames[0].height,
                                    (size_t)frames[0].width * 3, SLFACE_PIXEL_RGB24, times[n - 1]),
                 SLFACE_E_INVALID_ARGUMENT, "stream_push(a time not after the last frame's)");
    CHECK_NAMES("time_ms", "stream_push(time not ascending)");
    CHECK(slface_track_frame_count(slface_stream_track(stream)) == (size_t)(n - latency),
          "a refused push adds no frame");
    CHECK_STATUS(slface_stream_finish(stream, &track), SLFACE_OK, "stream_finish");
    CHECK(track && slface_track_frame_count(track) == (size_t)n, "the finished track has every frame");
    CHECK_STATUS(slface_stream_finish(stream, &sentinel), SLFACE_E_INVALID_ARGUMENT, "stream_finish again");
    CHECK(sentinel == (slface_track *)&n, "a refused finish leaves *out untouched");
    CHECK_STATUS(slface_stream_push(stream, frames[0].rgb, frames[0].width, frames[0].height,
                                    (size_t)frames[0].width * 3, SLFACE_PIXEL_RGB24, times[n - 1] + 1000.0),
                 SLFACE_E_INVALID_ARGUMENT, "stream_push after finish");
    slface_stream_destroy(stream);
    return track;
}

/* The features `computed` from a frame's points are the track's `kept` in a frame where no
 * region was covered (since 0.3 the track leaves a covered region's features unmeasured, and a
 * covered eye takes the other eye's openness). */
static int same_where_seen(const slface_track *track, size_t i, const double *computed, const double *kept) {
    float visible[SLFACE_REGION_COUNT];
    int has = 0, covered = 0, r;
    if (slface_track_visibility(track, i, visible, &has) != SLFACE_OK) return 0;
    for (r = 0; r < SLFACE_REGION_COUNT; ++r) covered = covered || (has && visible[r] < SLFACE_COVERED_BELOW);
    return covered || same_values(computed, kept, SLFACE_FEATURE_COUNT);
}

/* Each frame of the track through the components alone. */
static void check_track_frames(const slface_track *track, const struct image *frames, int n) {
    slface_head_pose *pose = NULL;
    slface_landmark_ensemble *ensemble = NULL;
    int i, with_face = 0, pose_same = 1, points_same = 1, features_same = 1;
    char text[256];

    slface_head_pose_create(&pose, NULL, NULL, NULL);
    slface_landmark_ensemble_create(&ensemble, NULL);
    for (i = 0; i < n && pose && ensemble; ++i) {
        slface_frame frame;
        slface_point shape[SLFACE_SHAPE_POINT_COUNT], extended[SLFACE_EXTENDED_POINT_COUNT],
            located[SLFACE_EXTENDED_POINT_COUNT];
        int source[SLFACE_EXTENDED_POINT_COUNT], has_face = -1;
        double yaw = 0, pitch = 0, roll = 0, kept[SLFACE_FEATURE_COUNT], computed[SLFACE_FEATURE_COUNT];
        const size_t stride = (size_t)frames[i].width * 3;
        if (slface_track_frame(track, (size_t)i, &frame) != SLFACE_OK ||
            slface_track_points(track, (size_t)i, shape, extended, source, &has_face) != SLFACE_OK ||
            slface_track_features(track, (size_t)i, kept, SLFACE_FEATURE_COUNT, NULL) != SLFACE_OK ||
            has_face != frame.has_face) {
            pose_same = points_same = features_same = 0;
            break;
        }
        if (!has_face) continue;
        ++with_face;
        if (slface_head_pose_estimate(pose, frames[i].rgb, frames[i].width, frames[i].height, stride,
                                      SLFACE_PIXEL_RGB24, shape, &frame.box, &yaw, &pitch, &roll) != SLFACE_OK ||
            yaw != frame.yaw || pitch != frame.pitch || roll != frame.roll)
            pose_same = 0;
        if (slface_landmark_ensemble_locate(ensemble, frames[i].rgb, frames[i].width, frames[i].height, stride,
                                            SLFACE_PIXEL_RGB24, shape, located, NULL) != SLFACE_OK ||
            !same_points(located, extended, SLFACE_EXTENDED_POINT_COUNT))
            points_same = 0;
        if (slface_facial_features(extended, shape, computed, SLFACE_FEATURE_COUNT, NULL) != SLFACE_OK)
            features_same = 0;
        else
            features_same = features_same && same_where_seen(track, (size_t)i, computed, kept);
    }
    snprintf(text, sizeof text, "cap13_edit2: a face in %d of %d frames", with_face, n);
    CHECK(with_face >= n * 9 / 10, text);
    CHECK(pose_same, "cap13_edit2: head_pose from each frame's pixels, 68 points and box gives the track's pose");
    CHECK(points_same, "cap13_edit2: landmark_ensemble from each frame's pixels and 68 points gives the track's 22");
    CHECK(features_same, "cap13_edit2: facial_features of each frame's points gives the track's features");
    slface_landmark_ensemble_destroy(ensemble);
    slface_head_pose_destroy(pose);
}

/* The track's features through the classifier alone give the track's states. */
static void check_track_states(const slface_track *track, int n) {
    static double features[VIDEO_FRAMES * SLFACE_FEATURE_COUNT];
    static uint8_t has_face[VIDEO_FRAMES];
    static slface_state_prediction out[VIDEO_FRAMES * SLFACE_ELEMENT_COUNT];
    slface_state_classifier *classifier = NULL;
    int i, e, same = 1, known = 0, names = 1;

    CHECK_STATUS(slface_state_classifier_load(&classifier, NULL), SLFACE_OK, "state_classifier_load(the shipped models)");
    if (!classifier) return;
    for (i = 0; i < n; ++i) {
        slface_frame frame;
        slface_track_frame(track, (size_t)i, &frame);
        has_face[i] = (uint8_t)frame.has_face;
        slface_track_features(track, (size_t)i, features + i * SLFACE_FEATURE_COUNT, SLFACE_FEATURE_COUNT, NULL);
    }
    CHECK_STATUS(slface_state_classifier_classify(classifier, features, (size_t)n, SLFACE_FEATURE_COUNT,
                                                  SLFACE_FEATURE_COUNT, has_face, -1, out),
                 SLFACE_OK, "state_classifier_classify(the track's features)");
    for (i = 0; i < n; ++i)
        for (e = 0; e < SLFACE_ELEMENT_COUNT; ++e) {
            int state = -2;
            double confidence = -1;
            const slface_state_prediction *p = &out[i * SLFACE_ELEMENT_COUNT + e];
            slface_track_state(track, (size_t)i, e, &state, &confidence);
            if (state != p->state || confidence != p->confidence) same = 0;
            if (p->state >= 0) ++known;
            if (!slface_state_classifier_state_name(classifier, e, p->state) ||
                strcmp(slface_state_classifier_state_name(classifier, e, p->state),
                       slface_track_state_name(track, e, p->state)) != 0)
                names = 0;
        }
    CHECK(same && known > 0, "the classifier's states and confidences are the track's, frame by frame");
    CHECK(names, "the classifier's state names are the track's");
    CHECK_STATUS(slface_state_classifier_classify(classifier, features, (size_t)n, 0, SLFACE_FEATURE_COUNT, has_face,
                                                  -1, out),
                 SLFACE_E_INVALID_ARGUMENT, "state_classifier_classify(columns 0)");
    CHECK_STATUS(slface_state_classifier_classify(classifier, features, (size_t)n, SLFACE_FEATURE_COUNT, 5, has_face,
                                                  -1, out),
                 SLFACE_E_INVALID_ARGUMENT, "state_classifier_classify(row_stride < columns)");
    CHECK_NAMES("row_stride", "classify(row_stride)");
    CHECK_STATUS(slface_state_classifier_classify(classifier, features, (size_t)n, SLFACE_FEATURE_COUNT,
                                                  SLFACE_FEATURE_COUNT, has_face, 2, out),
                 SLFACE_E_INVALID_ARGUMENT, "state_classifier_classify(median_window 2)");
    CHECK_STATUS(slface_state_classifier_classify(classifier, NULL, 0, SLFACE_FEATURE_COUNT, SLFACE_FEATURE_COUNT, NULL,
                                                  -1, NULL),
                 SLFACE_OK, "state_classifier_classify(no frames)");
    slface_state_classifier_destroy(classifier);
}

static void test_eaf2(const slface_track *track, const char *scratch) {
    char eaf[1024], series[1024], tsconf[1024], other[1024], bak[1100];
    slface_eaf_options2 opts = SLFACE_EAF_OPTIONS2_INIT;

    snprintf(eaf, sizeof eaf, "%s/cap13.eaf", scratch);
    snprintf(series, sizeof series, "%s/cap13_timeseries.csv", scratch);
    snprintf(tsconf, sizeof tsconf, "%s/cap13_tsconf.xml", scratch);
    snprintf(other, sizeof other, "%s/other.eaf", scratch);
    snprintf(bak, sizeof bak, "%s/other.eaf.bak", scratch);
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, NULL), SLFACE_OK, "track_write_eaf2(defaults)");
    CHECK(file_contains(eaf, "<ANNOTATION_VALUE>frontal</ANNOTATION_VALUE>"),
          "with the default yaw threshold, HeadYaw has frontal runs");
    CHECK(file_exists(series) && file_exists(tsconf), "the time-series CSV and its _tsconf.xml are beside the .eaf");
    CHECK(file_contains(eaf, "LINKED_FILE_DESCRIPTOR") && file_contains(eaf, "cap13_timeseries.csv") &&
              file_contains(eaf, "Eyebrows") && file_contains(eaf, "HeadMovement"),
          "the .eaf links them and has the state and head-movement tiers");
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, NULL), SLFACE_E_EXISTS, "track_write_eaf2(again, no overwrite)");
    remove(eaf);
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, NULL), SLFACE_E_EXISTS,
                 "track_write_eaf2(the .eaf gone but its time series there)");
    CHECK(!file_exists(eaf), "a refused export writes nothing");
    opts.overwrite = 1;
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_OK, "track_write_eaf2(overwrite 1)");
    remove(series);
    remove(tsconf);

    /* Merging: into another document (kept whole), refusing a clash, replacing our own tiers,
     * in place with a backup. */
    CHECK(write_text(other,
                     "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ANNOTATION_DOCUMENT AUTHOR=\"\" DATE=\"2020-01-01T00:00:00+00:00\" "
                     "FORMAT=\"3.0\" VERSION=\"3.0\">\n<HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\"/>\n<TIME_ORDER>\n"
                     "<TIME_SLOT TIME_SLOT_ID=\"ts1\" TIME_VALUE=\"0\"/>\n<TIME_SLOT TIME_SLOT_ID=\"ts2\" TIME_VALUE=\"500\"/>\n"
                     "</TIME_ORDER>\n<TIER LINGUISTIC_TYPE_REF=\"default-lt\" TIER_ID=\"Gloss\">\n<ANNOTATION>\n"
                     "<ALIGNABLE_ANNOTATION ANNOTATION_ID=\"a1\" TIME_SLOT_REF1=\"ts1\" TIME_SLOT_REF2=\"ts2\">\n"
                     "<ANNOTATION_VALUE>HELLO</ANNOTATION_VALUE>\n</ALIGNABLE_ANNOTATION>\n</ANNOTATION>\n</TIER>\n"
                     "<LINGUISTIC_TYPE GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"default-lt\" "
                     "TIME_ALIGNABLE=\"true\"/>\n</ANNOTATION_DOCUMENT>\n"),
          "wrote a hand-made .eaf with a Gloss tier");
    opts.merge_into = other;
    opts.time_series = 0;
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_OK, "track_write_eaf2(merge_into another file)");
    CHECK(file_contains(eaf, "HELLO") && file_contains(eaf, "HeadYaw"), "the merged file has the Gloss tier and ours");
    opts.merge_into = eaf;
    CHECK_STATUS(slface_track_write_eaf2(track, other, &opts), SLFACE_E_EXISTS,
                 "track_write_eaf2(merge into a file that has our tiers)");
    opts.replace_ours = 1;
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_OK,
                 "track_write_eaf2(merge in place, replace_ours)");
    snprintf(bak, sizeof bak, "%s.bak", eaf);
    CHECK(file_exists(bak) && file_contains(eaf, "HELLO"), "merged in place: the original kept as .bak");
    opts.merge_into = series; /* not there */
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_E_IO, "track_write_eaf2(merge_into a missing file)");
    opts.merge_into = NULL;
    opts.version = 2;
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_E_VERSION, "track_write_eaf2(version 2)");
    remove(bak);
    remove(eaf);
    remove(other);
}

/* The analyzer's analysis options make the track's tiers: with a yaw threshold of 0 (and no
 * hysteresis or minimum duration) no frame is frontal. */
static void test_analysis_options(const struct image *frames, const double *times, const char *scratch) {
    slface_analyzer_options2 opts = SLFACE_ANALYZER_OPTIONS2_INIT;
    slface_analyzer *analyzer = NULL;
    slface_stream *stream = NULL;
    slface_track *track = NULL;
    char eaf[1024];
    int i, ok = 1;

    opts.yaw_threshold_deg = 0.0;
    opts.hysteresis_deg = 0.0;
    opts.min_duration_ms = 0.0;
    CHECK_STATUS(slface_analyzer_create2(&analyzer, &opts), SLFACE_OK, "analyzer_create2(yaw threshold 0)");
    if (!analyzer || slface_stream_create(analyzer, NULL, 25.0, 0, &stream) != SLFACE_OK) ok = 0;
    for (i = 0; ok && i < VIDEO_FRAMES; ++i)
        ok = slface_stream_push(stream, frames[i].rgb, frames[i].width, frames[i].height,
                                (size_t)frames[i].width * 3, SLFACE_PIXEL_RGB24, times[i]) == SLFACE_OK;
    ok = ok && slface_stream_finish(stream, &track) == SLFACE_OK;
    snprintf(eaf, sizeof eaf, "%s/threshold0.eaf", scratch);
    ok = ok && slface_track_write_eaf2(track, eaf, NULL) == SLFACE_OK;
    CHECK(ok, "the frames streamed and exported with yaw threshold 0");
    CHECK(ok && file_contains(eaf, "HeadYaw") && !file_contains(eaf, "<ANNOTATION_VALUE>frontal</ANNOTATION_VALUE>"),
          "with yaw threshold 0, HeadYaw has no frontal run");
    snprintf(eaf, sizeof eaf, "%s/threshold0_timeseries.csv", scratch);
    remove(eaf);
    snprintf(eaf, sizeof eaf, "%s/threshold0_tsconf.xml", scratch);
    remove(eaf);
    snprintf(eaf, sizeof eaf, "%s/threshold0.eaf", scratch);
    remove(eaf);
    slface_track_destroy(track);
    slface_stream_destroy(stream);
    slface_analyzer_destroy(analyzer);
}

/* ---------------------------------------------------------------- 0.3: confidence per frame */

/* Whether `value` is one of slface_occlusion_vocabulary's. */
static int in_vocabulary(const char *value) {
    size_t k;
    const char *v;
    for (k = 0; (v = slface_occlusion_vocabulary(k)) != NULL; ++k)
        if (strcmp(v, value) == 0) return 1;
    return 0;
}

static void test_occlusion_vocabulary(void) {
    size_t k = 0;
    while (slface_occlusion_vocabulary(k)) ++k;
    CHECK(k == 32, "occlusion_vocabulary has 32 values, then NULL");
    CHECK(slface_occlusion_vocabulary(0) && strcmp(slface_occlusion_vocabulary(0), "face") == 0,
          "occlusion_vocabulary(0) is \"face\"");
    CHECK(in_vocabulary("mouth") && in_vocabulary("left eye") && in_vocabulary("mouth + eyes + brows") &&
              !in_vocabulary("") && !in_vocabulary("eyes + mouth"),
          "occlusion_vocabulary holds the labels in their order of parts, not \"\"");
    CHECK(slface_occlusion_vocabulary((size_t)-1) == NULL, "occlusion_vocabulary(SIZE_MAX) is NULL");
}

/* Per frame: the face source, the pose confidence and the visibility agree with has_face and
 * with each other; the Occlusion segments cover exactly the frames with a covered region. */
static void check_track_confidence(const slface_track *track, int n) {
    int i, r, consistent = 1, covered_outside = 0, clean_inside = 0, frames_with_visibility = 0;
    size_t k, count = slface_track_occlusion_count(track);
    slface_segment seg, sentinel = {-1.0, -1.0, NULL};
    double previous_end = -1.0;
    for (i = 0; i < n; ++i) {
        slface_frame f;
        int source = -7, has = -7, any_covered = 0, inside = 0;
        double confidence = -7.0;
        float visible[SLFACE_REGION_COUNT];
        if (slface_track_frame(track, (size_t)i, &f) != SLFACE_OK ||
            slface_track_face_source(track, (size_t)i, &source) != SLFACE_OK ||
            slface_track_pose_confidence(track, (size_t)i, &confidence) != SLFACE_OK ||
            slface_track_visibility(track, (size_t)i, visible, &has) != SLFACE_OK) {
            consistent = 0;
            break;
        }
        consistent = consistent && source >= SLFACE_FACE_SOURCE_NONE && source <= SLFACE_FACE_SOURCE_PROFILE &&
                     (source != SLFACE_FACE_SOURCE_NONE) == (f.has_face != 0) && confidence >= 0.0 && confidence <= 1.0 &&
                     (f.has_face || confidence == 0.0) && (has == 0 || has == 1) && (!has || f.has_face);
        frames_with_visibility += has;
        for (r = 0; r < SLFACE_REGION_COUNT; ++r) {
            consistent = consistent && (has ? (visible[r] >= 0.0f && visible[r] <= 1.0f) : isnan(visible[r]));
            any_covered = any_covered || (has && visible[r] < SLFACE_COVERED_BELOW);
        }
        for (k = 0; k < count; ++k)
            if (slface_track_occlusion(track, k, &seg) == SLFACE_OK && seg.start_ms <= f.time_ms && f.time_ms < seg.end_ms)
                inside = 1;
        covered_outside += any_covered && !inside;
        clean_inside += !any_covered && inside;
    }
    CHECK(consistent, "per frame: face_source is NONE exactly without a face, pose_confidence in [0, 1] (0 without "
                      "a face), visibility in [0, 1] where the frame has one, NaN where not");
    CHECK(frames_with_visibility > n / 2, "most frames of cap13_edit2 have a visibility (a face with landmarks)");
    CHECK(covered_outside == 0 && clean_inside == 0,
          "the Occlusion segments cover exactly the frames where a region is covered");
    for (k = 0; k < count; ++k) {
        consistent = slface_track_occlusion(track, k, &seg) == SLFACE_OK && seg.value && in_vocabulary(seg.value) &&
                     seg.start_ms < seg.end_ms && seg.start_ms >= previous_end;
        previous_end = seg.end_ms;
        if (!consistent) break;
    }
    CHECK(k == count, "every Occlusion segment: a vocabulary value, in time order, not overlapping");
    printf("       (%lu occlusion segments in %d frames)\n", (unsigned long)count, n);

    /* Refusals: out-params untouched. */
    {
        int source = 99;
        double confidence = 99.0;
        float visible[SLFACE_REGION_COUNT] = {99.0f, 99.0f, 99.0f, 99.0f, 99.0f, 99.0f};
        int has = 99;
        CHECK_STATUS(slface_track_face_source(track, (size_t)n, &source), SLFACE_E_INVALID_ARGUMENT,
                     "track_face_source(i == frame count)");
        CHECK_STATUS(slface_track_face_source(NULL, 0, &source), SLFACE_E_INVALID_ARGUMENT, "track_face_source(NULL)");
        CHECK_STATUS(slface_track_face_source(track, 0, NULL), SLFACE_E_INVALID_ARGUMENT, "track_face_source(source NULL)");
        CHECK_NAMES("source", "track_face_source(source NULL)");
        CHECK_STATUS(slface_track_pose_confidence(track, (size_t)n, &confidence), SLFACE_E_INVALID_ARGUMENT,
                     "track_pose_confidence(i == frame count)");
        CHECK_STATUS(slface_track_pose_confidence(track, 0, NULL), SLFACE_E_INVALID_ARGUMENT,
                     "track_pose_confidence(confidence NULL)");
        CHECK_STATUS(slface_track_visibility(track, (size_t)n, visible, &has), SLFACE_E_INVALID_ARGUMENT,
                     "track_visibility(i == frame count)");
        CHECK_NAMES("frame", "track_visibility(i == frame count)");
        CHECK_STATUS(slface_track_visibility(track, 0, NULL, &has), SLFACE_E_INVALID_ARGUMENT, "track_visibility(visible NULL)");
        CHECK_STATUS(slface_track_visibility(track, 0, visible, NULL), SLFACE_OK, "track_visibility(has NULL)");
        CHECK(visible[0] != 99.0f, "track_visibility(has NULL) still writes the values");
        visible[0] = 99.0f;
        CHECK_STATUS(slface_track_visibility(NULL, 0, visible, &has), SLFACE_E_INVALID_ARGUMENT, "track_visibility(NULL)");
        CHECK_STATUS(slface_track_occlusion(track, count, &sentinel), SLFACE_E_INVALID_ARGUMENT,
                     "track_occlusion(k == count)");
        CHECK_NAMES("occlusion", "track_occlusion(k == count)");
        CHECK_STATUS(slface_track_occlusion(track, 0, NULL), SLFACE_E_INVALID_ARGUMENT, "track_occlusion(out NULL)");
        CHECK_STATUS(slface_track_occlusion(NULL, 0, &sentinel), SLFACE_E_INVALID_ARGUMENT, "track_occlusion(NULL)");
        CHECK(slface_track_occlusion_count(NULL) == 0, "track_occlusion_count(NULL) is 0");
        CHECK(source == 99 && confidence == 99.0 && visible[0] == 99.0f && has == 99 && sentinel.value == NULL &&
                  sentinel.start_ms == -1.0,
              "failed 0.3 accessors leave their outputs untouched");
    }
}

/* The complete export has the Occlusion tier with its vocabulary; the 0.1 export keeps the tiers
 * it always wrote. */
static void test_occlusion_export(const slface_track *track, const char *scratch) {
    char eaf[1024], path[1100];
    slface_eaf_options2 opts = SLFACE_EAF_OPTIONS2_INIT;
    slface_eaf_options v1 = SLFACE_EAF_OPTIONS_INIT;
    opts.time_series = 0;
    snprintf(eaf, sizeof eaf, "%s/occlusion.eaf", scratch);
    remove(eaf);
    CHECK_STATUS(slface_track_write_eaf2(track, eaf, &opts), SLFACE_OK, "track_write_eaf2 for the Occlusion tier");
    CHECK(file_contains(eaf, "TIER_ID=\"Occlusion\"") && file_contains(eaf, "CV_ID=\"occlusion\"") &&
              file_contains(eaf, ">mouth + left eye + right brow</CVE_VALUE>"),
          "write_eaf2: the Occlusion tier and its whole vocabulary");
    if (slface_track_occlusion_count(track) > 0) {
        slface_segment seg;
        char needle[300];
        slface_track_occlusion(track, 0, &seg);
        snprintf(needle, sizeof needle, "<ANNOTATION_VALUE>%s</ANNOTATION_VALUE>", seg.value);
        CHECK(file_contains(eaf, needle), "write_eaf2: the first occlusion segment's value is annotated");
    }
    remove(eaf);
    snprintf(path, sizeof path, "%s/occlusion_v1.eaf", scratch);
    remove(path);
    CHECK_STATUS(slface_track_write_eaf(track, path, &v1), SLFACE_OK, "track_write_eaf (0.1)");
    CHECK(file_contains(path, "TIER_ID=\"Blink\"") && !file_contains(path, "Occlusion"),
          "track_write_eaf (0.1) writes the tiers it always wrote, without Occlusion");
    remove(path);
}

/* ------------------------------------------------------------------ 0.3: the options, version 3 */

/* Options 3: the defaults (those of options 2, then the C++ ones), the refusals, and an analyzer
 * without occlusion detection, on one thread, spilling its frames past 16: every region seen in
 * every frame with a visibility, no Occlusion segment, and the same points as `reference` (the
 * default analyzer's track) wherever that saw nothing covered up to then; max_frames stops
 * slface_analyze_video. */
static void test_options3(const struct image *frames, const double *times, const slface_track *reference,
                          const char *scratch) {
    slface_analyzer_options3 opts = SLFACE_ANALYZER_OPTIONS3_INIT, from_init;
    slface_analyzer_options2 two;
    slface_analyzer *analyzer = (slface_analyzer *)&passed;
    slface_stream *stream = NULL;
    slface_track *track = NULL;
    char video[1024];
    int i, r, ok = 1, all_seen = 1, with_visibility = 0, same_points = 1, compared = 0, reference_clean = 1;

    memset(&from_init, 0x5A, sizeof from_init);
    CHECK_STATUS(slface_analyzer_options3_init(&from_init, SLFACE_ANALYZER_OPTIONS3_VERSION), SLFACE_OK,
                 "analyzer_options3_init");
    CHECK_STATUS(slface_analyzer_options2_init(&two, SLFACE_ANALYZER_OPTIONS2_VERSION), SLFACE_OK, "analyzer_options2_init");
    CHECK(from_init.version == SLFACE_ANALYZER_OPTIONS3_VERSION && from_init.shape_predictor_path == NULL &&
              from_init.models_dir == NULL && from_init.pose_method == NULL && from_init.landmark_method == NULL &&
              from_init.state_models == NULL && from_init.smoothing == two.smoothing &&
              from_init.verify_interval == two.verify_interval && from_init.redetect_interval == two.redetect_interval &&
              from_init.median_window == two.median_window && from_init.smoothing_cutoff == two.smoothing_cutoff &&
              from_init.yaw_threshold_deg == two.yaw_threshold_deg &&
              from_init.pitch_threshold_deg == two.pitch_threshold_deg &&
              from_init.roll_threshold_deg == two.roll_threshold_deg && from_init.hysteresis_deg == two.hysteresis_deg &&
              from_init.min_duration_ms == two.min_duration_ms && from_init.nod_swing_deg == two.nod_swing_deg &&
              from_init.shake_swing_deg == two.shake_swing_deg && from_init.min_swings == two.min_swings &&
              from_init.tilt_threshold_deg == two.tilt_threshold_deg &&
              from_init.turn_threshold_deg == two.turn_threshold_deg && from_init.min_hold_ms == two.min_hold_ms &&
              from_init.min_blink_ms == two.min_blink_ms && from_init.max_blink_ms == two.max_blink_ms,
          "analyzer_options3_init: the fields of version 2 as analyzer_options2_init gives them");
    CHECK(from_init.detect_occlusion == 1 && from_init.threads == 0 && from_init.max_frames == 0 &&
              from_init.spill_after_frames == -1 && from_init.spill_dir == NULL,
          "analyzer_options3_init: detect_occlusion 1, threads 0, max_frames 0, spill_after_frames -1, spill_dir NULL");
    CHECK(opts.detect_occlusion == from_init.detect_occlusion &&
              opts.threads == from_init.threads && opts.max_frames == from_init.max_frames &&
              opts.spill_after_frames == from_init.spill_after_frames && opts.median_window == from_init.median_window &&
              opts.max_blink_ms == from_init.max_blink_ms && opts.min_swings == from_init.min_swings,
          "analyzer_options3_init gives what SLFACE_ANALYZER_OPTIONS3_INIT gives");
    CHECK_STATUS(slface_analyzer_options3_init(&from_init, 2), SLFACE_E_VERSION, "analyzer_options3_init(version 2)");
    CHECK_STATUS(slface_analyzer_options3_init(NULL, 1), SLFACE_E_INVALID_ARGUMENT, "analyzer_options3_init(NULL)");

    opts.detect_occlusion = 2;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create3(detect_occlusion 2)");
    CHECK_NAMES("detect_occlusion", "analyzer_create3(detect_occlusion 2)");
    opts.detect_occlusion = 1;
    opts.threads = -1;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create3(threads -1)");
    CHECK_NAMES("threads", "analyzer_create3(threads -1)");
    opts.threads = 0;
    opts.max_frames = -5;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create3(max_frames -5)");
    CHECK_NAMES("max_frames", "analyzer_create3(max_frames -5)");
    opts.max_frames = 0;
    opts.spill_after_frames = -2;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT,
                 "analyzer_create3(spill_after_frames -2)");
    CHECK_NAMES("spill_after_frames", "analyzer_create3(spill_after_frames -2)");
    opts.spill_after_frames = -1;
    opts.median_window = 4;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_INVALID_ARGUMENT,
                 "analyzer_create3(median_window 4): the fields of version 2 are checked as create2 checks them");
    CHECK_NAMES("median_window", "analyzer_create3(median_window 4)");
    opts.median_window = -1;
    opts.version = 2;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_E_VERSION, "analyzer_create3(version 2)");
    opts.version = SLFACE_ANALYZER_OPTIONS3_VERSION;
    CHECK_STATUS(slface_analyzer_create3(NULL, &opts), SLFACE_E_INVALID_ARGUMENT, "analyzer_create3(out NULL)");
    CHECK(analyzer == (slface_analyzer *)&passed, "failed analyzer_create3 calls leave *out untouched");

    opts.detect_occlusion = 0;
    opts.threads = 1;
    opts.spill_after_frames = 16;
    opts.spill_dir = scratch;
    analyzer = NULL;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_OK,
                 "analyzer_create3(detect_occlusion 0, threads 1, spill past 16 frames into the scratch folder)");
    if (!analyzer || slface_stream_create(analyzer, NULL, 25.0, 0, &stream) != SLFACE_OK) ok = 0;
    for (i = 0; ok && i < VIDEO_FRAMES; ++i)
        ok = slface_stream_push(stream, frames[i].rgb, frames[i].width, frames[i].height, (size_t)frames[i].width * 3,
                                SLFACE_PIXEL_RGB24, times[i]) == SLFACE_OK;
    ok = ok && slface_stream_finish(stream, &track) == SLFACE_OK && slface_track_frame_count(track) == VIDEO_FRAMES;
    CHECK(ok, "the 60 frames streamed through that analyzer");
    for (i = 0; ok && i < VIDEO_FRAMES; ++i) {
        float visible[SLFACE_REGION_COUNT], seen_before[SLFACE_REGION_COUNT];
        int has = 0, had = 0;
        slface_point a[SLFACE_SHAPE_POINT_COUNT], b[SLFACE_SHAPE_POINT_COUNT];
        int fa = 0, fb = 0;
        if (slface_track_visibility(track, (size_t)i, visible, &has) != SLFACE_OK ||
            slface_track_visibility(reference, (size_t)i, seen_before, &had) != SLFACE_OK) {
            ok = 0;
            break;
        }
        with_visibility += has;
        for (r = 0; r < SLFACE_REGION_COUNT; ++r) {
            all_seen = all_seen && (!has || visible[r] == 1.0f);
            reference_clean = reference_clean && (!had || seen_before[r] >= SLFACE_COVERED_BELOW);
        }
        if (!reference_clean) continue;  /* from here the tracker of the reference may have held */
        if (slface_track_points(track, (size_t)i, a, NULL, NULL, &fa) != SLFACE_OK ||
            slface_track_points(reference, (size_t)i, b, NULL, NULL, &fb) != SLFACE_OK) {
            ok = 0;
            break;
        }
        ++compared;
        same_points = same_points && fa == fb && (!fa || memcmp(a, b, sizeof a) == 0);
    }
    CHECK(ok && with_visibility > VIDEO_FRAMES / 2 && all_seen,
          "detect_occlusion 0: every region of every frame with a visibility is seen (1)");
    CHECK(ok && slface_track_occlusion_count(track) == 0, "detect_occlusion 0: no Occlusion segment");
    CHECK(ok && compared > 0 && same_points,
          "detect_occlusion 0, one thread, spilled: the points of the default analyzer wherever it saw nothing covered");
    printf("       (%d frames with a visibility; points compared in %d frames)\n", with_visibility, compared);
    slface_track_destroy(track);
    track = NULL;
    slface_stream_destroy(stream);
    slface_analyzer_destroy(analyzer);

    /* max_frames stops slface_analyze_video. */
    snprintf(video, sizeof video, "%s/cap13_edit2.mp4", SLFACE_TEST_MEDIA_DIR);
    opts = from_init;
    opts.version = SLFACE_ANALYZER_OPTIONS3_VERSION;
    opts.max_frames = 12;
    analyzer = NULL;
    CHECK_STATUS(slface_analyzer_create3(&analyzer, &opts), SLFACE_OK, "analyzer_create3(max_frames 12)");
    CHECK_STATUS(analyzer ? slface_analyze_video(analyzer, video, NULL, NULL, &track) : SLFACE_E_INTERNAL, SLFACE_OK,
                 "analyze_video(cap13_edit2.mp4) with max_frames 12");
    CHECK(track && slface_track_frame_count(track) == 12, "max_frames 12: a track of 12 frames");
    slface_track_destroy(track);
    slface_analyzer_destroy(analyzer);
    CHECK_STATUS(slface_analyzer_create3(&analyzer, NULL), SLFACE_OK, "analyzer_create3(NULL options)");
    slface_analyzer_destroy(analyzer);
}

int main(void) {
    const char *scratch = SLFACE_TEST_BINARY_DIR "/scratch/capi_components";
    static struct image frames[VIDEO_FRAMES];
    static double times[VIDEO_FRAMES];
    slface_analyzer *analyzer = NULL;
    slface_track *track;
    int i;

    mkdir(SLFACE_TEST_BINARY_DIR "/scratch", 0777);
    mkdir(scratch, 0777);
    printf("libslface %s (compiled against %s)\n", slface_version(), SLFACE_VERSION_STRING);
    test_errors();
    test_photos();
    test_occlusion_vocabulary();

    CHECK_STATUS(slface_analyzer_create2(&analyzer, NULL), SLFACE_OK, "analyzer_create2(defaults) for the video");
    track = analyzer ? stream_video(analyzer, frames, times) : NULL;
    if (track) {
        check_track_frames(track, frames, VIDEO_FRAMES);
        check_track_states(track, VIDEO_FRAMES);
        check_track_confidence(track, VIDEO_FRAMES);
        test_occlusion_export(track, scratch);
        test_eaf2(track, scratch);
        test_analysis_options(frames, times, scratch);
        test_options3(frames, times, track, scratch);
        {
            size_t count = 777;
            double values[2];
            CHECK_STATUS(slface_track_features(track, VIDEO_FRAMES, values, 2, &count), SLFACE_E_INVALID_ARGUMENT,
                         "track_features(i == frame count)");
            CHECK_STATUS(slface_track_points(NULL, 0, NULL, NULL, NULL, NULL), SLFACE_E_INVALID_ARGUMENT,
                         "track_points(track NULL)");
            CHECK(count == 777, "failed track accessors leave their outputs untouched");
        }
        slface_track_destroy(track);
    }
    for (i = 0; i < VIDEO_FRAMES; ++i) free(frames[i].rgb);
    slface_analyzer_destroy(analyzer);
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
