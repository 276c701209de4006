#include <algorithm>
#include <new>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <future>
#include <mutex>
#include <system_error>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "core/image.hpp"
#include "core/stopwatch.hpp"
#include "slface/pipeline/analyzer.hpp"

#include "slface/face/still_faces.hpp"
#include "slface/headpose/profile_yaw.hpp"

namespace slface {
inline namespace v1 {

namespace {

// The angle of a pose, as the smoothing sees it: a flagged pose (pose_trusted) is a gap.
std::optional<double> angle_of(const FrameResult& f, int which) {
    if (!f.face || f.face->pose_confidence < pose_trusted) return std::nullopt;
    return which == 0 ? f.face->pose.yaw : which == 1 ? f.face->pose.pitch : f.face->pose.roll;
}

using detail::Stopwatch;

// Every offset_every-th frame, when trusted, makes the fits without one eye (see observe).
constexpr std::int64_t offset_every = 4;

int checked_threads(const char* what, int threads) {
    if (threads < 0)
        throw Error(ErrorCode::invalid_argument,
                    std::string(what) + ": threads must be 0 (automatic) or more, not " + std::to_string(threads));
    return threads;
}

// The worker threads of AnalyzerOptions::threads.
int worker_count(int threads) {
    if (threads == 0) threads = std::thread::hardware_concurrency() >= 2 ? 2 : 1;
    return std::max(1, threads) - 1;
}

// `f()`, its time added to `total`.
template <class F>
auto timed(double& total, F&& f) {
    const Stopwatch watch(total);
    return f();
}

}  // namespace

MeasuredParts measured_parts(const Visibility& v) {
    if (v[std::size_t(FaceRegion::face)].covered()) return MeasuredParts::none();
    MeasuredParts m;
    m.mouth = !v[std::size_t(FaceRegion::mouth)].covered();
    m.left_eye = !v[std::size_t(FaceRegion::left_eye)].covered();
    m.right_eye = !v[std::size_t(FaceRegion::right_eye)].covered();
    m.left_brow = !v[std::size_t(FaceRegion::left_brow)].covered();
    m.right_brow = !v[std::size_t(FaceRegion::right_brow)].covered();
    return m;
}

double pose_confidence(const Visibility& v) {
    // The regions the pose rests on (the eyes, the mouth, the face as a whole) bring it below
    // pose_trusted when one of them is covered; a brow only lowers it.
    auto term = [&](FaceRegion r, double floor) { return floor + (1.0 - floor) * double(v[std::size_t(r)].visible); };
    return term(FaceRegion::face, 0.3) * term(FaceRegion::mouth, 0.3) * term(FaceRegion::left_eye, 0.3) *
           term(FaceRegion::right_eye, 0.3) * term(FaceRegion::left_brow, 0.8) * term(FaceRegion::right_brow, 0.8);
}

struct VideoAnalyzer::Impl {
    AnalyzerOptions options;
    // With workers, the first stream's FaceTracker is built on another thread while the shape
    // predictor loads (its detectors take about as long): start-up on two cores. The thread
    // is joined before the constructor returns: no thread of the analyzer's outlives its
    // construction. A process may fork right after it (Python's multiprocessing does), and a
    // child would wait forever for a lock held by a thread it does not have (the fuzz
    // regression test's child hung once in CI; which lock it waited for was not caught, most
    // likely one of the detector's set-up, which that thread runs).
    std::future<FaceTracker> spare_build;
    std::mutex spare_mutex;
    std::optional<FaceTracker> spare_tracker;
    LandmarkDetector landmarks;
    std::unique_ptr<HeadPoseEstimator> pose;
    LandmarkEnsemble ensemble;
    std::unique_ptr<StateClassifier> states;
    std::optional<ProfileYaw> profile_yaw;  // the yaw of far turns; nullopt: the fixed profile_yaw
    std::vector<double> kernel;
    // analyze_image's face detectors, built on first use: dlib's detector keeps scratch
    // buffers, so each call borrows one of its own (a video's FaceTracker has its own too).
    std::mutex detectors_mutex;
    std::vector<std::unique_ptr<FaceDetector>> idle_detectors;

    explicit Impl(const AnalyzerOptions& o)
        : options(o),
          spare_build(build_tracker_ahead(o)),
          landmarks(o.shape_predictor_path),
          pose(make_head_pose_estimator(o.pose_method, o.models_dir)),
          ensemble(LandmarkEnsembleOptions{parse_landmark_method(o.landmark_method), default_ensemble_table()}),
          states(load_states(o)),
          profile_yaw(load_profile_yaw(o)),
          kernel(zero_phase_kernel(o.smoothing)) {
        if (!spare_build.valid()) return;
        try {
            spare_tracker.emplace(spare_build.get());  // get() joins std::async's thread
        } catch (...) {  // the first stream builds its own, and reports what went wrong
        }
        spare_build = {};
    }

    static std::future<FaceTracker> build_tracker_ahead(const AnalyzerOptions& o) {
        if (worker_count(o.threads) == 0) return {};
        try {
            return std::async(std::launch::async, [options = o.tracker] { return FaceTracker(options); });
        } catch (const std::system_error&) {  // no thread to be had: the stream builds its own
            return {};
        }
    }

    // A FaceTracker for a new stream: the one built ahead (once), else a new one.
    FaceTracker new_tracker() {
        std::optional<FaceTracker> ahead;
        {
            const std::lock_guard<std::mutex> lock(spare_mutex);
            ahead.swap(spare_tracker);
        }
        return ahead ? std::move(*ahead) : FaceTracker(options.tracker);
    }

    // A face detector for one analyze_image call, back to `idle_detectors` afterwards.
    struct BorrowedDetector {
        Impl& owner;
        std::unique_ptr<FaceDetector> detector;
        explicit BorrowedDetector(Impl& impl) : owner(impl) {
            {
                const std::lock_guard<std::mutex> lock(owner.detectors_mutex);
                if (!owner.idle_detectors.empty()) {
                    detector = std::move(owner.idle_detectors.back());
                    owner.idle_detectors.pop_back();
                }
            }
            if (!detector) detector = std::make_unique<FaceDetector>(owner.options.tracker);
        }
        ~BorrowedDetector() {
            try {
                const std::lock_guard<std::mutex> lock(owner.detectors_mutex);
                owner.idle_detectors.push_back(std::move(detector));
            } catch (...) {  // out of memory: the detector is dropped
            }
        }
        BorrowedDetector(const BorrowedDetector&) = delete;
        BorrowedDetector& operator=(const BorrowedDetector&) = delete;
    };

    // `image` is the frame as given (colour, for the methods that look at skin). With
    // `visibility`, the features of covered regions are unmeasured and the pose is rated.
    // `offset_frame`: whether a trusted frame makes the fits without one eye (pose_without_eye).
    FaceObservation observe(const cv::Mat& image, const Box& box, TrackSource source, const FaceLandmarks& lm,
                            const std::optional<Visibility>& visibility = std::nullopt, bool offset_frame = false) const {
        FaceObservation obs;
        obs.box = box;
        obs.source = source;
        obs.landmarks = lm;
        obs.pose = pose->estimate(image, lm, box);
        obs.pose_confidence = visibility ? pose_confidence(*visibility) : 1.0;
        if (visibility && pose->uses_visibility()) {
            // The fits without one eye's points that trusted_poses reads: on the covered eye's
            // frames, and on every offset_every-th trusted frame for the video's offset (two
            // fits on every frame took the pose's stage from 0.10 to 0.26 ms a frame: RESULTS).
            const bool sample = offset_frame && obs.pose_confidence >= pose_trusted;
            for (FaceRegion eye : {FaceRegion::left_eye, FaceRegion::right_eye}) {
                if (!sample && !(*visibility)[std::size_t(eye)].covered()) continue;
                Visibility one{};
                one[std::size_t(eye)].visible = 0.0f;
                obs.pose_without_eye[eye == FaceRegion::left_eye ? 0 : 1] = pose->estimate_visible(image, lm, box, one);
            }
        }
        const EnsembleLandmarks ext = ensemble.locate(image, lm);
        obs.landmarks.extended = ext.points;
        obs.point_source = ext.source;
        obs.visibility = visibility;
        obs.features = compute_facial_features(obs.landmarks, visibility ? measured_parts(*visibility) : MeasuredParts{});
        return obs;
    }

    static std::unique_ptr<StateClassifier> load_states(const AnalyzerOptions& o) {
        if (o.state_models == "none") return nullptr;
        std::string path = o.state_models;
        if (path.empty()) {
            path = (o.models_dir.empty() ? default_models_dir() : o.models_dir) + "/states.txt";
            std::error_code ec;
            if (!std::filesystem::exists(path, ec)) return nullptr;
        }
        return std::make_unique<StateClassifier>(StateClassifier::load(path));
    }

    static std::optional<ProfileYaw> load_profile_yaw(const AnalyzerOptions& o) {
        if (o.profile_yaw_model == "none") return std::nullopt;
        std::string path = o.profile_yaw_model;
        if (path.empty()) {
            path = (o.models_dir.empty() ? default_models_dir() : o.models_dir) + "/profile_yaw.txt";
            std::error_code ec;
            if (!std::filesystem::exists(path, ec)) return std::nullopt;
        }
        return ProfileYaw(path);
    }

    // The smoothed pose of buffer[at], from its neighbours within the kernel's reach.
    std::optional<HeadPose> smoothed_at(const std::deque<FrameResult>& buffer, long at) const {
        const auto& centre = buffer[std::size_t(at)].face;
        if (!centre) return std::nullopt;
        if (centre->pose_confidence < pose_trusted) return centre->pose;  // flagged: its own, unsmoothed
        const long half = long(kernel.size() / 2);
        HeadPose out;
        std::vector<std::optional<double>> window(kernel.size());
        for (int which = 0; which < 3; ++which) {
            for (long k = -half; k <= half; ++k) {
                const long j = at + k;
                window[std::size_t(k + half)] =
                    (j >= 0 && j < long(buffer.size())) ? angle_of(buffer[std::size_t(j)], which) : std::nullopt;
            }
            const double v = *filter_at(window, kernel);
            (which == 0 ? out.yaw : which == 1 ? out.pitch : out.roll) = v;
        }
        return out;
    }
};

namespace {
const AnalyzerOptions& checked(const AnalyzerOptions& o) {
    checked_threads("AnalyzerOptions::threads", o.threads);
    return o;
}
}  // namespace

VideoAnalyzer::VideoAnalyzer(const AnalyzerOptions& options) : impl_(std::make_unique<Impl>(checked(options))) {}
VideoAnalyzer::~VideoAnalyzer() = default;
VideoAnalyzer::VideoAnalyzer(VideoAnalyzer&&) noexcept = default;
VideoAnalyzer& VideoAnalyzer::operator=(VideoAnalyzer&&) noexcept = default;

const AnalyzerOptions& VideoAnalyzer::options() const { return impl_->options; }
const HeadPoseEstimator& VideoAnalyzer::pose_estimator() const { return *impl_->pose; }
const LandmarkDetector& VideoAnalyzer::landmark_detector() const { return impl_->landmarks; }
const StateClassifier* VideoAnalyzer::state_models() const { return impl_->states.get(); }

TrackFrame track_frame(const FrameResult& f) {
    TrackFrame t;
    t.index = f.index;
    t.time_ms = f.time_ms;
    t.pose_confidence = 0.0;
    if (f.face) {
        t.box = f.face->box;
        t.face_source = f.face->source;
        t.visibility = f.face->visibility;
        t.pose_confidence = f.face->pose_confidence;
        t.pose = f.face->pose;
        t.pose_without_eye = f.face->pose_without_eye;
        if (f.face->fitted) {
            t.shape = f.face->landmarks.shape;
            t.extended = f.face->landmarks.extended;
            t.point_source = f.face->point_source;
            t.features = f.face->features;
        }
    }
    t.smoothed = f.smoothed;
    return t;
}

std::vector<FaceObservation> VideoAnalyzer::analyze_image(const cv::Mat& image) {
    check_pixel_limit("analyze_image", image.cols, image.rows, ErrorCode::invalid_argument);
    const cv::Mat bgr = detail::to_bgr(image);
    // The one still-image face finder (find_still_faces: a large image is searched on a
    // scaled-down copy, a tight crop once more padded); the landmarks, the pose and the
    // features come from the full image.
    std::vector<FaceObservation> out;
    const Impl::BorrowedDetector detector(*impl_);
    for (const auto& face : find_still_faces(image, *detector.detector, impl_->landmarks)) {
        out.push_back(impl_->observe(bgr, face.box, TrackSource::detected, face.landmarks));
        out.back().score = face.score;
    }
    return out;
}

namespace {

// Work for a WorkerPool; `done` and `error` are guarded by the pool's mutex.
struct Task {
    std::function<void()> work;
    bool done = false;
    std::exception_ptr error;
};

// Threads that run the stream's independent work (VideoAnalyzer::Impl::observe, and the 68-point
// fits made ahead): functions of their inputs and of the analyzer's immutable models only.
// A thread that waits for a task runs queued ones meanwhile (the caller's thread helps).
class WorkerPool {
public:
    explicit WorkerPool(int workers) {
        for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
    }
    ~WorkerPool() {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            stopping_ = true;
        }
        wake_.notify_all();
        for (auto& t : threads_) t.join();
    }
    WorkerPool(const WorkerPool&) = delete;
    WorkerPool& operator=(const WorkerPool&) = delete;

    std::size_t workers() const { return threads_.size(); }
    // `urgent` ones (a fit the caller's thread will wait for) go before the others.
    void submit(std::shared_ptr<Task> task, bool urgent) {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            if (urgent) todo_.push_front(std::move(task));
            else todo_.push_back(std::move(task));
        }
        wake_.notify_one();
    }
    bool done(const Task& task) {
        const std::lock_guard<std::mutex> lock(mutex_);
        return task.done;
    }
    void wait(const Task& task) {
        std::unique_lock<std::mutex> lock(mutex_);
        while (!task.done) {
            if (todo_.empty()) finished_.wait(lock);
            else run_next(lock);
        }
    }

private:
    // Runs the first queued task with the lock released.
    void run_next(std::unique_lock<std::mutex>& lock) {
        const std::shared_ptr<Task> task = std::move(todo_.front());
        todo_.pop_front();
        lock.unlock();
        std::exception_ptr error;
        try {
            task->work();
        } catch (...) {
            error = std::current_exception();
        }
        lock.lock();
        task->error = error;
        task->done = true;
        finished_.notify_all();
    }
    void work() {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            wake_.wait(lock, [&] { return stopping_ || !todo_.empty(); });
            if (stopping_) return;
            run_next(lock);
        }
    }

