/*
 * A tool with its own decoder, in plain C99: decodes a video with FFmpeg's libavformat,
 * libavcodec and libswscale, pushes every frame through slface_stream and writes the complete
 * ELAN export (slface_track_write_eaf2 with the time series), as `slface annotate VIDEO -o
 * OUT.eaf` writes it. tests/capi_stream_compare.cmake then compares the two exports.
 *
 *   test_capi_stream VIDEO OUT.eaf [OPENCV_FRAMES.ppm]
 *
 * To get the analyzer's very input, frames are decoded as OpenCV 4.6's FFmpeg back end
 * (modules/videoio/src/cap_ffmpeg_impl.hpp, CvCapture_FFMPEG) decodes them:
 *   - the first video stream of the file, its decoder with thread_count = min(cores, 16);
 *   - each decoded picture converted to BGR24 by sws_getCachedContext(coded_width x
 *     coded_height, the picture's format -> the same size, AV_PIX_FMT_BGR24, SWS_BICUBIC) into
 *     a buffer of coded_width x coded_height (av_frame_get_buffer, align 32), of which the
 *     stream's width x height are the frame;
 *   - the frame's time (CAP_PROP_POS_MSEC): its pts, or its pkt_dts when the pts is missing or
 *     0, minus the stream's start_time, times the time base, in ms; then as
 *     slface::VideoReader takes it: that time while it is >= 0 and ascends, else the previous
 *     time + 1000 / fps (0 for the first frame);
 *   - fps (CAP_PROP_FPS): the stream's avg_frame_rate, else av_guess_frame_rate, else
 *     1 / time_base.
 * OPENCV_FRAMES.ppm, when given, holds the first frames as OpenCV decodes them (slface_to_ppm
 * --frames): the program first checks that its own pixels are the same, and says how many
 * bytes differ if they are not.
 *
 * Prints what it did; exits 0 when the export was written (and the pixels matched), else 1.
 */
#define _POSIX_C_SOURCE 200809L

#include <slface/slface.h>

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/frame.h>
#include <libswscale/swscale.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The decoder of one file, as OpenCV's FFmpeg back end sets it up. */
struct decoder {
    AVFormatContext *format;
    AVCodecContext *codec;
    AVStream *stream;
    int stream_index;
    AVPacket *packet;
    AVFrame *picture;
    AVFrame *bgr;
    struct SwsContext *scaler;
    int at_end; /* the flush packet has been sent */
    double fps;
    double last_time_ms;
};

static double r2d(AVRational r) { return r.num == 0 || r.den == 0 ? 0.0 : (double)r.num / (double)r.den; }

static int decoder_open(struct decoder *d, const char *path) {
    const AVCodec *codec;
    unsigned i;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    memset(d, 0, sizeof *d);
    d->stream_index = -1;
    d->last_time_ms = -1.0;
    if (avformat_open_input(&d->format, path, NULL, NULL) < 0 || avformat_find_stream_info(d->format, NULL) < 0)
        return 0;
    for (i = 0; i < d->format->nb_streams && d->stream_index < 0; ++i)
        if (d->format->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_VIDEO) d->stream_index = (int)i;
    if (d->stream_index < 0) return 0;
    d->stream = d->format->streams[d->stream_index];
    codec = avcodec_find_decoder(d->stream->codecpar->codec_id);
    if (!codec || !(d->codec = avcodec_alloc_context3(codec))) return 0;
    d->codec->thread_count = (int)(cores < 1 ? 1 : cores > 16 ? 16 : cores);
    if (avcodec_parameters_to_context(d->codec, d->stream->codecpar) < 0 || avcodec_open2(d->codec, codec, NULL) < 0)
        return 0;
    d->packet = av_packet_alloc();
    d->picture = av_frame_alloc();
    d->bgr = av_frame_alloc();
    if (!d->packet || !d->picture || !d->bgr) return 0;
    d->fps = r2d(d->stream->avg_frame_rate);
    if (d->fps < 0.000025) d->fps = r2d(av_guess_frame_rate(d->format, d->stream, NULL));
    if (d->fps < 0.000025) d->fps = 1.0 / r2d(d->stream->time_base);
    return 1;
}

/* The container's frame count as OpenCV gives it (CAP_PROP_FRAME_COUNT, get_total_frames). */
static int64_t decoder_frame_count(const struct decoder *d) {
    double sec;
    if (d->stream->nb_frames > 0) return d->stream->nb_frames;
    sec = (double)d->format->duration / (double)AV_TIME_BASE;
    if (sec < 0.000025) sec = (double)d->stream->duration * r2d(d->stream->time_base);
    return (int64_t)floor(sec * d->fps + 0.5);
}

