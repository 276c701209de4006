#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/image.hpp"
#include "core/stopwatch.hpp"

#include "slface/face/face_tracker.hpp"
#include "slface/face/profile_detector.hpp"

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

// A face the profile detector finds but the frontal one does not is turned 45 degrees or more;
// 68 points that show less turn than this (shape_turn) to the profile's side have not followed
// it (on MakeHuman renders the predictor stays near its frontal mean past 30 degrees).
constexpr double min_fitted_turn = 0.35;

// The profile cascade's box is about this much larger than the frontal detector's box of the
// same face (measured on rendered turns: 150-160 px against 120 px).
constexpr double profile_box_scale = 1.3;
// Frames after a profile during which a face "covered" is taken for the far turn's own failed
// fit, not a hand: coming back from a profile, the frontal detector can fire on a face still
// turned 55 degrees or more, the 68 points placed on it fall back to a frontal shape (so they
// show no turn) and look like nothing the signer's face did, and a hold would then report
// that fit's yaw for up to max_hold frames (a rendered turn to -75: -18 to -35 degrees for 50
// frames). The profile cascade decides instead, as it does without a cover.
constexpr long after_profile_frames = 25;

cv::Mat face_patch(const cv::Mat& gray, const Box& box) {
    const cv::Rect r = cv::Rect(int(box.x), int(box.y), int(box.width), int(box.height)) & cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.width < 8 || r.height < 8) return {};
    // At 1920x1080 a face is about 800x590 px: INTER_AREA over all of it took 1 ms a frame.
    cv::Mat patch = detail::shrink_area(gray(r), cv::Size(patch_side, patch_side));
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

// A cut: consecutive frames unlike both as a whole and away from the face (normalised
// cross-correlation of 32x24 grey thumbnails, over all cells and over those outside twice the
// last face box), both under cut_similarity. The larger of the two between the shots of
// Megamind.avi: 0.21-0.31; on the hands videos of scripts/occlusion.sh (a hand over the whole
// face and the arm that brings it included) at least 0.73; on the clean sample videos and the
// rendered turns at least 0.96. A hand, or an arm in the background, changes one of them; a cut
// changes both. (The whole frame alone is not enough: a face filling much of the frame covered
// at once while a second face appears takes it under 0.5, in the test "during a hold the
// tracker never jumps to a second face elsewhere in the frame".)
constexpr double cut_similarity = 0.5;
const cv::Size thumbnail_size(32, 24);

// Each cell the mean of 4x4 pixels spread evenly over it: the same cost at any frame size (an
// area average of a 1920x1080 frame took 0.3-0.4 ms of the tracker's 1.8 a frame).
cv::Mat thumbnail(const cv::Mat& gray) {
    if (gray.type() != CV_8UC1 || gray.cols < thumbnail_size.width || gray.rows < thumbnail_size.height) return {};
    constexpr int samples = 4;
    int xs[32 * samples], ys[24 * samples];  // the sampled columns and rows, cell by cell
    for (int k = 0; k < 32 * samples; ++k) xs[k] = std::min(int((k + 0.5) * gray.cols / (32 * samples)), gray.cols - 1);
    for (int k = 0; k < 24 * samples; ++k) ys[k] = std::min(int((k + 0.5) * gray.rows / (24 * samples)), gray.rows - 1);
    cv::Mat t(thumbnail_size, CV_32F, cv::Scalar(0));
    for (int k = 0; k < 24 * samples; ++k) {
        const std::uint8_t* row = gray.ptr<std::uint8_t>(ys[k]);
        float* cells = t.ptr<float>(k / samples);
        for (int j = 0; j < 32 * samples; ++j) cells[j / samples] += row[xs[j]];
    }
    t /= double(samples * samples);
    return t;
}