    std::mutex mutex_;
    std::condition_variable wake_, finished_;
    std::deque<std::shared_ptr<Task>> todo_;
    bool stopping_ = false;
    std::vector<std::thread> threads_;
};

// One frame between push() and the smoothing: its result and, while the observation is still
// to be made, what it is made from.
struct PendingFrame {
    FrameResult result;
    cv::Mat image;  // the frame as given (colour), not written to by anyone until released
    Box box;
    TrackSource source = TrackSource::none;
    FaceLandmarks landmarks;
    std::optional<Visibility> seen;
    bool to_observe = false;
    double seconds = 0.0;  // the observation's time
    std::shared_ptr<Task> observation;  // when a worker makes it
};

// The 68 points of a frame fitted ahead, on a worker, on the box the tracker is expected to give.
struct Speculation {
    struct Fit {
        FaceLandmarks landmarks;
        double seconds = 0.0;
        std::atomic<bool> wanted{true};  // false: the box was not the tracker's, skip the fit
    };
    Box box;
    std::shared_ptr<Fit> fit = std::make_shared<Fit>();
    std::shared_ptr<Task> task = std::make_shared<Task>();
};

// FaceTracker's box calibration, copied (src/face/face_tracker.cpp, BoxCalibration: how a
// detector box sits on the bounds of the points fitted in it, learnt from each detection):
// while it tracks, the tracker's next box is apply(the points' bounds). The stream uses it only
// to guess that box, to fit the next frame's points ahead; the guess is used only when the
// tracker's box is exactly it, so a wrong one (a detection, a cover, a refit, or this copy
// drifting from the tracker's) costs only that fit, never a difference in the results.
struct BoxGuess {
    double dx = -0.03, dy = 0.05, sw = 1.03, sh = 0.95;
    bool learnt = false;

