// Plain value types shared by every component. No dependency types appear here.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "slface/core/export.hpp"

namespace slface {
inline namespace v1 {

/// An 8-bit colour, red / green / blue (the plots and ELAN's time-series configuration).
struct Rgb {
    std::uint8_t r = 0, g = 0, b = 0;
    bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
    bool operator!=(const Rgb& o) const { return !(*this == o); }
};

/// A point in image pixels; x grows to the right, y grows downwards.
struct Point2 {
    float x = 0.0f;
    float y = 0.0f;
};

/// An axis-aligned box in image pixels.
struct Box {
    float x = 0.0f;
    float y = 0.0f;
    float width = 0.0f;
    float height = 0.0f;

    float area() const { return width * height; }
    Point2 centre() const { return {x + width / 2.0f, y + height / 2.0f}; }
};

/// Intersection over union of two boxes, in [0, 1].
SLFACE_API double iou(const Box& a, const Box& b);

/// Head orientation in degrees, in the image the camera saw:
///  - yaw   > 0 when the nose turns toward the image's right side;
///  - pitch > 0 when the face tilts up (the nose moves up in the image);
///  - roll  > 0 when the head tilts counter-clockwise as seen in the image
///            (the eye on the image's right side is higher).
struct HeadPose {
    double yaw = 0.0;
    double pitch = 0.0;
    double roll = 0.0;
};

/// The most pixels (width x height) an image or a video frame may have: 64 megapixels, above
/// 8K UHD's 33. Everything that brings an image into the library checks it (check_pixel_limit
/// in <slface/video_reader.hpp>): read_image before decoding where the file's header tells the
/// size, VideoReader when a video is opened, VideoAnalyzer::analyze_image, FrameStream::push and
/// the C ABI's slface_analyze_image. Larger inputs are refused with a clear error rather than
/// decoded for minutes into gigabytes.
constexpr std::int64_t max_image_pixels = 64'000'000;

/// Every failure of the library is reported as an slface::Error (or a subclass of
/// std::exception from the standard library, e.g. std::bad_alloc). `code()` is one of the
/// values of ErrorCode, which match the C ABI's slface_status values.
enum class ErrorCode : int {
    invalid_argument = -1,
    io = -2,            ///< a file is missing, unreadable or cannot be written
    decode = -3,        ///< a file exists but is not a decodable image, video or model
    model = -4,         ///< a model file is missing or malformed
    exists = -5,        ///< an output file exists and overwriting was not allowed
    cancelled = -6,     ///< the progress callback asked to stop
    // -7 (wrong options-struct version) and -8 (out of memory) are the C ABI's own.
    internal = -99,
};

class SLFACE_API Error : public std::runtime_error {
public:
    Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
    ErrorCode code() const noexcept { return code_; }

private:
    ErrorCode code_;
};

/// Where the shipped models are: $SLFACE_MODELS_DIR if set, else
/// `<folder of libslface.so>/../share/slface/models` (the install layout's libdir-to-datadir
/// path, so a moved install keeps working; the build tree has a copy at the same place). Never
/// the source tree. Throws Error(ErrorCode::model) naming the folder when it is missing.
SLFACE_API std::string default_models_dir();

}  // namespace v1
}  // namespace slface