// The normalised cross-correlation of two thumbnails of `frame`-sized frames over their cells
// outside `away` (frame coordinates); nullopt when fewer than a quarter of the cells are left
// (a close-up: no background to tell a cut by) or either is flat there (a black frame).
std::optional<double> similarity_away(const cv::Mat& a, const cv::Mat& b, cv::Size frame, const std::optional<Box>& away) {
    const double sx = double(frame.width) / a.cols, sy = double(frame.height) / a.rows;
    double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    for (int y = 0; y < a.rows; ++y) {
        const double cy = (y + 0.5) * sy;
        const bool row_away = away && cy >= away->y && cy < away->y + away->height;
        const float* pa = a.ptr<float>(y);
        const float* pb = b.ptr<float>(y);
        for (int x = 0; x < a.cols; ++x) {
            const double cx = (x + 0.5) * sx;
            if (row_away && cx >= away->x && cx < away->x + away->width) continue;
            const double u = pa[x], v = pb[x];
            n += 1, sa += u, sb += v, saa += u * u, sbb += v * v, sab += u * v;
        }
    }
    if (n * 4 < double(a.total())) return std::nullopt;
    const double va = saa / n - (sa / n) * (sa / n), vb = sbb / n - (sb / n) * (sb / n);
    if (va < 4.0 || vb < 4.0) return std::nullopt;  // an sd under 2 grey levels: flat
    return (sab / n - (sa / n) * (sb / n)) / std::sqrt(va * vb);
}

// What the tracker is doing between frames.
//  lost: no track, next() searches the whole frame;
//  tracking: the box follows the landmarks (checked by the detectors now and then);
//  held: the box stays where it was while something covers the face;
//  profile: the face is turned too far for the 68 points; the profile detector gives the box.
enum class Mode { lost, tracking, held, profile };

bool any_covered(const Visibility& v) {
    return std::any_of(v.begin(), v.end(), [](const RegionVisibility& r) { return r.covered(); });
}

// The yaw sign the 68 points show: where the nose tip (30) lies between the outer eye
// corners (36, 45), -1..1 of half their distance; 0 for a frontal shape.
double shape_turn(const FaceLandmarks& lm) {
    const Point2 a = lm.shape[36], b = lm.shape[45], nose = lm.shape[30];
    const double half = std::max(1.0, std::hypot(double(b.x - a.x), double(b.y - a.y)) / 2);
    return (nose.x - (a.x + b.x) / 2) / half;
}

using detail::Stopwatch;

std::optional<ProfileDetector> load_profiles(const TrackerOptions& o) {
    if (o.profile_cascade == "none") return std::nullopt;
    return ProfileDetector(o.profile_cascade);
}

}  // namespace

struct FaceTracker::Impl {
    TrackerOptions options;
    FaceDetector detector;
    std::optional<ProfileDetector> profiles;
    BoxCalibration calibration;

    Mode mode = Mode::lost;
    std::optional<Box> last_seen;  // the signer's last box, kept after a loss to re-find them
    long since_seen = 0;           // frames since the track was lost (for the profile search)
    Box predicted;                 // this frame's box: from landmarks, held, or the profile's
    Box issued;                    // the box next() returned
    TrackSource issued_source = TrackSource::none;
    int side = 0;                  // the profile's yaw sign
    bool awaiting_update = false;
    bool refit = false;            // update() found the landmarks off the box: look around it
    int since_verify = 0, since_full = 0, failed_verifications = 0;
    int unconfirmed = 0;           // frames since a detector last confirmed the face
    bool covered = false;          // the last update's visibility had a covered region
    bool changed = false;          // this frame's patch is unlike the template
    bool flat = false;             // this frame's box holds no texture: no face there
    double fitted_turn = 0;        // the shape_turn of the last points accepted
    long since_profile = 1L << 30; // next() calls since the last profile frame
    cv::Mat template_patch;         // the face as the detector last confirmed it
    bool refresh_template = false;  // take a new template from the next confirmed frame
    bool new_face = false;          // the last next() started another face (started_new_face)
    cv::Mat last_thumbnail;         // the last textured frame's thumbnail (scene cuts)
    cv::Mat frame_gray;             // the frame of the last next(), for the template
    long full_runs = 0, region_runs = 0, profile_runs = 0;
    double full_seconds = 0, region_seconds = 0, profile_seconds = 0;  // the time those runs took
    SplitRunner split;  // kept through reset()

    explicit Impl(const TrackerOptions& o) : options(o), detector(o), profiles(load_profiles(o)) {}

    std::optional<TrackedFace> issue(const Box& box, TrackSource source) {
        issued = box;
        issued_source = source;
        awaiting_update = source != TrackSource::profile;
        return TrackedFace{box, source, source == TrackSource::profile ? side : 0};
    }