    Box apply(const Box& bounds) const {
        return {float(bounds.x + dx * bounds.width), float(bounds.y + dy * bounds.height), float(sw * bounds.width),
                float(sh * bounds.height)};
    }
    void learn(const Box& detection, const Box& bounds) {
        if (bounds.width < 1 || bounds.height < 1) return;
        const double ndx = (detection.x - bounds.x) / bounds.width, ndy = (detection.y - bounds.y) / bounds.height;
        const double nsw = detection.width / bounds.width, nsh = detection.height / bounds.height;
        const double a = learnt ? 0.3 : 1.0;
        dx += a * (ndx - dx);
        dy += a * (ndy - dy);
        sw += a * (nsw - sw);
        sh += a * (nsh - sh);
        learnt = true;
    }
    // The box the tracker gives the frame after one whose box was `face` and whose points are
    // `lm`, when nothing is covered and no detector runs.
    Box next_box(const TrackedFace& face, const FaceLandmarks& lm) const {
        if (face.source == TrackSource::held) return face.box;  // a held box stays
        BoxGuess after = *this;
        if (face.source == TrackSource::detected) after.learn(face.box, lm.shape_bounds());
        return after.apply(lm.shape_bounds());
    }
};

bool same_box(const Box& a, const Box& b) { return a.x == b.x && a.y == b.y && a.width == b.width && a.height == b.height; }