static void decoder_close(struct decoder *d) {
    sws_freeContext(d->scaler);
    av_frame_free(&d->bgr);
    av_frame_free(&d->picture);
    av_packet_free(&d->packet);
    avcodec_free_context(&d->codec);
    avformat_close_input(&d->format);
}

/* The next picture in d->picture; 0 at the end (or on an error: the decodable part ends). */
static int decoder_next_picture(struct decoder *d) {
    for (;;) {
        int ret = avcodec_receive_frame(d->codec, d->picture);
        if (ret >= 0) return 1;
        if (ret != AVERROR(EAGAIN) || d->at_end) return 0;
        ret = av_read_frame(d->format, d->packet);
        if (ret == AVERROR(EAGAIN)) continue;
        if (ret < 0) { /* the end: flush the frames the decoder still holds */
            d->at_end = 1;
            if (avcodec_send_packet(d->codec, NULL) < 0) return 0;
            continue;
        }
        if (d->packet->stream_index == d->stream_index && avcodec_send_packet(d->codec, d->packet) < 0) {
            av_packet_unref(d->packet);
            return 0;
        }
        av_packet_unref(d->packet);
    }
}

/* The picture as BGR24 (d->bgr, width x height of the stream at its top left) and its time. */
static int decoder_to_bgr(struct decoder *d, double *time_ms) {
    const int bw = d->codec->coded_width, bh = d->codec->coded_height;
    int64_t pts = d->picture->pts != AV_NOPTS_VALUE && d->picture->pts != 0 ? d->picture->pts : d->picture->pkt_dts;
    double pos = 0.0, step = d->fps > 0 ? 1000.0 / d->fps : 40.0;
    if (!d->scaler) {
        d->scaler = sws_getCachedContext(NULL, bw, bh, (enum AVPixelFormat)d->picture->format, bw, bh,
                                         AV_PIX_FMT_BGR24, SWS_BICUBIC, NULL, NULL, NULL);
        d->bgr->format = AV_PIX_FMT_BGR24;
        d->bgr->width = bw;
        d->bgr->height = bh;
        if (!d->scaler || av_frame_get_buffer(d->bgr, 32) != 0) return 0;
    }
    sws_scale(d->scaler, (const uint8_t *const *)d->picture->data, d->picture->linesize, 0, d->picture->height,
              d->bgr->data, d->bgr->linesize);
    if (pts != AV_NOPTS_VALUE)
        pos = (double)(pts - d->stream->start_time) * r2d(d->stream->time_base) * 1000.0;
    *time_ms = (pos >= 0 && pos > d->last_time_ms) ? pos : (d->last_time_ms < 0 ? 0.0 : d->last_time_ms + step);
    d->last_time_ms = *time_ms;
    return 1;
}

/* One image of a multi-image binary PPM (P6); 0 at its end. `rgb` is malloc'd by the caller
 * with room for width * height * 3 bytes once the first header is read (*rgb NULL). */
static int read_ppm(FILE *f, unsigned char **rgb, int *width, int *height) {
    int w = 0, h = 0, maxval = 0;
    char magic[3] = {0, 0, 0};
    size_t size;
    if (fscanf(f, "%2s %d %d %d", magic, &w, &h, &maxval) != 4 || strcmp(magic, "P6") != 0 || maxval != 255)
        return 0;
    fgetc(f);
    size = (size_t)w * (size_t)h * 3;
    if (!*rgb) *rgb = (unsigned char *)malloc(size);
    if (!*rgb || (*width && (*width != w || *height != h))) return 0;
    *width = w;
    *height = h;
    return fread(*rgb, 1, size, f) == size;
}

/* How many bytes of the decoded frame differ from OpenCV's (RGB in the PPM), and the largest
 * difference. */
static long compare_frame(const struct decoder *d, const unsigned char *rgb, int width, int height, int *largest) {
    long differ = 0;
    int x, y, c;
    for (y = 0; y < height; ++y)
        for (x = 0; x < width; ++x)
            for (c = 0; c < 3; ++c) {
                int ours = d->bgr->data[0][(size_t)y * (size_t)d->bgr->linesize[0] + (size_t)x * 3 + (size_t)(2 - c)];
                int theirs = rgb[((size_t)y * (size_t)width + (size_t)x) * 3 + (size_t)c];
                int diff = abs(ours - theirs);
                if (diff) ++differ;
                if (diff > *largest) *largest = diff;
            }
    return differ;
}