    std::optional<TrackedFace> confirmed(const Box& box) {
        mode = Mode::tracking;
        failed_verifications = unconfirmed = 0;
        since_seen = 0;
        refresh_template = true;
        return issue(box, TrackSource::detected);
    }

    std::optional<TrackedFace> lost() {
        mode = Mode::lost;
        awaiting_update = false;
        return std::nullopt;
    }

    std::vector<FaceDetection> full_detection(const cv::Mat& frame) {
        const Stopwatch watch(full_seconds);
        return detector.detect(frame);
    }

    // The frontal detector on a region around `around`: the detection most like it.
    std::optional<FaceDetection> frontal_near(const cv::Mat& frame, const Box& around, double factor, double min_iou) {
        ++region_runs;
        const Stopwatch watch(region_seconds);
        return same_face(detector.detect_in(frame, expand(around, factor)), around, min_iou);
    }

    // The profile detector on a region around `around`.
    // Of those overlapping it, the surest; the surest on the `prefer` side instead (0: none)
    // when it has at least half its votes. The mirror image can fire too at a far turn, on the
    // back of the head (on a plain background with more votes than the face itself).
    std::optional<ProfileDetection> profile_near(const cv::Mat& frame, const Box& around, double min_iou, int prefer) {
        if (!profiles) return std::nullopt;
        ++profile_runs;
        std::vector<ProfileDetection> found;
        {
            const Stopwatch watch(profile_seconds);
            found = profiles->detect_in(frame, expand(around, 1.8));
        }
        std::optional<ProfileDetection> best, preferred;
        for (const auto& p : found) {
            if (iou(p.box, around) < min_iou) continue;
            if (!best || p.votes > best->votes) best = p;
            if (p.side == prefer && (!preferred || p.votes > preferred->votes)) preferred = p;
        }
        return preferred && 2 * preferred->votes >= best->votes ? preferred : best;
    }

    // The side the last fitted points turned to, if they showed a turn (0 otherwise).
    int fitted_side() const { return mode == Mode::lost || std::fabs(fitted_turn) < 0.1 ? 0 : fitted_turn > 0 ? 1 : -1; }

    // A profile episode keeps the side it starts with: a head cannot go from one side to the
    // other without passing the frontal detector.
    std::optional<TrackedFace> profile_face(const ProfileDetection& p) {
        if (mode != Mode::profile) side = p.side;
        mode = Mode::profile;
        failed_verifications = unconfirmed = 0;
        since_seen = 0;
        since_profile = 0;
        predicted = p.box;
        last_seen = p.box;
        return issue(p.box, TrackSource::profile);
    }

    std::optional<TrackedFace> hold(const Box& box) {
        if (mode != Mode::held) unconfirmed = 1;  // max_hold counts from the hold's first frame
        mode = Mode::held;
        predicted = box;
        return issue(box, TrackSource::held);
    }

    // Something covers the face, and the last points did not show a turn: a profile the cascade
    // finds now is the hand's outline, not a far turn (a real one shows in the points first),
    // unless the face was in profile a moment ago (after_profile_frames).
    bool cover_not_turn() const {
        return covered && std::fabs(fitted_turn) < 0.3 && since_profile > after_profile_frames;
    }

    bool may_hold() const { return options.max_hold > 0 && !flat && unconfirmed <= options.max_hold; }

    // Looks at the patch of `box` in this frame: is it flat, has it changed from the template.
    void look_at(const cv::Mat& frame, const Box& box) {
        const cv::Mat patch = face_patch(frame, box);
        flat = patch.empty();
        changed = similarity(patch, template_patch) < 0.6;
    }

    std::optional<TrackedFace> acquire(const cv::Mat& frame) {
        ++full_runs;
        since_full = since_verify = failed_verifications = 0;
        const auto faces = full_detection(frame);
        std::optional<FaceDetection> pick;
        if (last_seen) pick = same_face(faces, *last_seen, 0.2);
        if (!pick) {
            pick = pick_signer(faces, frame.cols, frame.rows);
            new_face = pick && (!last_seen || iou(pick->box, *last_seen) <= 0.0);
        }
        if (pick) return confirmed(pick->box);
        // A profile only continues a track lost a moment ago, where it was: the cascade is not
        // sure enough to start one.
        if (last_seen && since_seen <= std::max(1, options.max_hold))
            if (auto p = profile_near(frame, *last_seen, 0.2, 0)) return profile_face(*p);
        return lost();
    }