bool any_covered(const Visibility& v) {
    return std::any_of(v.begin(), v.end(), [](const RegionVisibility& r) { return r.covered(); });
}

}  // namespace

struct FrameStream::Impl {
    VideoAnalyzer::Impl& analyzer;
    FrameCallback on_frame;
    FaceTracker tracker;
    VisibilityModel visibility;
    BoxGuess guess;  // follows the tracker's calibration
    std::int64_t last_detected = -1;  // the last frame whose box the frontal detector gave
    long half;
    std::int64_t pushed = 0;
    // Frames wait here until the smoothing has seen `half` frames after them; the ones before
    // them stay as long as they are within the kernel's reach. Memory stays bounded.
    std::deque<FrameResult> buffer;
    long next_emit = 0;  // position in `buffer` of the next frame to hand out
    StreamTimings times;  // the detectors' times are the tracker's own (timings())

    // With workers, the last frame pushed waits here with its box and its 68 points for its
    // visibility and the tracker's update, done in the next push() while a worker fits the next
    // frame's points ahead (the tracker, the points and the visibility still see the frames in
    // the serial order, one after the other).
    struct Open {
        std::unique_ptr<PendingFrame> frame;
        cv::Mat bgr, gray;
        TrackedFace face;
        FaceLandmarks landmarks;
    };
    std::optional<Open> open;
    // Frames past the sequential part, not yet in `buffer`, in order (at most two: the last
    // one closed, and one without points): each push() waits for their observations.
    std::deque<std::unique_ptr<PendingFrame>> in_flight;
    std::unique_ptr<WorkerPool> pool;  // declared last: its threads stop before the frames go