static int fail_with(const char *what, int status) {
    fprintf(stderr, "test_capi_stream: %s: %s (%s)\n", what, slface_status_name(status), slface_last_error());
    return 1;
}

int main(int argc, char **argv) {
    struct decoder d;
    slface_analyzer *analyzer = NULL;
    slface_stream *stream = NULL;
    slface_track *track = NULL;
    slface_eaf_options2 eaf = SLFACE_EAF_OPTIONS2_INIT;
    FILE *reference = NULL;
    unsigned char *rgb = NULL;
    int ref_width = 0, ref_height = 0, status, pixels_ok = 1;
    long frames = 0, checked = 0, differing = 0;
    int largest = 0;

    if (argc != 3 && argc != 4) {
        fprintf(stderr, "usage: test_capi_stream VIDEO OUT.eaf [OPENCV_FRAMES.ppm]\n");
        return 1;
    }
    if (!decoder_open(&d, argv[1])) {
        fprintf(stderr, "test_capi_stream: %s: cannot open or decode\n", argv[1]);
        decoder_close(&d);
        return 1;
    }
    if (argc == 4 && !(reference = fopen(argv[3], "rb"))) {
        fprintf(stderr, "test_capi_stream: cannot read %s\n", argv[3]);
        decoder_close(&d);
        return 1;
    }
    printf("%s: %dx%d, %.3f fps, %lld frames in the container, time base %d/%d, start time %lld\n", argv[1],
           d.stream->codecpar->width, d.stream->codecpar->height, d.fps, (long long)decoder_frame_count(&d),
           d.stream->time_base.num, d.stream->time_base.den, (long long)d.stream->start_time);
    if ((status = slface_analyzer_create2(&analyzer, NULL)) != SLFACE_OK) return fail_with("analyzer_create2", status);
    if ((status = slface_stream_create(analyzer, argv[1], d.fps, decoder_frame_count(&d), &stream)) != SLFACE_OK)
        return fail_with("stream_create", status);
    printf("latency %d frames\n", slface_stream_latency(stream));

    while (decoder_next_picture(&d)) {
        double time_ms = 0.0;
        if (!decoder_to_bgr(&d, &time_ms)) {
            fprintf(stderr, "test_capi_stream: frame %ld: cannot convert to BGR24\n", frames);
            return 1;
        }
        if (reference && read_ppm(reference, &rgb, &ref_width, &ref_height)) {
            long n = compare_frame(&d, rgb, d.stream->codecpar->width, d.stream->codecpar->height, &largest);
            ++checked;
            differing += n;
            if (n) pixels_ok = 0;
        }
        status = slface_stream_push(stream, d.bgr->data[0], d.stream->codecpar->width, d.stream->codecpar->height,
                                    (size_t)d.bgr->linesize[0], SLFACE_PIXEL_BGR24, time_ms);
        if (status != SLFACE_OK) return fail_with("stream_push", status);
        ++frames;
        if (frames % 500 == 0) {
            printf("  %ld frames pushed, %lu final\n", frames,
                   (unsigned long)slface_track_frame_count(slface_stream_track(stream)));
            fflush(stdout);
        }
    }
    if (reference)
        printf("pixels: %ld frames compared with OpenCV's, %ld bytes differ (largest difference %d)\n", checked,
               differing, largest);
    if ((status = slface_stream_finish(stream, &track)) != SLFACE_OK) return fail_with("stream_finish", status);
    printf("%ld frames pushed, a face in %lu\n", frames, (unsigned long)slface_track_faces_found(track));
    /* The frames went to the track, not a copy of them: the stream's own track is empty now. */
    if (slface_track_frame_count(track) != (size_t)frames || slface_track_frame_count(slface_stream_track(stream)) != 0) {
        fprintf(stderr, "test_capi_stream: after finish the track has %lu frames and the stream %lu (expected %ld and 0)\n",
                (unsigned long)slface_track_frame_count(track),
                (unsigned long)slface_track_frame_count(slface_stream_track(stream)), frames);
        return 1;
    }
    eaf.overwrite = 1;
    if ((status = slface_track_write_eaf2(track, argv[2], &eaf)) != SLFACE_OK) return fail_with("write_eaf2", status);
    printf("wrote %s\n", argv[2]);

    slface_track_destroy(track);
    slface_stream_destroy(stream);
    slface_analyzer_destroy(analyzer);
    decoder_close(&d);
    free(rgb);
    if (reference) fclose(reference);
    return pixels_ok && (!reference || checked > 0) ? 0 : 1;
}
