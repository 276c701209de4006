// Finding the signer's face: dlib's HOG detector on stills, and a tracker for video that
// follows the face from the previous frame's landmarks and re-detects only when needed.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/landmarks.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

struct FaceDetection {
    Box box;
    double score = 0.0;  ///< the HOG detector's confidence (larger is surer)
};

struct TrackerOptions {
    /// Run the full-frame detector again after this many tracked frames even if the track
    /// looks good, to notice a second face or a drift (0 = never).
    int redetect_interval = 96;
    /// Check the tracked face with the detector on a small region around it every this many
    /// frames (0 = never).
    int verify_interval = 8;
    /// Upsample small frames once before detection when no face is found at the native size
    /// (finds faces down to about 40 px instead of 80 px, at four times the cost).
    bool upsample_when_small = true;
    /// Frames whose shorter side is at most this are "small" for upsample_when_small.
    int small_frame_side = 720;
    /// Detections below this score are ignored.
    double min_score = 0.0;
};

/// FaceDetector::detect looks for faces in at most this many pixels (16 megapixels, twice 4K
/// UHD): a larger image is searched on a copy scaled down to this size and the boxes are mapped
/// back. On a 63.9-megapixel photo (two cores, both busy) dlib's HOG detector took 20 s at full
/// size and 3.3 s scaled to 16 megapixels, finding the same face. Faces narrower than about
/// 80 px times the scale-down (160 px in a 64-megapixel image) are then not found.
constexpr std::int64_t max_detection_pixels = 16'000'000;

/// dlib's frontal HOG face detector (five views: frontal, left, right, and rotated).
/// Not thread-safe: use one per thread.
class SLFACE_API FaceDetector {
public:
    explicit FaceDetector(const TrackerOptions& options = {});
    ~FaceDetector();
    FaceDetector(FaceDetector&&) noexcept;
    FaceDetector& operator=(FaceDetector&&) noexcept;

    /// All faces in `image` (8-bit grey or BGR), largest first, in the image's coordinates.
    /// Empty when there is none. An image of more than max_detection_pixels is searched on a
    /// scaled-down copy, so that the cost is bounded whatever the image's size.
    std::vector<FaceDetection> detect(const cv::Mat& image) const;

    /// Faces within `region` of `image` (clipped to the image), in full-image coordinates.
    std::vector<FaceDetection> detect_in(const cv::Mat& image, const Box& region) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Why the tracker produced the box of a frame. Values are pinned (appended only).
///  - detected: the frontal detector found it; tracked: derived from the previous landmarks;
///  - held: kept where it was while something covers the face (no detector confirms it);
///  - profile: found by the profile detector at a far turn (no 68 points can be fitted).
enum class TrackSource { none = 0, detected = 1, tracked = 2, held = 3, profile = 4 };

struct TrackedFace {
    Box box;
    TrackSource source = TrackSource::none;
};

/// Follows one face (the signer) through a video.
///
/// Per frame, call `next(frame)`; if it returns a box, place landmarks on it and pass them to
/// `update(landmarks)`: the next frame's box is then derived from them, without running the
/// detector. The detector runs when there is no track, when `update` finds the landmarks
/// inconsistent with the box, at TrackerOptions::verify_interval (on a region around the face),
/// and at redetect_interval (on the whole frame). With several faces it keeps the one that
/// overlaps the previous track most; it starts with the largest and most central.
/// Not thread-safe.
class SLFACE_API FaceTracker {
public:
    explicit FaceTracker(const TrackerOptions& options = {});
    ~FaceTracker();
    FaceTracker(FaceTracker&&) noexcept;
    FaceTracker& operator=(FaceTracker&&) noexcept;

    /// The signer's face in `frame`, or nullopt when no face is visible.
    std::optional<TrackedFace> next(const cv::Mat& frame);

    /// Feeds back the landmarks placed on the box the last `next` returned. Returns false when
    /// they do not fit a tracked box (the face has left it): the track is then dropped, and
    /// calling `next` again on the same frame looks for the face with the detector.
    bool update(const FaceLandmarks& landmarks);

    /// Forgets the track (e.g. after a seek).
    void reset();

    /// How many times the full-frame and the regional detector ran since construction.
    long full_detections() const;
    long region_detections() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Chooses the signer among detections: the largest and most central face.
SLFACE_API std::optional<FaceDetection> pick_signer(const std::vector<FaceDetection>& faces,
                                                    int image_width, int image_height);

}  // namespace v1
}  // namespace slface