    Impl(VideoAnalyzer::Impl& a, FrameCallback cb, int threads)
        : analyzer(a), on_frame(std::move(cb)), tracker(a.new_tracker()), half(long(a.kernel.size() / 2)) {
        if (const int workers = worker_count(threads); workers > 0) {
            pool = std::make_unique<WorkerPool>(workers);
            // The detector's searches (every verify_interval frames around the face, and on
            // whole frames up to 720x576) give a share of their pyramid to the worker, idle then:
            // no fit ahead is made for such a frame. The faces found are the same.
            tracker.share_search([this](const std::function<void()>& theirs, const std::function<void()>& mine) {
                auto task = std::make_shared<Task>();
                task->work = theirs;
                pool->submit(task, true);
                std::exception_ptr error;
                try {
                    mine();
                } catch (...) {
                    error = std::current_exception();
                }
                pool->wait(*task);  // `theirs` refers to the caller's stack: never return before it ends
                if (error) std::rethrow_exception(error);
                if (task->error) std::rethrow_exception(task->error);
            });
        }
    }

    // A far turn only the profile detector found: present, the turn's sign and the profile
    // box's approximate yaw, nothing fitted. A box the tracker carried on (turned beyond the
    // cascade too) can lie outside a frame smaller than the one it was found in (a stream's
    // frames may change size): then the fixed profile_yaw.
    FaceObservation profile_observation(const TrackedFace& face, const cv::Mat& gray) const {
        FaceObservation obs;
        obs.box = face.box;
        obs.source = TrackSource::profile;
        obs.fitted = false;
        const cv::Rect inside = cv::Rect(int(face.box.x), int(face.box.y), int(face.box.width), int(face.box.height)) &
                                cv::Rect(0, 0, gray.cols, gray.rows);
        obs.pose.yaw = analyzer.profile_yaw && inside.width >= 8 && inside.height >= 8
                           ? analyzer.profile_yaw->estimate(gray, face.box, face.side)
                           : face.side * profile_yaw;
        obs.pose_confidence = 0.3;
        return obs;
    }

    // The head pose, the 22 points and the features of a fitted frame (on a worker when
    // pipelined: reads only the frame and the analyzer's immutable models).
    void observe(PendingFrame& f) const {
        const Stopwatch watch(f.seconds);
        f.result.face = analyzer.observe(f.image, f.box, f.source, f.landmarks, f.seen, f.result.index % offset_every == 0);
        f.image.release();
    }

