/*
 * The components of libslface's C ABI on their own, on the faces of one image:
 *
 *   example_face_components IMAGE.ppm|IMAGE.pgm
 *
 * The analyzer finds each face and its 68 points; then, from those points alone, the paper's
 * head-pose regression (slface_head_pose "svr"), the 22 points of the pixel-based Landmark
 * Ensemble Method (slface_landmark_ensemble "lem", with who supplied each point) and the
 * geometric features of equations 9-20 (slface_facial_features, with their names). A program
 * with its own face tracker or landmark detector calls the same three functions with its own
 * points. Prints, per face, "face N" and one "name value" line per result.
 * Exit 0 (also when there is no face), 1 with a message on stderr on failure.
 */
#include <slface/slface.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A binary PPM/PGM with maxval 255 (comments in the header allowed); NULL on failure. */
static unsigned char *read_pnm(const char *path, int *width, int *height, slface_pixel_format *format) {
    FILE *f = fopen(path, "rb");
    char magic[3] = {0, 0, 0};
    int fields[3], n = 0, c;
    size_t size, channels;
    unsigned char *pixels;
    if (!f) return NULL;
    if (fread(magic, 1, 2, f) != 2 || magic[0] != 'P' || (magic[1] != '5' && magic[1] != '6')) {
        fclose(f);
        return NULL;
    }
    while (n < 3) {
        c = fgetc(f);
        if (c == '#') {
            while (c != '\n' && c != EOF) c = fgetc(f);
        } else if (c >= '0' && c <= '9') {
            ungetc(c, f);
            if (fscanf(f, "%d", &fields[n]) != 1) break;
            ++n;
        } else if (c == EOF) {
            break;
        }
    }
    if (n != 3 || fields[0] <= 0 || fields[1] <= 0 || fields[2] != 255) {
        fclose(f);
        return NULL;
    }
    fgetc(f); /* the single whitespace after maxval */
    channels = magic[1] == '6' ? 3 : 1;
    size = (size_t)fields[0] * (size_t)fields[1] * channels;
    pixels = (unsigned char *)malloc(size);
    if (!pixels || fread(pixels, 1, size, f) != size) {
        free(pixels);
        fclose(f);
        return NULL;
    }
    fclose(f);
    *width = fields[0];
    *height = fields[1];
    *format = channels == 3 ? SLFACE_PIXEL_RGB24 : SLFACE_PIXEL_GRAY8;
    return pixels;
}

static int report(const char *what, int status) {
    if (status != SLFACE_OK) fprintf(stderr, "face_components: %s: %s (%s)\n", what, slface_last_error(),
                                     slface_status_name(status));
    return status == SLFACE_OK;
}

/* The three components on one face found in the image. */
static int describe(const slface_head_pose *svr, const slface_landmark_ensemble *lem, const unsigned char *pixels,
                    int width, int height, slface_pixel_format format, const slface_face *face) {
    const size_t stride = (size_t)width * (format == SLFACE_PIXEL_RGB24 ? 3 : 1);
    double yaw, pitch, roll, features[SLFACE_FEATURE_COUNT];
    slface_point extended[SLFACE_EXTENDED_POINT_COUNT];
    int source[SLFACE_EXTENDED_POINT_COUNT], from_lem = 0, i;
    size_t n = 0, k;

    printf("pnp_yaw_pitch_roll %.2f %.2f %.2f\n", face->yaw, face->pitch, face->roll);
    if (!report("head_pose_estimate", slface_head_pose_estimate(svr, pixels, width, height, stride, format,
                                                                face->shape, &face->box, &yaw, &pitch, &roll)))
        return 0;
    printf("svr_yaw_pitch_roll %.2f %.2f %.2f\n", yaw, pitch, roll);
    if (!report("landmark_ensemble_locate", slface_landmark_ensemble_locate(lem, pixels, width, height, stride, format,
                                                                            face->shape, extended, source)))
        return 0;
    for (i = 0; i < SLFACE_EXTENDED_POINT_COUNT; ++i) from_lem += source[i] == SLFACE_SOURCE_LEM;
    printf("lem_points_measured %d of %d\n", from_lem, SLFACE_EXTENDED_POINT_COUNT);
    /* The features of the analyzer's own 22 points (its default method) and its 68. */
    if (!report("facial_features",
                slface_facial_features(face->extended, face->shape, features, SLFACE_FEATURE_COUNT, &n)))
        return 0;
    for (k = 0; k < n; ++k)
        if (isnan(features[k]))
            printf("%s unmeasured\n", slface_feature_name(k));
        else
            printf("%s %.4f\n", slface_feature_name(k), features[k]);
    return 1;
}

int main(int argc, char **argv) {
    unsigned char *pixels;
    int width = 0, height = 0, ok = 1;
    slface_pixel_format format = SLFACE_PIXEL_GRAY8;
    slface_analyzer *analyzer = NULL;
    slface_head_pose *svr = NULL;
    slface_landmark_ensemble *lem = NULL;
    const slface_face *faces = NULL;
    size_t count = 0, i;

    if (argc != 2) {
        fprintf(stderr, "usage: %s IMAGE.ppm|IMAGE.pgm\n", argv[0]);
        return 1;
    }
    pixels = read_pnm(argv[1], &width, &height, &format);
    if (!pixels) {
        fprintf(stderr, "face_components: %s is not a readable binary PPM/PGM\n", argv[1]);
        return 1;
    }
    ok = report("analyzer_create2", slface_analyzer_create2(&analyzer, NULL)) &&
         report("head_pose_create", slface_head_pose_create(&svr, "svr", NULL, NULL)) &&
         report("landmark_ensemble_create", slface_landmark_ensemble_create(&lem, "lem")) &&
         report("analyze_image", slface_analyze_image(analyzer, pixels, width, height,
                                                      (size_t)width * (format == SLFACE_PIXEL_RGB24 ? 3 : 1), format,
                                                      &faces, &count));
    for (i = 0; ok && i < count; ++i) {
        printf("face %lu\n", (unsigned long)i);
        ok = describe(svr, lem, pixels, width, height, format, &faces[i]);
    }
    slface_landmark_ensemble_destroy(lem);
    slface_head_pose_destroy(svr);
    slface_analyzer_destroy(analyzer); /* the faces go with it */
    free(pixels);
    return ok ? 0 : 1;
}
