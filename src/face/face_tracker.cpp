#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/image.hpp"

#include "slface/face/face_tracker.hpp"

namespace slface {
inline namespace v1 {

namespace {

// How a detector box sits on the bounds of the landmarks placed in it, relative to the
// bounds' size. The tracker learns it from every detection so that the boxes it derives from
// landmarks look to the shape predictor like the detector's boxes it was trained on.
struct BoxCalibration {
    double dx = -0.03, dy = 0.05, sw = 1.03, sh = 0.95;  // typical for dlib's HOG boxes
    bool learnt = false;

    Box apply(const Box& bounds) const {
        return {float(bounds.x + dx * bounds.width), float(bounds.y + dy * bounds.height),
                float(sw * bounds.width), float(sh * bounds.height)};
    }
    void learn(const Box& detection, const Box& bounds) {
        if (bounds.width < 1 || bounds.height < 1) return;
        const double ndx = (detection.x - bounds.x) / bounds.width, ndy = (detection.y - bounds.y) / bounds.height;
        const double nsw = detection.width / bounds.width, nsh = detection.height / bounds.height;
        const double a = learnt ? 0.3 : 1.0;  // a slow average: one odd detection moves it little
        dx += a * (ndx - dx);
        dy += a * (ndy - dy);
        sw += a * (nsw - sw);
        sh += a * (nsh - sh);
        learnt = true;
    }
};

Box expand(const Box& b, double factor) {
    const Point2 c = b.centre();
    const float w = float(b.width * factor), h = float(b.height * factor);
    return {c.x - w / 2, c.y - h / 2, w, h};
}

// The detection most like `reference`, if it overlaps it enough to be the same face.
std::optional<FaceDetection> same_face(const std::vector<FaceDetection>& faces, const Box& reference,
                                       double min_iou) {
    std::optional<FaceDetection> best;
    double best_iou = min_iou;
    for (const auto& f : faces) {
        const double o = iou(f.box, reference);
        if (o >= best_iou) {
            best_iou = o;
            best = f;
        }
    }
    return best;
}

// A small standardised grey patch of the face: how the tracker notices, between two checks,
// that what is in the box has changed (a hand in front of the face, a cut in the video).
constexpr int patch_side = 24;

cv::Mat face_patch(const cv::Mat& gray, const Box& box) {
    const cv::Rect r = cv::Rect(int(box.x), int(box.y), int(box.width), int(box.height)) & cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.width < 8 || r.height < 8) return {};
    cv::Mat patch;
    cv::resize(gray(r), patch, cv::Size(patch_side, patch_side), 0, 0, cv::INTER_AREA);
    patch.convertTo(patch, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(patch, mean, sd);
    if (sd[0] < 2.0) return {};  // a flat patch has no face in it
    return (patch - mean[0]) / sd[0];
}

// Normalised cross-correlation of two standardised patches, in [-1, 1]; -1 when either is missing.
double similarity(const cv::Mat& a, const cv::Mat& b) {
    if (a.empty() || b.empty()) return -1.0;
    return a.dot(b) / double(a.total());
}

}  // namespace

struct FaceTracker::Impl {
    TrackerOptions options;
    FaceDetector detector;
    BoxCalibration calibration;

    bool tracking = false;
    std::optional<Box> last_seen;  // the signer's last box, kept after a loss to re-find them
    Box predicted;                 // this frame's box when tracking
    Box issued;                    // the box next() returned
    TrackSource issued_source = TrackSource::none;
    bool awaiting_update = false;
    int since_verify = 0, since_full = 0, failed_verifications = 0;
    cv::Mat template_patch;         // the face as the detector last confirmed it
    bool refresh_template = false;  // take a new template from the next confirmed frame
    cv::Mat frame_gray;             // the frame of the last next(), for the template
    long full_runs = 0, region_runs = 0;

    explicit Impl(const TrackerOptions& o) : options(o), detector(o) {}

    std::optional<TrackedFace> issue(const Box& box, TrackSource source) {
        issued = box;
        issued_source = source;
        awaiting_update = true;
        return TrackedFace{box, source};
    }

    std::optional<TrackedFace> confirmed(const Box& box) {
        failed_verifications = 0;
        refresh_template = true;
        return issue(box, TrackSource::detected);
    }

    std::optional<TrackedFace> acquire(const cv::Mat& frame) {
        ++full_runs;
        since_full = since_verify = failed_verifications = 0;
        const auto faces = detector.detect(frame);
        std::optional<FaceDetection> pick;
        if (last_seen) pick = same_face(faces, *last_seen, 0.2);
        if (!pick) pick = pick_signer(faces, frame.cols, frame.rows);
        if (!pick) {
            tracking = false;
            awaiting_update = false;
            return std::nullopt;
        }
        tracking = true;
        return confirmed(pick->box);
    }

    std::optional<TrackedFace> next(const cv::Mat& image) {
        awaiting_update = false;
        frame_gray = detail::to_gray(image);
        const cv::Mat& frame = frame_gray;
        if (!tracking) return acquire(frame);
        ++since_full;
        ++since_verify;
        if (options.redetect_interval > 0 && since_full >= options.redetect_interval) {
            ++full_runs;
            since_full = since_verify = 0;
            if (auto f = same_face(detector.detect(frame), predicted, 0.3)) return confirmed(f->box);
            ++failed_verifications;
        }
        const double likeness = similarity(face_patch(frame, predicted), template_patch);
        const bool changed = likeness < 0.6;
        // Check with the detector at the interval, when the face looks different from the last
        // confirmed one, and right after a failed check.
        if (since_verify > 0 && ((options.verify_interval > 0 && since_verify >= options.verify_interval) || changed ||
                                 failed_verifications > 0)) {
            ++region_runs;
            since_verify = 0;
            if (auto f = same_face(detector.detect_in(frame, expand(predicted, 1.6)), predicted, 0.3))
                return confirmed(f->box);
            ++failed_verifications;
        }
        // The detector missed the face twice in a row, or missed it while it looks different:
        // the track is not to be trusted any more; look at the whole frame.
        if (failed_verifications >= 2 || (failed_verifications >= 1 && changed)) return acquire(frame);
        return issue(predicted, TrackSource::tracked);
    }

    bool update(const FaceLandmarks& landmarks) {
        if (!awaiting_update) return false;
        awaiting_update = false;
        const Box bounds = landmarks.shape_bounds();
        if (issued_source == TrackSource::detected) calibration.learn(issued, bounds);
        const Box derived = calibration.apply(bounds);
        // The predictor always returns a shape; when the face has gone from the box, the shape
        // collapses or wanders off it. Then the track is lost.
        const double size_ratio = std::sqrt(std::max(1e-6f, derived.area()) / std::max(1e-6f, issued.area()));
        const bool fits = iou(derived, issued) >= 0.45 && size_ratio >= 0.7 && size_ratio <= 1.4 && bounds.width >= 8;
        if (!fits && issued_source == TrackSource::tracked) {
            tracking = false;
            return false;
        }
        predicted = derived;
        last_seen = derived;
        if (refresh_template) {
            template_patch = face_patch(frame_gray, derived);
            refresh_template = false;
        }
        return true;
    }
};

FaceTracker::FaceTracker(const TrackerOptions& options) : impl_(std::make_unique<Impl>(options)) {}
FaceTracker::~FaceTracker() = default;
FaceTracker::FaceTracker(FaceTracker&&) noexcept = default;
FaceTracker& FaceTracker::operator=(FaceTracker&&) noexcept = default;

std::optional<TrackedFace> FaceTracker::next(const cv::Mat& frame) { return impl_->next(frame); }
bool FaceTracker::update(const FaceLandmarks& landmarks) { return impl_->update(landmarks); }
void FaceTracker::reset() {
    const TrackerOptions options = impl_->options;
    impl_ = std::make_unique<Impl>(options);
}
long FaceTracker::full_detections() const { return impl_->full_runs; }
long FaceTracker::region_detections() const { return impl_->region_runs; }

}  // namespace v1
}  // namespace slface