    void emit_ready(bool flush) {
        while (next_emit < long(buffer.size()) && (flush || long(buffer.size()) - 1 - next_emit >= half)) {
            FrameResult& f = buffer[std::size_t(next_emit)];
            const Stopwatch watch(times.output);
            f.smoothed = analyzer.smoothed_at(buffer, next_emit);
            if (on_frame) on_frame(f);
            ++next_emit;
            while (next_emit > half) {
                buffer.pop_front();
                --next_emit;
            }
        }
    }

    // Moves the frames of `in_flight` to the smoothing, in order, once observed, handing out
    // those it lets go. A worker's exception is thrown here, on the caller's thread (that frame
    // is dropped).
    void collect() {
        while (!in_flight.empty()) {
            PendingFrame& head = *in_flight.front();
            if (head.observation && !pool->done(*head.observation)) {
                const Stopwatch watch(times.waiting);
                pool->wait(*head.observation);
            }
            times.observation += head.seconds;
            const std::exception_ptr error = head.observation ? head.observation->error : nullptr;
            if (!error) buffer.push_back(std::move(head.result));
            in_flight.pop_front();
            if (error) std::rethrow_exception(error);
            emit_ready(false);
        }
    }

    // A frame past the sequential part: its observation made here, or handed to the pool.
    void queue(std::unique_ptr<PendingFrame> f) {
        if (f->to_observe && pool) {
            PendingFrame* p = f.get();
            f->observation = std::make_shared<Task>();
            f->observation->work = [this, p] { observe(*p); };
            pool->submit(f->observation, false);
        } else if (f->to_observe) {
            observe(*f);
        }
        in_flight.push_back(std::move(f));
    }

    std::optional<TrackedFace> next_face(const cv::Mat& gray) {
        auto face = timed(times.tracker, [&] { return tracker.next(gray); });
        // Another person's face: the looks learnt were the last one's (a cut between two
        // characters of Megamind.avi had 108 of its 270 frames called covered: docs/RESULTS.md).
        if (tracker.started_new_face()) visibility.reset();
        return face;
    }
    static bool fittable(const std::optional<TrackedFace>& face) { return face && face->source != TrackSource::profile; }

    FaceLandmarks fit(const cv::Mat& gray, const Box& box) {
        ++times.fits;
        return timed(times.landmarks, [&] { return analyzer.landmarks.detect(gray, box); });
    }

    // What is seen of the points, and the tracker told both (a covered region keeps the box
    // from following the points; a held box keeps its points, marked covered).
    bool conclude(const cv::Mat& bgr, const TrackedFace& face, const FaceLandmarks& lm, std::optional<Visibility>& seen) {
        if (analyzer.options.detect_occlusion)
            seen = timed(times.visibility, [&] { return visibility.observe(bgr, lm); });
        else
            seen = Visibility{};  // every region visible
        if (face.source == TrackSource::detected && !any_covered(*seen)) guess.learn(face.box, lm.shape_bounds());
        return timed(times.tracker, [&] { return tracker.update(lm, *seen); });
    }

    // The sequential part of a frame after its box (`face`) and, for a box to fit, its points:
    // the visibility, the tracker's update, and a second look when the points do not fit the
    // box. Leaves the observation to make in `f`.
    void complete(PendingFrame& f, const cv::Mat& bgr, const cv::Mat& gray, std::optional<TrackedFace> face,
                  std::optional<FaceLandmarks> lm) {
        std::optional<Visibility> seen;
        if (lm && !conclude(bgr, *face, *lm, seen)) {
            face = next_face(gray);  // the tracked box lost the face: look for it again
            lm.reset();
            if (fittable(face)) {
                lm = fit(gray, face->box);
                conclude(bgr, *face, *lm, seen);
            }
        }
        if (face && face->source == TrackSource::profile) {
            f.result.face = profile_observation(*face, gray);
        } else if (face && lm) {
            f.to_observe = true;
            f.image = bgr;
            f.box = face->box;
            f.source = face->source;
            f.landmarks = *lm;
            f.seen = seen;
        }
    }

    // The open frame's visibility and update, and it goes on to its observation.
    void close_open() {
        if (!open) return;
        Open o = std::move(*open);
        open.reset();
        complete(*o.frame, o.bgr, o.gray, o.face, o.landmarks);
        queue(std::move(o.frame));
    }