    // The detectors could not confirm the tracked face: hold it if it may be covered, keep
    // following the landmarks while they fit, or look for it on the whole frame.
    std::optional<TrackedFace> unconfirmed_track(const cv::Mat& frame) {
        if (may_hold() && (changed || covered)) return hold(predicted);
        if (may_hold()) return issue(predicted, TrackSource::tracked);
        return acquire(frame);
    }

    std::optional<TrackedFace> follow_track(const cv::Mat& frame) {
        ++since_full;
        ++since_verify;
        ++unconfirmed;
        if (options.redetect_interval > 0 && since_full >= options.redetect_interval) {
            ++full_runs;
            since_full = since_verify = 0;
            if (auto f = same_face(full_detection(frame), predicted, 0.3)) return confirmed(f->box);
            ++failed_verifications;
        }
        look_at(frame, predicted);
        // Check with the detector at the interval, when the face looks different from the last
        // confirmed one, and right after a failed check. At a far turn the profile detector
        // confirms the box the landmarks give.
        if (since_verify > 0 && ((options.verify_interval > 0 && since_verify >= options.verify_interval) || changed ||
                                 failed_verifications > 0)) {
            since_verify = 0;
            if (auto f = frontal_near(frame, predicted, 1.6, 0.3)) return confirmed(f->box);
            if (auto p = cover_not_turn() ? std::nullopt : profile_near(frame, predicted, 0.25, fitted_side())) {
                // Turned beyond the frontal detector: the points hold only if they show the
                // turn, to the same side; a shape left frontal (the predictor's mean) does not.
                if (p->side * fitted_turn < min_fitted_turn) return profile_face(*p);
                failed_verifications = unconfirmed = 0;
                refresh_template = true;
                return issue(predicted, TrackSource::tracked);
            }
            ++failed_verifications;
        }
        if (failed_verifications >= 2 || (failed_verifications >= 1 && changed)) return unconfirmed_track(frame);
        return issue(predicted, TrackSource::tracked);
    }

    // The landmarks of this frame did not fit the tracked box (update() returned false).
    std::optional<TrackedFace> refit_track(const cv::Mat& frame) {
        refit = false;
        look_at(frame, issued);
        if (auto f = frontal_near(frame, issued, 1.6, 0.3)) return confirmed(f->box);
        // Under a cover the profile cascade fires on the hand's outline: no far turn then.
        if (may_hold() && cover_not_turn()) return hold(issued);
        if (auto p = profile_near(frame, issued, 0.2, fitted_side())) return profile_face(*p);
        if (may_hold() && changed) return hold(issued);
        return acquire(frame);
    }

    // Only a detection overlapping the held box takes the track back.
    std::optional<TrackedFace> follow_hold(const cv::Mat& frame) {
        ++unconfirmed;
        look_at(frame, predicted);
        if (auto f = frontal_near(frame, predicted, 1.8, 0.25)) return confirmed(f->box);
        if (auto p = cover_not_turn() ? std::nullopt : profile_near(frame, predicted, 0.25, fitted_side())) return profile_face(*p);
        if (!may_hold()) return acquire(frame);
        return hold(predicted);
    }

    std::optional<TrackedFace> follow_profile(const cv::Mat& frame) {
        ++unconfirmed;
        look_at(frame, predicted);
        // The cascade's box is about 1.3 times the frontal detector's (on rendered turns).
        const Box frontal = expand(predicted, 1 / profile_box_scale);
        if (auto f = frontal_near(frame, frontal, 1.6, 0.2)) return confirmed(f->box);
        if (auto p = profile_near(frame, predicted, 0.2, side)) return profile_face(*p);
        // Turned beyond the profile detector too: still there while nothing says otherwise.
        if (!may_hold()) return acquire(frame);
        return issue(predicted, TrackSource::profile);
    }

