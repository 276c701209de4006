// A video file decoded with FFmpeg's own libraries (libavformat, libavcodec, libswscale) as
// OpenCV 4.6's FFmpeg back end decodes it (modules/videoio/src/cap_ffmpeg_impl.hpp and
// cap_ffmpeg.cpp, the cv::VideoCapture of CAP_FFMPEG), the same pixels frame by frame
// (tests/video.test.cpp compares them), with one thing OpenCV does not let a caller choose:
// how many threads the decoder runs. OpenCV runs as many as the machine has cores, which on
// small frames costs more CPU than it saves (docs/RESULTS.md, Whole corpora).
// Private to the core library: VideoReader is the public face.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "slface/core/export.hpp"

namespace slface {
namespace detail {

class SLFACE_API VideoDecoder {
public:
    /// What OpenCV's CAP_PROP_FRAME_WIDTH, _HEIGHT, _FPS and _FRAME_COUNT give before a frame
    /// is read (width and height swapped for a stream turned by 90 or 270 degrees).
    struct Properties {
        int width = 0;
        int height = 0;
        double fps = 0.0;
        std::int64_t frame_count = 0;  ///< the container's count, or its duration times fps; may be 0
        int rotation = 0;              ///< the stream's display matrix, degrees in [0, 360)
    };

    /// Opens the first video stream of `path` with a decoder of `threads` threads; 0 chooses
    /// by the stream's frame size (automatic_decoder_threads).
    /// Returns false (and leaves the decoder closed) where FFmpeg cannot open the file, finds
    /// no video stream in it, or has no decoder for it.
    bool open(const std::string& path, int threads);
    VideoDecoder();
    ~VideoDecoder();
    VideoDecoder(const VideoDecoder&) = delete;
    VideoDecoder& operator=(const VideoDecoder&) = delete;

    const Properties& properties() const;

    /// The next frame as 8-bit BGR (a new, continuous Mat, turned upright by the stream's
    /// rotation as OpenCV turns it) and its presentation time in ms from the stream's start
    /// (the frame's pts, else its pkt_dts; negative when it has neither). False at the end, or
    /// where the rest of a damaged file cannot be decoded (damaged() then says so).
    bool read(cv::Mat& bgr, double& time_ms);

    /// The decoder's threads (as opened).
    int threads() const;

    /// A frame could not be decoded or converted: the decodable part of the file ended there.
    bool damaged() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The decoder threads VideoReader uses by default for frames of `width` x `height`: 1 up to
/// 720x576 (where a second decoding thread costs the pipeline more CPU than it saves), else
/// the number of online processors, as OpenCV's back end chooses.
SLFACE_API int automatic_decoder_threads(int width, int height);

/// The number of online processors (sysconf), at least 1.
SLFACE_API int online_processors();

}  // namespace detail
}  // namespace slface
