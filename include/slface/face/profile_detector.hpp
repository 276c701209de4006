// Faces at far turns (about 60 to 90 degrees of yaw), where dlib's frontal HOG detector finds
// nothing: OpenCV's Haar cascade for profiles (haarcascade_profileface.xml, Debian's
// opencv-data), run on the image and on its mirror image for the other side.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

struct ProfileDetection {
    Box box;
    /// The yaw sign of the face, in the project's convention: +1 when the nose points to the
    /// image's right (yaw > 0), -1 when it points to the image's left.
    int side = 0;
    /// How many neighbouring windows of the cascade agreed on it (larger is surer).
    int votes = 0;
};

/// The profile cascade. Not thread-safe (OpenCV's cascade keeps scratch buffers): one per thread.
class SLFACE_API ProfileDetector {
public:
    /// Loads the cascade from `cascade_path`; empty means default_cascade_path().
    /// Throws slface::Error (ErrorCode::model) naming the file if it is missing or malformed.
    explicit ProfileDetector(const std::string& cascade_path = {});
    ~ProfileDetector();
    ProfileDetector(ProfileDetector&&) noexcept;
    ProfileDetector& operator=(ProfileDetector&&) noexcept;

    /// Profiles within `region` of `image` (8-bit grey or BGR; the region is clipped to it), in
    /// full-image coordinates, largest first. The region is scaled so that a face filling about
    /// 1/1.8 of its shorter side is searched near the cascade's own size: the cost is bounded
    /// whatever the face's size.
    std::vector<ProfileDetection> detect_in(const cv::Mat& image, const Box& region) const;

    /// Profiles in the whole of `image` at least `min_face` pixels high, largest first. A frame
    /// of more than max_detection_pixels is searched on a scaled-down copy.
    std::vector<ProfileDetection> detect(const cv::Mat& image, int min_face = 40) const;

    /// $SLFACE_PROFILE_CASCADE if set, else
    /// /usr/share/opencv4/haarcascades/haarcascade_profileface.xml (Debian's opencv-data).
    static std::string default_cascade_path();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace v1
}  // namespace slface