    // Whether `frame` starts another shot than the last textured frame's: unlike it both as a
    // whole and away from the face (a hand over the face and an arm in the background change
    // one of them at most; a cut, both).
    bool scene_cut(const cv::Mat& frame) {
        cv::Mat t = thumbnail(frame);
        if (t.empty() || !similarity_away(t, t, frame.size(), std::nullopt)) return false;  // flat: keep the last
        bool cut = false;
        if (!last_thumbnail.empty()) {
            const auto whole = similarity_away(t, last_thumbnail, frame.size(), std::nullopt);
            const auto away = last_seen ? similarity_away(t, last_thumbnail, frame.size(), expand(*last_seen, 2.0)) : whole;
            cut = whole && away && *whole < cut_similarity && *away < cut_similarity;
        }
        last_thumbnail = std::move(t);
        return cut;
    }

    std::optional<TrackedFace> next(const cv::Mat& image) {
        awaiting_update = false;
        new_face = false;
        if (since_profile < (1L << 30)) ++since_profile;
        frame_gray = detail::to_gray(image);
        const cv::Mat& frame = frame_gray;
        // After a cut the face is looked for on the whole frame (a held box would wait there
        // for the last shot's face for up to max_hold frames), and any face found is a new one:
        // another shot, perhaps another person.
        if (scene_cut(frame)) {
            refit = false;
            since_seen = 0;
            auto face = acquire(frame);
            new_face = face.has_value();
            return face;
        }
        if (refit) return refit_track(frame);
        switch (mode) {
            case Mode::lost:
                ++since_seen;
                return acquire(frame);
            case Mode::held: return follow_hold(frame);
            case Mode::profile: return follow_profile(frame);
            case Mode::tracking: break;
        }
        return follow_track(frame);
    }

    bool update(const FaceLandmarks& landmarks, const Visibility* visibility) {
        if (!awaiting_update) return issued_source == TrackSource::profile && mode == Mode::profile;
        awaiting_update = false;
        covered = visibility && any_covered(*visibility);
        if (issued_source == TrackSource::held) return true;  // the box stays; the points drift
        const Box bounds = landmarks.shape_bounds();
        const double turn = shape_turn(landmarks);
        // A shape that showed a clear turn and falls back toward frontal (or beyond) from one
        // frame to the next has lost the face: the predictor's mean shape, not the head.
        const bool collapsed = std::fabs(fitted_turn) >= 0.3 && (fitted_turn - turn) * (fitted_turn > 0 ? 1 : -1) > 0.3;
        if (issued_source == TrackSource::detected && !covered) calibration.learn(issued, bounds);
        const Box derived = calibration.apply(bounds);
        // The predictor always returns a shape; when the face has gone from the box, the shape
        // collapses or wanders off it. Then the face is looked for again (next()).
        const double size_ratio = std::sqrt(std::max(1e-6f, derived.area()) / std::max(1e-6f, issued.area()));
        const bool fits = iou(derived, issued) >= 0.45 && size_ratio >= 0.7 && size_ratio <= 1.4 && bounds.width >= 8;
        if ((!fits || collapsed) && issued_source == TrackSource::tracked) {
            refit = true;
            return false;
        }
        // Points placed under a cover drift with it: they do not move the box.
        predicted = covered ? issued : derived;
        fitted_turn = turn;
        last_seen = predicted;
        if (refresh_template && !covered) {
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
bool FaceTracker::update(const FaceLandmarks& landmarks) { return impl_->update(landmarks, nullptr); }
bool FaceTracker::update(const FaceLandmarks& landmarks, const Visibility& visibility) {
    return impl_->update(landmarks, &visibility);
}
void FaceTracker::reset() {
    const TrackerOptions options = impl_->options;
    SplitRunner split = std::move(impl_->split);
    impl_ = std::make_unique<Impl>(options);
    share_search(std::move(split));
}

void FaceTracker::share_search(SplitRunner split) {
    impl_->split = split;
    impl_->detector.share_search(std::move(split));
}
bool FaceTracker::started_new_face() const { return impl_->new_face; }
long FaceTracker::full_detections() const { return impl_->full_runs; }
long FaceTracker::region_detections() const { return impl_->region_runs; }
long FaceTracker::profile_detections() const { return impl_->profile_runs; }
double FaceTracker::full_detection_seconds() const { return impl_->full_seconds; }
double FaceTracker::region_detection_seconds() const { return impl_->region_seconds; }
double FaceTracker::profile_detection_seconds() const { return impl_->profile_seconds; }

}  // namespace v1
}  // namespace slface
