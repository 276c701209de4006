// Finding the signer's face: dlib's HOG detector on stills, and a tracker for video that
// follows the face from the previous frame's landmarks and re-detects only when needed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/landmarks.hpp"
#include "slface/face/visibility.hpp"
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
    /// Frames the tracker keeps the face's box in place (TrackSource::held) while no detector
    /// confirms the face but nothing says it has left: something covers it (the template
    /// likeness dropped, or update() was told so by the visibility), or the shape still fits.
    /// After this many frames without a confirmation the track is lost. 50 is 2 s at 25 fps;
    /// the pipeline may set it from the video's frame rate. 0 = no hold (the face is looked for
    /// on the whole frame as soon as the detector misses it twice).
    int max_hold = 50;
    /// OpenCV's profile cascade for far turns (ProfileDetector): empty = the default path
    /// (ProfileDetector::default_cascade_path), "none" = no profile detection.
    std::string profile_cascade;
};

/// FaceDetector::detect looks for faces in at most this many pixels (16 megapixels, twice 4K
/// UHD): a larger image is searched on a copy scaled down to this size and the boxes are mapped
/// back. On a 63.9-megapixel photo (two cores, both busy) dlib's HOG detector took 20 s at full
/// size and 3.3 s scaled to 16 megapixels, finding the same face. Faces narrower than about
/// 80 px times the scale-down (160 px in a 64-megapixel image) are then not found.
constexpr std::int64_t max_detection_pixels = 16'000'000;

/// How a search is shared with another thread: runs `theirs` on another thread while the
/// calling thread runs `mine`, and returns once both are done, rethrowing an exception of
/// either (after both are done). VideoAnalyzer gives its streams' trackers its worker this way.
using SplitRunner = std::function<void(const std::function<void()>& theirs, const std::function<void()>& mine)>;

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

    /// From now on, each search of an image of at most 720x576 pixels gives about half of its
    /// image pyramid's levels to `split`'s other thread (an empty function: none). The faces
    /// found are the same either way: those of dlib's detector, in its order.
    void share_search(SplitRunner split);

    /// Whether the search's separable filters run dlib's own code (true) or, by default,
    /// libslface's AVX2 kernel where the CPU has it ($SLFACE_SIMD=generic: dlib's). The faces
    /// found are the same either way. `slface bench` gives its naive baseline dlib's own.
    void use_dlib_kernels(bool dlib_only);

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
    /// For TrackSource::profile: the yaw sign of the face (ProfileDetection::side, +1 = nose to
    /// the image's right); 0 otherwise. No 68 points are to be placed on a profile box.
    int side = 0;
};

/// Follows one face (the signer) through a video.
///
/// Per frame, call `next(frame)`; if it returns a box other than TrackSource::profile, place
/// landmarks on it and pass them to `update`: the next frame's box is then derived from them,
/// without running the detector. The detector runs when there is no track, when `update` finds
/// the landmarks inconsistent with the box, at TrackerOptions::verify_interval (on a region
/// around the face), and at redetect_interval (on the whole frame). With several faces it
/// keeps the one that overlaps the previous track most; it starts with the largest and most
/// central.
///
/// When the frontal detector cannot confirm the face:
///  - far turns: the profile detector (TrackerOptions::profile_cascade), on a region around the
///    face, confirms the tracked box while the 68-point fit holds; when the fit fails it gives
///    the box itself (TrackSource::profile, with the yaw sign in TrackedFace::side);
///  - something in front of the face (a hand): the box is held where it was (TrackSource::held)
///    for up to TrackerOptions::max_hold frames; landmarks placed on a held box do not move it
///    (they drift under the hand), and only a detection overlapping the held box takes the
///    track back: it never jumps to another face during a hold. A flat (featureless) box means
///    the face has gone: no hold.
/// Not thread-safe.
class SLFACE_API FaceTracker {
public:
    /// Throws slface::Error (ErrorCode::model) when the profile cascade cannot be loaded.
    explicit FaceTracker(const TrackerOptions& options = {});
    ~FaceTracker();
    FaceTracker(FaceTracker&&) noexcept;
    FaceTracker& operator=(FaceTracker&&) noexcept;

    /// The signer's face in `frame`, or nullopt when no face is visible.
    std::optional<TrackedFace> next(const cv::Mat& frame);

    /// Feeds back the landmarks placed on the box the last `next` returned. Returns false when
    /// they do not fit a tracked box (the face has left it, or turned too far for the 68
    /// points): calling `next` again on the same frame then looks for the face around it (and
    /// on the whole frame), or holds the box when the face may be covered.
    bool update(const FaceLandmarks& landmarks);

    /// As update(landmarks), with the frame's visibility of the face regions (VisibilityModel)
    /// as a hint: when any region is covered the landmarks do not move the box (the covered
    /// points drift), and a failed check holds the box instead of losing the face.
    bool update(const FaceLandmarks& landmarks, const Visibility& visibility);

    /// Forgets the track (e.g. after a seek).
    void reset();

    /// Whether the box the last `next` returned starts another face than the one followed
    /// before: the first face found, or one found after the track was lost that overlaps none
    /// of the last box (a cut to another person, the signer gone and someone else there).
    /// What was learnt of the old face's looks (VisibilityModel) is no longer the signer's.
    bool started_new_face() const;

    /// The frontal detector's searches share their work with another thread through `split`
    /// (FaceDetector::share_search); the track is the same either way.
    void share_search(SplitRunner split);

    /// How many times the full-frame and the regional detector ran since construction, and
    /// the profile detector (regional and full-frame runs together).
    long full_detections() const;
    long region_detections() const;
    long profile_detections() const;

    /// The wall-clock seconds those runs took, summed since construction (or reset()).
    double full_detection_seconds() const;
    double region_detection_seconds() const;
    double profile_detection_seconds() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Chooses the signer among detections: the largest and most central face.
SLFACE_API std::optional<FaceDetection> pick_signer(const std::vector<FaceDetection>& faces,
                                                    int image_width, int image_height);

}  // namespace v1
}  // namespace slface
