// Decoding a video frame by frame, with the container's time stamps, in bounded memory.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// Throws Error(`code`) "<what>: image is 20000x20000 (400 megapixels); the limit is 64
/// megapixels" when `width` x `height` is more than max_image_pixels (<slface/types.hpp>).
/// The one check every image, frame and video passes through; files use ErrorCode::decode,
/// images handed over in memory ErrorCode::invalid_argument.
SLFACE_API void check_pixel_limit(const std::string& what, std::int64_t width, std::int64_t height,
                                  ErrorCode code = ErrorCode::decode);

struct ImageSize {
    int width = 0;
    int height = 0;
};

/// The size an image file's header declares, read without decoding the pixels (a few hundred
/// bytes; a JPEG's segments are skipped by their lengths): PNG (IHDR), JPEG (the first SOF
/// marker), BMP, PNM / PAM / PFM, TIFF and BigTIFF (the first IFD), WebP (VP8, VP8L, VP8X) and
/// Sun raster. nullopt for other formats (OpenEXR, JPEG 2000, Radiance HDR, ...) and for a
/// header that cannot be read. Never throws for a file's content.
SLFACE_API std::optional<ImageSize> image_file_size(const std::string& path);

/// Reads an image file with OpenCV as 8-bit BGR (or 8-bit grey with `grey`). The pixel limit is
/// checked before decoding where image_file_size knows the format, and after decoding
/// otherwise (OpenCV's own limit, OPENCV_IO_MAX_IMAGE_PIXELS, 2^30 by default, bounds that
/// decode). Throws Error(io) "<path>: no such file" / "not a regular file" / "cannot be read",
/// Error(decode) "<path>: image is WxH (N megapixels); the limit is 64 megapixels" and
/// Error(decode) "<path>: not an image that can be decoded".
SLFACE_API cv::Mat read_image(const std::string& path, bool grey = false);

struct VideoInfo {
    std::string path;
    int width = 0;
    int height = 0;
    double fps = 0.0;              ///< nominal frame rate from the container
    /// The container's estimate (at most the reader's max_frames); 0 when unknown. After
    /// VideoAnalyzer::run, the frames actually decoded.
    std::int64_t frame_count = 0;
    /// The container's own frame count (CAP_PROP_FRAME_COUNT: exact in MP4, estimated from the
    /// duration in WebM and others), not limited by max_frames; 0 when unknown.
    std::int64_t container_frames = 0;
    /// Set once the video has been read to its end (VideoReader::read returned false, or after
    /// VideoAnalyzer::run): decoding stopped well before container_frames (more than
    /// ended_early_tolerance frames short), or a frame could not be decoded (the decodable part
    /// ends there), so the file is truncated or damaged. Never set when the reader stopped at
    /// max_frames; a short video whose container gives no count is not flagged.
    bool ended_early = false;
};

/// How many frames short of VideoInfo::container_frames a video may end and still count as
/// complete: 5% of the count, at least 3 frames. Complete WebM files end up to 1.7% short of
/// their duration-based estimate (the sample videos cap12_edit.webm: 1316 of 1337,
/// cap13_edit2.webm: 752 of 765); MP4's count is exact.
SLFACE_API std::int64_t ended_early_tolerance(std::int64_t container_frames);

/// One decoded frame.
struct DecodedFrame {
    std::int64_t index = 0;  ///< 0-based, in decoding order
    double time_ms = 0.0;    ///< presentation time from the container (from the frame rate where it has none)
    cv::Mat bgr;             ///< 8-bit BGR
    cv::Mat gray;            ///< 8-bit grey
};

/// Reads a video with FFmpeg's libraries, frame for frame as OpenCV 4.6's FFmpeg back end
/// (cv::VideoCapture, CAP_FFMPEG) reads it: the same BGR pixels, the container's time stamps
/// (each frame's own, where OpenCV gives 0 for the frames the decoder still holds at the end),
/// the stream's rotation applied. With `prefetch`, a background thread decodes
/// (and converts to grey) up to a few frames ahead while the caller works on the current one:
/// on a machine with two cores decoding then costs the analysis almost nothing.
/// Not thread-safe: one reader per consumer thread.
class SLFACE_API VideoReader {
public:
    /// Opens `path`. Throws Error(io) when it is missing or unreadable, Error(decode) when it
    /// is not a video that can be decoded or its frames (the container's frame size) are larger
    /// than max_image_pixels. `max_frames` > 0 stops after that many frames.
    explicit VideoReader(const std::string& path, bool prefetch = true, std::int64_t max_frames = 0);
    /// The same with FFmpeg's decoder on `decoder_threads` threads; 0 (the other constructor)
    /// chooses by the frame size: 1 up to 720x576 pixels, where a second decoding thread costs
    /// the analysis more CPU than it saves, else one per online processor as OpenCV does.
    /// Throws Error(invalid_argument) for a negative count.
    VideoReader(const std::string& path, bool prefetch, std::int64_t max_frames, int decoder_threads);
    ~VideoReader();
    VideoReader(const VideoReader&) = delete;
    VideoReader& operator=(const VideoReader&) = delete;

    /// The video's properties; `ended_early` is set once read() has returned false.
    const VideoInfo& info() const;

    /// The next frame into `out`; false at the end of the video (or of a truncated or damaged
    /// one: see VideoInfo::ended_early). Throws Error(decode) for a frame larger than
    /// max_image_pixels.
    bool read(DecodedFrame& out);

    /// Frames read so far.
    std::int64_t frames_read() const;

    /// The threads FFmpeg's decoder runs.
    int decoder_threads() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Opens `path` and reads its properties (no frame is decoded: `ended_early` is false).
/// Throws Error(io / decode) as VideoReader does.
SLFACE_API VideoInfo probe_video(const std::string& path);

}  // namespace v1
}  // namespace slface
