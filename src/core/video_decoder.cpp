// The FFmpeg decoder of VideoReader: OpenCV 4.6's CvCapture_FFMPEG (open, grabFrame,
// retrieveFrame, getProperty) step by step, the decoder's thread count aside. Where OpenCV's
// steps could read out of bounds or crash on a damaged stream, this one ends the file instead
// (marked below).
#include "video_decoder.hpp"

#include <unistd.h>

#include <cmath>
#include <mutex>

#include <opencv2/core.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libavutil/frame.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

namespace slface {
namespace detail {

namespace {

double r2d(AVRational r) { return r.num == 0 || r.den == 0 ? 0.0 : double(r.num) / double(r.den); }

constexpr double eps_zero = 0.000025;   // OpenCV's
constexpr int max_attempts = 1 << 9;    // grabFrame's max_number_of_attempts

// FFmpeg's log level, as OpenCV's back end sets it for the whole process (AV_LOG_ERROR).
void init_ffmpeg_logging() {
    static std::once_flag once;
    std::call_once(once, [] { av_log_set_level(AV_LOG_ERROR); });
}

// Every plane of `f` that has its own buffer holds `rows` rows (the luma plane's count) of
// its line size.
bool planes_hold(const AVFrame& f, int rows) {
    const AVPixFmtDescriptor* desc = av_pix_fmt_desc_get(AVPixelFormat(f.format));
    if (!desc) return false;
    for (int p = 0; p < AV_NUM_DATA_POINTERS && f.data[p]; ++p) {
        if (!f.buf[p] || f.linesize[p] <= 0) continue;  // planes sharing one buffer, flipped rows
        if (p == 1 && (desc->flags & AV_PIX_FMT_FLAG_PAL)) continue;  // the palette
        const int n = (p == 1 || p == 2) ? AV_CEIL_RSHIFT(rows, desc->log2_chroma_h) : rows;
        const std::uint8_t* begin = f.buf[p]->data;
        if (f.data[p] < begin || std::size_t(f.data[p] - begin) + std::size_t(f.linesize[p]) * std::size_t(n) > f.buf[p]->size)
            return false;
    }
    return true;
}

}  // namespace

int online_processors() {
    const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1 : n > 64 ? 64 : int(n);
}

int automatic_decoder_threads(int width, int height) {
    return std::int64_t(width) * height <= std::int64_t(720) * 576 ? 1 : online_processors();
}

struct VideoDecoder::Impl {
    AVFormatContext* format = nullptr;
    AVCodecContext* codec = nullptr;
    AVStream* stream = nullptr;
    int stream_index = -1;
    AVPacket* packet = nullptr;
    AVFrame* picture = nullptr;
    SwsContext* scaler = nullptr;
    cv::Mat coded;  // BGR at the coded size, rows aligned as av_frame_get_buffer(32) aligns them
    Properties props;
    int frame_width = 0, frame_height = 0;  // the decoded frame's size before rotation
    std::int64_t frames = 0;                // grabFrame's frame_number
    int threads = 1;
    bool damaged = false;

    ~Impl() {
        sws_freeContext(scaler);
        av_frame_free(&picture);
        av_packet_free(&packet);
        avcodec_free_context(&codec);
        if (format) avformat_close_input(&format);
    }

    double fps() const {
        double f = r2d(stream->avg_frame_rate);
        if (f < eps_zero) f = 1.0 / r2d(stream->time_base);
        return f;
    }

    // get_total_frames, kept to (0, 1e15): 0 for a count that is missing, negative or absurd.
    std::int64_t total_frames() const {
        double n = double(stream->nb_frames);
        if (stream->nb_frames == 0) {
            double sec = double(format->duration) / double(AV_TIME_BASE);
            if (sec < eps_zero) sec = double(stream->duration) * r2d(stream->time_base);
            n = std::floor(sec * fps() + 0.5);
        }
        return std::isfinite(n) && n > 0 && n < 1e15 ? std::int64_t(n) : 0;
    }

    int rotation() const {
        const auto* matrix = reinterpret_cast<const std::int32_t*>(
            av_stream_get_side_data(stream, AV_PKT_DATA_DISPLAYMATRIX, nullptr));
        if (!matrix) return 0;
        const double degrees = av_display_rotation_get(matrix);
        if (!std::isfinite(degrees)) return 0;  // a degenerate matrix (OpenCV: cvRound(NaN))
        int angle = cvRound(degrees) % 360;
        return angle < 0 ? angle + 360 : angle;
    }