    // Fits, on a worker, the points of the frame after the open one, on the box the tracker is
    // expected to give it.
    std::shared_ptr<Speculation> fit_ahead(const cv::Mat& gray) {
        if (!open) return nullptr;
        if (open->face.source == TrackSource::detected) last_detected = open->frame->result.index;
        // The tracker checks its box with the detector every verify_interval frames: the box it
        // gives then is the detector's, no guess (a fit ahead would only be wasted).
        const int every = analyzer.options.tracker.verify_interval;
        if (every > 0 && last_detected >= 0 && (pushed - 1 - last_detected) % every == 0) return nullptr;
        auto s = std::make_shared<Speculation>();
        s->box = guess.next_box(open->face, open->landmarks);
        s->task->work = [fit = s->fit, box = s->box, gray, &detector = analyzer.landmarks] {
            if (!fit->wanted) return;
            const Stopwatch watch(fit->seconds);
            fit->landmarks = detector.detect(gray, box);
        };
        pool->submit(s->task, true);
        ++times.speculative_fits;
        return s;
    }

    // The frame's points: the ones fitted ahead when they were fitted on the tracker's box.
    FaceLandmarks fit_or_take(const cv::Mat& gray, const Box& box, const std::shared_ptr<Speculation>& ahead) {
        if (!ahead || !same_box(ahead->box, box)) {
            if (ahead) ahead->fit->wanted = false;
            return fit(gray, box);
        }
        {
            const Stopwatch watch(times.waiting);
            pool->wait(*ahead->task);
        }
        if (ahead->task->error) std::rethrow_exception(ahead->task->error);
        ++times.fits;
        ++times.speculative_hits;
        times.landmarks += ahead->fit->seconds;
        times.landmarks_ahead += ahead->fit->seconds;
        return ahead->fit->landmarks;
    }

    // With workers: this frame's points are fitted ahead while the open frame is completed;
    // then this frame is tracked and stays open (or, without points, goes on at once). The
    // frames before it are handed out as far as the look-ahead lets them.
    void push_pipelined(std::unique_ptr<PendingFrame> f, const cv::Mat& bgr, const cv::Mat& gray) {
        const std::shared_ptr<Speculation> ahead = fit_ahead(gray);
        close_open();
        std::optional<TrackedFace> face = next_face(gray);
        if (fittable(face)) {
            FaceLandmarks lm = fit_or_take(gray, face->box, ahead);
            open = Open{std::move(f), bgr, gray, *face, std::move(lm)};
        } else {
            complete(*f, bgr, gray, face, std::nullopt);
            queue(std::move(f));
        }
        collect();
    }

    // `shared`: the caller never writes to the frame's pixels (a VideoReader's frames), so they
    // may be read after push() returns without a copy.
    void push(const cv::Mat& image, double time_ms, const cv::Mat& given_gray, bool shared) {
        const Stopwatch watch(times.total);
        check_pixel_limit("FrameStream::push", image.cols, image.rows, ErrorCode::invalid_argument);
        cv::Mat gray = given_gray.empty() ? detail::to_gray(image) : given_gray;
        cv::Mat bgr = image.channels() == 4 ? detail::to_bgr(image) : image;
        auto f = std::make_unique<PendingFrame>();
        f->result.index = pushed++;
        f->result.time_ms = time_ms;
        if (!pool) {
            std::optional<TrackedFace> face = next_face(gray);
            std::optional<FaceLandmarks> lm;
            if (fittable(face)) lm = fit(gray, face->box);
            complete(*f, bgr, gray, face, lm);
            queue(std::move(f));
            collect();
            return;
        }
        // The frame is read after push() returns (the caller may reuse its buffers): a copy.
        if (!shared) {
            const bool one = gray.data == bgr.data;  // a grey frame
            if (bgr.data == image.data) bgr = bgr.clone();
            if (one) gray = bgr;
            else if (gray.data == image.data || gray.data == given_gray.data) gray = gray.clone();
        }
        push_pipelined(std::move(f), bgr, gray);
    }

    StreamTimings timings() const {
        StreamTimings t = times;
        t.frames = pushed;
        t.full_detection = tracker.full_detection_seconds();
        t.region_detection = tracker.region_detection_seconds();
        t.profile_detection = tracker.profile_detection_seconds();
        t.full_detections = tracker.full_detections();
        t.region_detections = tracker.region_detections();
        t.profile_detections = tracker.profile_detections();
        t.workers = pool ? int(pool->workers()) : 0;
        return t;
    }

