/* fuzz_capi_image: slface_analyze_image, the C ABI's image entry point, called from C as a C
 * user calls it, with one analyzer made in LLVMFuzzerInitialize from the real models
 * ($SLFACE_MODELS_DIR, $SLFACE_SHAPE_PREDICTOR or dlib's default predictor).
 *
 * The input's first bytes choose width, height, stride and the pixel format; the rest are the
 * pixels. Byte 0 picks how the parameters are read (mode = byte 0 % 4):
 *   0  small:  width 1 + b1 % 128, height 1 + b2 % 128, stride = width * bytes per pixel + b3 % 16,
 *              format b4 % 8 (5..7 are not formats);
 *   1  raw:    width, height as any int32, stride any uint64, format any int32 (little endian);
 *   2  small sizes as in 0, stride any uint64;
 *   3  small sizes as in 0, format any int32.
 *
 * What the ABI promises (capi/include/slface/slface.h) and is checked here:
 *  - width or height <= 0, an unknown format, stride < width * bytes per pixel: the call
 *    returns SLFACE_E_INVALID_ARGUMENT *without reading the pixels*. The harness passes a
 *    pointer to a page that cannot be read, so a read is a crash.
 *  - valid parameters: the caller's duty is a buffer of (height - 1) * stride + width * bytes
 *    per pixel bytes (the header's "rows ... stride bytes apart"). The harness gives exactly
 *    that (heap, so ASan sees a read past it) for images of at most 128 x 128 (the whole
 *    pipeline runs on them: some 0.3 s each under ASan) with at most max_pixel_bytes, and
 *    skips larger claims, which it cannot honour. (When the header documents a pixel limit,
 *    SLFACE_MAX_IMAGE_PIXELS, larger claims must be refused unread, and are fuzzed as above.)
 *  - the result: SLFACE_OK with faces == NULL exactly when count == 0, finite boxes; on failure
 *    faces and count untouched, a non-empty slface_last_error(), and never SLFACE_E_INTERNAL
 *    (a bug by definition).
 * Anything else (a crash, a sanitizer report, a timeout, unbounded memory) is a finding too. */
#define _DEFAULT_SOURCE 1
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "slface/slface.h"

static slface_analyzer *analyzer = NULL;
static const uint8_t *unreadable = NULL; /* a PROT_NONE page */

enum { max_side = 128, max_pixel_bytes = 128 * 1024 };

static void finding(const char *what, int status) {
    fprintf(stderr, "\n==== slface fuzz finding: %s (status %s, last error \"%s\")\n", what, slface_status_name(status),
            slface_last_error());
    fflush(stderr);
    abort();
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
    (void)argc;
    (void)argv;
    if (analyzer) return 0; /* the regression test may call it more than once */
    int status = slface_analyzer_create(&analyzer, NULL);
    if (status != SLFACE_OK) {
        fprintf(stderr, "fuzz_capi_image: cannot create the analyzer: %s\n"
                        "  (set SLFACE_MODELS_DIR to the source tree's models/ and, if dlib's predictor is not at\n"
                        "  /usr/share/dlib/shape_predictor_68_face_landmarks.dat, SLFACE_SHAPE_PREDICTOR)\n",
                slface_last_error());
        exit(1);
    }
    void *page = mmap(NULL, 4096, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (page == MAP_FAILED) {
        perror("fuzz_capi_image: mmap");
        exit(1);
    }
    unreadable = (const uint8_t *)page;
    return 0;
}

static uint32_t u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t u64(const uint8_t *p) { return (uint64_t)u32(p) | (uint64_t)u32(p + 4) << 32; }
static int32_t i32(const uint8_t *p) {
    uint32_t u = u32(p);
    int32_t v;
    memcpy(&v, &u, sizeof v);
    return v;
}

static int bytes_per_pixel(int32_t format) {
    switch (format) {
    case SLFACE_PIXEL_GRAY8: return 1;
    case SLFACE_PIXEL_RGB24:
    case SLFACE_PIXEL_BGR24: return 3;
    case SLFACE_PIXEL_RGBA32:
    case SLFACE_PIXEL_BGRA32: return 4;
    default: return 0;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    enum { header_size = 21 };
    if (size < header_size) return 0;
    const int mode = data[0] % 4;
    int32_t width = 1 + data[1] % max_side, height = 1 + data[2] % max_side, format = data[4] % 8;
    uint64_t stride;
    if (mode == 1) {
        width = i32(data + 1);
        height = i32(data + 5);
        format = i32(data + 17);
    } else if (mode == 3) {
        format = i32(data + 17);
    }
    const int bpp = bytes_per_pixel(format);
    if (mode == 1 || mode == 2)
        stride = u64(data + 9);
    else
        stride = (uint64_t)width * (uint64_t)(bpp ? bpp : 1) + data[3] % 16;
    const uint8_t *pixels = data + header_size;
    const size_t pixel_count = size - header_size;

    /* The documented checks, done before any pixel is read. */
    int refuse = width <= 0 || height <= 0 || bpp == 0 || stride < (uint64_t)width * (uint64_t)bpp;
    uint64_t needed = 0; /* the bytes the parameters claim */
    if (!refuse) {
        const uint64_t row = (uint64_t)width * (uint64_t)bpp;
        if ((uint64_t)(height - 1) > (UINT64_MAX - row) / (stride ? stride : 1))
            needed = UINT64_MAX;
        else
            needed = (uint64_t)(height - 1) * stride + row;
#ifdef SLFACE_MAX_IMAGE_PIXELS
        if ((uint64_t)width * (uint64_t)height > (uint64_t)SLFACE_MAX_IMAGE_PIXELS) refuse = 1;
#endif
    }
    if (!refuse && (needed > max_pixel_bytes || width > max_side || height > max_side)) return 0; /* cannot honour */
    if (stride > SIZE_MAX) return 0; /* not representable on this platform */

    uint8_t *buffer = NULL;
    const uint8_t *given = unreadable;
    if (!refuse) {
        buffer = (uint8_t *)malloc((size_t)needed);
        if (!buffer) return 0;
        /* The pixels: the input's rest, repeated (an empty rest gives black). */
        for (size_t i = 0; i < (size_t)needed; ++i) buffer[i] = pixel_count ? pixels[i % pixel_count] : 0;
        given = buffer;
    }

    const slface_face *sentinel_faces = (const slface_face *)&analyzer; /* any non-NULL marker */
    const slface_face *faces = sentinel_faces;
    size_t count = (size_t)-1;
    slface_clear_error();
    const int status = slface_analyze_image(analyzer, given, width, height, (size_t)stride, (slface_pixel_format)format,
                                            &faces, &count);
    if (refuse) {
        if (status != SLFACE_E_INVALID_ARGUMENT) finding("invalid parameters not refused with SLFACE_E_INVALID_ARGUMENT", status);
    } else if (status == SLFACE_OK) {
        if ((faces == NULL) != (count == 0)) finding("faces and count disagree", status);
        for (size_t i = 0; i < count; ++i)
            if (!isfinite(faces[i].box.x) || !isfinite(faces[i].box.y) || !isfinite(faces[i].box.width) ||
                !isfinite(faces[i].box.height))
                finding("a face box that is not finite", status);
    } else if (status == SLFACE_E_INTERNAL) {
        finding("SLFACE_E_INTERNAL for valid parameters", status);
    }
    if (status != SLFACE_OK) {
        if (faces != sentinel_faces || count != (size_t)-1) finding("out-params written on failure", status);
        if (slface_last_error()[0] == '\0') finding("a failure without a message", status);
    }
    free(buffer);
    return 0;
}