    bool open(const char* path, int threads) {
        init_ffmpeg_logging();
        if (avformat_open_input(&format, path, nullptr, nullptr) < 0) return false;
        if (avformat_find_stream_info(format, nullptr) < 0) return false;
        for (unsigned i = 0; i < format->nb_streams; ++i) {
            const AVCodecParameters* par = format->streams[i]->codecpar;
            if (par->codec_type != AVMEDIA_TYPE_VIDEO) continue;
            // OpenCV takes the first video stream and fails when it cannot be opened.
            const AVCodec* decoder = avcodec_find_decoder(par->codec_id);
            if (!decoder || !(codec = avcodec_alloc_context3(decoder))) return false;
            this->threads = threads > 0 ? threads : automatic_decoder_threads(par->width, par->height);
            codec->thread_count = this->threads;
            if (avcodec_parameters_to_context(codec, par) < 0 || avcodec_open2(codec, decoder, nullptr) < 0) return false;
            // The container's size wins over the decoder's (OpenCV: "decoder can sometimes alter it").
            if (par->width && codec->width != par->width) codec->width = par->width;
            if (par->height && codec->height != par->height) codec->height = par->height;
            stream_index = int(i);
            stream = format->streams[i];
            break;
        }
        if (!stream) return false;
        packet = av_packet_alloc();
        picture = av_frame_alloc();
        if (!packet || !picture) return false;
        frame_width = codec->width;
        frame_height = codec->height;
        props.rotation = rotation();
        const bool turned = props.rotation % 180 != 0;
        props.width = turned ? frame_height : frame_width;
        props.height = turned ? frame_width : frame_height;
        props.fps = fps();
        props.frame_count = total_frames();
        return true;
    }

    // grabFrame: the next picture from the decoder, reading packets as it needs them.
    bool grab() {
        if (stream->nb_frames > 0 && frames > stream->nb_frames) return false;
        bool valid = avcodec_receive_frame(codec, picture) >= 0;
        int errors = 0;
        while (!valid) {
            av_packet_unref(packet);
            int ret = av_read_frame(format, packet);
            if (ret == AVERROR(EAGAIN)) continue;
            if (ret == AVERROR_EOF) {  // flush the frames the decoder still holds
                packet->data = nullptr;
                packet->size = 0;
                packet->stream_index = stream_index;
            }
            if (packet->stream_index != stream_index) {
                av_packet_unref(packet);
                if (++errors > max_attempts) break;
                continue;
            }
            if (avcodec_send_packet(codec, packet) < 0) {
                // After the flush packet this is the end; before it, a stream the decoder
                // refuses: the rest is lost.
                if (ret != AVERROR_EOF) damaged = true;
                break;
            }
            ret = avcodec_receive_frame(codec, picture);
            if (ret >= 0) {
                valid = true;
            } else if (ret != AVERROR(EAGAIN) && ++errors > max_attempts) {
                damaged = true;
                break;
            }
        }
        if (valid) ++frames;
        return valid;
    }

    // retrieveFrame: the picture converted to BGR at its coded size (sws_getCachedContext,
    // SWS_BICUBIC), the stream's width x height of it, turned as rotateFrame turns it.
    bool retrieve(cv::Mat& out) {
        if (!picture->data[0]) return false;
        const int cw = codec->coded_width, ch = codec->coded_height;
        // A frame larger than its coded size, or planes smaller than the coded size (OpenCV
        // would read past them): the file ends here.
        if (cw < frame_width || ch < frame_height || frame_width <= 0 || frame_height <= 0 || !planes_hold(*picture, ch)) {
            damaged = true;
            return false;
        }
        if (converts_in_place()) return convert_in_place(out);
        // OpenCV keeps the context of the first frame; a stream that changes its format or
        // coded size on the way gets a new one here (OpenCV would convert with the old one).
        scaler = sws_getCachedContext(scaler, cw, ch, AVPixelFormat(picture->format), cw, ch, AV_PIX_FMT_BGR24,
                                      SWS_BICUBIC, nullptr, nullptr, nullptr);
        if (!scaler) {
            damaged = true;
            return false;
        }
        const int step = (cw * 3 + 31) & ~31;
        // One row more than needed: room for what SIMD conversion may touch past the last row
        // (av_frame_get_buffer pads its buffers too).
        if (coded.rows != ch + 1 || coded.cols != step) coded.create(ch + 1, step, CV_8UC1);
        cv::Mat rows(ch, cw, CV_8UC3, coded.data, std::size_t(step));
        std::uint8_t* dst[4] = {rows.data, nullptr, nullptr, nullptr};
        int dst_step[4] = {step, 0, 0, 0};
        sws_scale(scaler, picture->data, picture->linesize, 0, ch, dst, dst_step);
        const cv::Mat frame = rows(cv::Rect(0, 0, frame_width, frame_height));
        switch (props.rotation) {
        case 90: cv::rotate(frame, out, cv::ROTATE_90_CLOCKWISE); break;
        case 270: cv::rotate(frame, out, cv::ROTATE_90_COUNTERCLOCKWISE); break;
        case 180: cv::rotate(frame, out, cv::ROTATE_180); break;
        default: out = frame.clone();
        }
        return true;
    }