    void finish() {
        const Stopwatch watch(times.total);
        close_open();
        collect();
        emit_ready(true);
        buffer.clear();
        next_emit = 0;
    }
};

FrameStream::FrameStream(VideoAnalyzer& analyzer, FrameCallback on_frame) : FrameStream(analyzer, std::move(on_frame), 1) {}
FrameStream::FrameStream(VideoAnalyzer& analyzer, FrameCallback on_frame, int threads)
    : impl_(std::make_unique<Impl>(*analyzer.impl_, std::move(on_frame), checked_threads("FrameStream", threads))) {}
FrameStream::~FrameStream() = default;
void FrameStream::push(const cv::Mat& frame, double time_ms, const cv::Mat& gray) {
    impl_->push(frame, time_ms, gray, false);
}
int FrameStream::latency() const { return int(impl_->half) + (impl_->pool ? 1 : 0); }
void FrameStream::finish() { impl_->finish(); }
std::int64_t FrameStream::frames() const { return impl_->pushed; }
StreamTimings FrameStream::timings() const { return impl_->timings(); }

VideoInfo VideoAnalyzer::run(const std::string& path, const FrameCallback& on_frame, const ProgressCallback& progress) {
    VideoReader reader(path, true, impl_->options.max_frames);
    VideoInfo info = reader.info();
    FrameStream stream(*this, on_frame, impl_->options.threads);
    DecodedFrame frame;
    const int every = std::max(1, impl_->options.progress_every);
    while (reader.read(frame)) {
        // The reader's frames are each decoded into their own buffers, never written to again.
        stream.impl_->push(frame.bgr, frame.time_ms, frame.gray, true);
        const std::int64_t count = stream.frames();
        if (progress && count % every == 0 && !progress(Progress{count, info.frame_count, frame.time_ms}))
            throw Error(ErrorCode::cancelled, path + ": cancelled");
    }
    const std::int64_t count = stream.frames();
    if (count == 0) throw Error(ErrorCode::decode, path + ": no frame could be decoded");
    stream.finish();
    if (progress && !progress(Progress{count, count, frame.time_ms}))
        throw Error(ErrorCode::cancelled, path + ": cancelled");
    info.frame_count = count;
    info.ended_early = reader.info().ended_early;
    return info;
}

Track VideoAnalyzer::analyze(const std::string& path, const ProgressCallback& progress) {
    TrackFrames frames;
    frames.spill_after(impl_->options.spill_after_frames, impl_->options.spill_dir);
    // The frames' room is taken once, from the container's count (with 5% for an estimated
    // one), as soon as the first progress report gives it: a vector left to double holds up to
    // twice the frames' bytes, and both buffers during its last copy (on franck.mp4 at 720x576
    // looped to 15 minutes, 21602 frames, the peak held 32768 TrackFrames; docs/RESULTS.md).
    // Pages never written cost no memory. Past spill_after_frames this makes the spill file at
    // once (and takes its room on the disk), so a folder that cannot hold it fails early; in
    // memory, a count past 2^20 frames (11 hours at 25 fps) or a reservation the system refuses
    // leaves the vector to grow.
    bool reserved = false;
    const ProgressCallback reserving = [&frames, &progress, &reserved](const Progress& p) {
        if (!reserved && p.frames_total > 0) {
            reserved = true;
            const auto want = std::size_t(std::min<std::int64_t>(p.frames_total + p.frames_total / 20 + 16, 1 << 20));
            try {
                if (want > frames.capacity()) frames.reserve(want);
            } catch (const std::bad_alloc&) {
            }
        }
        return progress ? progress(p) : true;
    };
    VideoInfo video = run(
        path, [&frames](const FrameResult& f) { frames.push_back(track_frame(f)); }, reserving);
    return finish_track(std::move(video), std::move(frames));
}

Track VideoAnalyzer::finish_track(VideoInfo video, TrackFrames frames) const {
    Track track;
    track.video = std::move(video);
    track.frames = std::move(frames);
    const double step = track.video.fps > 0 ? 1000.0 / track.video.fps : 40.0;
    track.duration_ms = track.frames.empty() ? 0.0 : track.frames.back().time_ms + step;
    if (impl_->states) estimate_states(track, *impl_->states, impl_->options.median_window);
    analyze_track(track, impl_->options.analysis);
    return track;
}

}  // namespace v1
}  // namespace slface