    // 4:2:0 frames (nearly all H.264, VP8, VP9 and MPEG-4 video) whose width is a multiple of
    // 8 and height even, not turned: libswscale converts them pixel by pixel, in blocks of 8
    // pixels and pairs of rows, so converting only the frame's own width x height gives the
    // pixels that the coded size's conversion then cropped gives (tests/video.test.cpp), and
    // it can write straight into the frame: no buffer of the coded size, no copy out of it.
    bool converts_in_place() const {
        const auto format = AVPixelFormat(picture->format);
        return props.rotation == 0 && (format == AV_PIX_FMT_YUV420P || format == AV_PIX_FMT_YUVJ420P) &&
               frame_width % 8 == 0 && frame_height % 2 == 0;
    }

    bool convert_in_place(cv::Mat& out) {
        scaler = sws_getCachedContext(scaler, frame_width, frame_height, AVPixelFormat(picture->format), frame_width,
                                      frame_height, AV_PIX_FMT_BGR24, SWS_BICUBIC, nullptr, nullptr, nullptr);
        if (!scaler) {
            damaged = true;
            return false;
        }
        // A new Mat with rows to spare below the frame: the SIMD conversion works in blocks of
        // 16 pixels and writes 24 bytes past a row's end where the width is not a multiple of
        // 16 (FFmpeg 5.1's SSSE3 code, measured). A row's spill is overwritten by the next row;
        // the last row's falls in the spare ones (at least 256 bytes, for wider registers).
        const int spare = 1 + 256 / (3 * frame_width);
        const cv::Mat padded(frame_height + spare, frame_width, CV_8UC3);
        out = padded.rowRange(0, frame_height);  // continuous: whole rows of a continuous Mat
        std::uint8_t* dst[4] = {out.data, nullptr, nullptr, nullptr};
        int dst_step[4] = {int(out.step), 0, 0, 0};
        sws_scale(scaler, picture->data, picture->linesize, 0, frame_height, dst, dst_step);
        return true;
    }

    // The picture's time: CAP_PROP_POS_MSEC's rule (the pts where it is set and not 0, else
    // the pkt_dts, from the stream's start), for every frame. (OpenCV leaves it unset, so 0,
    // for a frame the decoder hands over before a packet is read, as at the flush at the end.)
    double time_ms() const {
        const std::int64_t pts = picture->pts != AV_NOPTS_VALUE && picture->pts != 0 ? picture->pts : picture->pkt_dts;
        if (pts == AV_NOPTS_VALUE) return -1.0;
        const std::int64_t start = stream->start_time == AV_NOPTS_VALUE ? 0 : stream->start_time;
        return double(pts - start) * r2d(stream->time_base) * 1000.0;
    }
};

VideoDecoder::VideoDecoder() = default;
VideoDecoder::~VideoDecoder() = default;

bool VideoDecoder::open(const std::string& path, int threads) {
    impl_ = std::make_unique<Impl>();
    if (impl_->open(path.c_str(), threads < 0 ? 0 : threads)) return true;
    impl_.reset();
    return false;
}

const VideoDecoder::Properties& VideoDecoder::properties() const {
    static const Properties none;
    return impl_ ? impl_->props : none;
}

bool VideoDecoder::read(cv::Mat& bgr, double& time_ms) {
    if (!impl_ || !impl_->grab() || !impl_->retrieve(bgr)) return false;
    time_ms = impl_->time_ms();
    return true;
}

int VideoDecoder::threads() const { return impl_ ? impl_->threads : 0; }

bool VideoDecoder::damaged() const { return impl_ && impl_->damaged; }

}  // namespace detail
}  // namespace slface
