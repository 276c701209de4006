// The pipeline: a video (or a still, or frames pushed one by one) through FaceTracker,
// LandmarkDetector, a HeadPoseEstimator and the LandmarkEnsemble, frame by frame, with the
// paper's low-pass filter over the angle tracks and the geometric features of each frame; then,
// over the whole Track, the facial states and the analysis of slface/pipeline/track.hpp, done
// once here so that every exporter maps the same results.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/features/features.hpp"
#include "slface/headpose/head_pose.hpp"
#include "slface/ensemble/landmark_ensemble.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/core/smoothing.hpp"
#include "slface/states/state_classifier.hpp"
#include "slface/core/types.hpp"
#include "slface/core/video_reader.hpp"
#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

/// One face seen in one image.
struct FaceObservation {
    Box box;
    TrackSource source = TrackSource::detected;
    double score = 0.0;  ///< the detector's confidence when source is detected; 0 when tracked
    /// dlib's 68 points, the 8 base points, and in `extended` the 22 points of the
    /// LandmarkEnsemble (AnalyzerOptions::landmark_method).
    FaceLandmarks landmarks;
    std::array<PointSource, ext_point_count> point_source{};  ///< who supplied each extended point
    HeadPose pose;  ///< unfiltered
    /// The pose fitted without the left eye's (0) or the right eye's (1) points and its brow's
    /// (HeadPoseEstimator::estimate_visible), when the estimator can leave points out and the
    /// occlusion model ran: for a covered eye, and on every 4th frame (by index) whose pose is
    /// trusted, both (trusted_poses takes the video's offset between the fits from those).
    std::array<std::optional<HeadPose>, 2> pose_without_eye{};
    FacialFeatures features;  ///< equations 9-20 of `landmarks.extended`, before any baseline
    /// What was seen of each region (VisibilityModel); the features of covered regions are
    /// unmeasured. nullopt when no landmarks were fitted.
    std::optional<Visibility> visibility;
    double pose_confidence = 1.0;  ///< see TrackFrame::pose_confidence and pose_trusted
    /// False for a face only the profile detector found (source profile, a far turn): no 68
    /// points were fitted, so landmarks, point_source and features are unset and visibility is
    /// nullopt; pose.yaw is the profile box's (ProfileYaw; the fixed profile_yaw without that
    /// model) with the turn's sign, pitch and roll 0, pose_confidence 0.3.
    bool fitted = true;
};

/// The approximate |yaw| reported for a profile frame (FaceObservation::fitted false) when no
/// ProfileYaw model is loaded (AnalyzerOptions::profile_yaw_model "none", or no
/// profile_yaw.txt in the models folder), or when the frame's box lies outside the frame: the
/// profile cascade finds heads turned about 45 to 90 degrees.
constexpr double profile_yaw = 70.0;

/// Everything found in one video frame.
struct FrameResult {
    std::int64_t index = 0;   ///< 0-based frame number in decoding order
    double time_ms = 0.0;     ///< presentation time from the container
    std::optional<FaceObservation> face;  ///< the signer; nullopt when no face was found
    std::optional<HeadPose> smoothed;     ///< low-pass filtered pose; nullopt without a face
};

struct Progress {
    std::int64_t frames_done = 0;
    std::int64_t frames_total = 0;  ///< the container's estimate; 0 when unknown
    double time_ms = 0.0;
};

/// Called every AnalyzerOptions::progress_every frames and at the end; return false to cancel
/// (the run then throws Error(ErrorCode::cancelled)).
using ProgressCallback = std::function<bool(const Progress&)>;
/// Receives each frame once, in order, shortly after it was decoded (the smoothing looks
/// a few frames ahead).
using FrameCallback = std::function<void(const FrameResult&)>;

struct AnalyzerOptions {
    TrackerOptions tracker;
    std::string pose_method = "pnp";   ///< see make_head_pose_estimator
    std::string landmark_method = "ensemble";  ///< the 22 points: "lem", "dlib" or "ensemble"
    /// The facial-state models (a StateClassifier file, slface-states v1 or v2) analyze() applies; empty =
    /// default_models_dir() + "/states.txt" when that file exists; "none" = no states.
    std::string state_models;
    /// Frames of the states' median filter (odd; 0 or 1: none); nullopt = the state models' own
    /// (StateClassifier::median_window, 5 for the shipped models).
    std::optional<int> median_window;
    /// The approximate yaw of far turns (ProfileYaw, "# slface profile yaw v1"): empty =
    /// default_models_dir() + "/profile_yaw.txt" when that file exists; "none" = the fixed
    /// profile_yaw for every profile frame.
    std::string profile_yaw_model;
    std::string shape_predictor_path;  ///< empty = LandmarkDetector::default_model_path()
    std::string models_dir;            ///< empty = default_models_dir()
    SmoothingOptions smoothing;
    TrackAnalysisOptions analysis;     ///< the whole-video analysis of every Track (analyze_track)
    int progress_every = 10;           ///< frames between progress calls
    std::int64_t max_frames = 0;       ///< stop after this many frames (0 = the whole video)
    /// Threads per video in run() and analyze() (FrameStream's `threads`). The tracker, the 68
    /// points and the visibility model are sequential (each frame's box and the visibility's
    /// learning depend on the frames before) and run on the thread that calls push(), in the
    /// serial order. With 2 or more, threads - 1 workers meanwhile
    ///  - fit the 68 points of each new frame ahead on the box the tracker is expected to give
    ///    it (the box the last frame's points imply), while the caller's thread finishes the
    ///    last frame (its visibility, the tracker's update); the points are used only when the
    ///    tracker then gives exactly that box (most tracked frames; not where a detector ran or
    ///    something covers the face), and are fitted again otherwise; no fit is made ahead
    ///    for the frames where the tracker's regular check with the detector is due
    ///    (TrackerOptions::verify_interval);
    ///  - make the last frame's head pose, 22 points and features.
    /// The results are the same whatever the value (tests/pipeline.test.cpp), and the
    /// FrameCallback is still called on the thread that calls run() or push() / finish(), in
    /// frame order, one frame later than serially (FrameStream::latency). 0 = automatic: 2 when
    /// the machine has 2 cores or more (std::thread::hardware_concurrency), else 1; 1 = all on
    /// the caller's thread (serial). More than 2 does not help (one worker keeps up with the
    /// caller's thread). When every core already has a video of its own (a batch), 1 is the
    /// better choice: workers then only add the fits of the guesses that missed (3% of the
    /// fits on franck.mp4, none on cap13_edit2.mp4) and the hand-overs. A VideoReader decodes
    /// on a thread of its own besides.
    /// Negative: Error(invalid_argument).
    int threads = 0;
    /// analyze() keeps this many frames' records in memory (TrackFrames::spill_after); a longer
    /// video's go to a temporary file in spill_dir (empty: $TMPDIR, else /tmp), 1272 bytes a
    /// frame, so that memory does not grow with the length of the video. 0 = all in memory.
    /// The default, 16384, is about 11 minutes at 25 frames per second (20 MiB).
    std::size_t spill_after_frames = 16384;
    std::string spill_dir;
    /// Whether the VisibilityModel looks for what covers the face (a hand over the mouth, an
    /// eye, a brow). false: every region counts as visible in every frame (TrackFrame::visibility
    /// all 1, no Occlusion tier entries, the tracker never holds a covered face), so a state is
    /// classified from the 68 points wherever the face is found, covered or not. For video where
    /// nothing passes in front of the face, and for `slface bench` to time what the model costs.
    bool detect_occlusion = true;
};

class FrameStream;

/// Streams videos through the components in bounded memory.
///
/// Holds the models, which are immutable once loaded. Thread safety: run(), analyze(),
/// analyze_image(), finish_track(), the accessors, and FrameStreams on one analyzer (each
/// stream used by one thread at a time) are safe from several threads at once, with the same
/// results as one after the other: each stream (each run) has its own FaceTracker (detectors
/// included) and VisibilityModel, the LandmarkDetector, the pose estimator, the
/// LandmarkEnsemble and the StateClassifier are const and hold no scratch state, and each
/// analyze_image call borrows a FaceDetector of its own (built on first use, kept for the next
/// call). Construction, assignment and destruction must not overlap any other use.
class SLFACE_API VideoAnalyzer {
public:
    /// Loads the models. Throws Error(ErrorCode::model) when one is missing or malformed.
    explicit VideoAnalyzer(const AnalyzerOptions& options = {});
    ~VideoAnalyzer();
    VideoAnalyzer(VideoAnalyzer&&) noexcept;
    VideoAnalyzer& operator=(VideoAnalyzer&&) noexcept;

    /// Every face in a still image (8-bit grey or BGR), largest first. Throws
    /// Error(invalid_argument) for an image larger than max_image_pixels. An image of more
    /// than max_detection_pixels is searched for faces on a copy scaled down to that size
    /// (the boxes are mapped back; landmarks, pose and features come from the full image), so
    /// that any accepted image takes seconds: faces narrower than about 80 px times the
    /// scale-down (160 px in a 64-megapixel image) are then not found.
    /// The faces are found as find_still_faces finds them (slface/face/still_faces.hpp): when
    /// the image holds none, once more on a copy padded by a quarter on every side, so that a
    /// crop tighter than the face box still gives its face (an image without a face costs two
    /// searches).
    std::vector<FaceObservation> analyze_image(const cv::Mat& image);

    /// Decodes `path` and calls `on_frame` for every frame. Throws Error: io when the file is
    /// missing, decode when it is not a video (or its frames are larger than
    /// max_image_pixels), cancelled when `progress` returns false. The VideoInfo returned has
    /// frame_count = the frames decoded, and ended_early set when the video stopped well
    /// before its container's count (a truncated or damaged file: still a result).
    VideoInfo run(const std::string& path, const FrameCallback& on_frame,
                  const ProgressCallback& progress = {});

    /// run() collected into a Track (track_frame of every frame), then finish_track.
    Track analyze(const std::string& path, const ProgressCallback& progress = {});

    /// The Track of frames analysed elsewhere (collected from a FrameStream's callback with
    /// track_frame): Track::duration_ms (the last frame lasts 1000 / video.fps ms, or 40 ms when
    /// the rate is unknown), the facial states with the analyzer's state models (when it has
    /// any; estimate_states) and analyze_track with options().analysis. analyze() is run() and
    /// this, so a stream of the same frames gives the same Track.
    Track finish_track(VideoInfo video, TrackFrames frames) const;

    /// The state models analyze() applies; nullptr when there are none.
    const StateClassifier* state_models() const;

    const AnalyzerOptions& options() const;
    const HeadPoseEstimator& pose_estimator() const;
    const LandmarkDetector& landmark_detector() const;

private:
    friend class FrameStream;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The features a frame's states are classified from: TrackFrame::features, except that with
/// one eye covered (TrackFrame::visibility) and the other seen, the covered eye's openness is
/// the other eye's (both eyes open and close together; a covered eye is never guessed on its
/// own, and TrackFrame::features keeps it unmeasured). Never throws.
SLFACE_API std::optional<FacialFeatures> classified_features(const TrackFrame& frame);

/// The facial states of every frame of `track`, in place: TrackFrame::states =
/// classifier.classify(the frames' classified_features, median_window) (the track's frames are one
/// video's consecutive frames), Track::state_labels = classifier.labels().
SLFACE_API void estimate_states(Track& track, const StateClassifier& classifier, std::optional<int> median_window = std::nullopt);

/// The parts of the 22 points a frame's visibility lets be measured: none when the face is
/// covered, else each brow, eye and the mouth unless it is covered.
SLFACE_API MeasuredParts measured_parts(const Visibility& visibility);

/// The confidence of a pose estimated from the 68 points of a face seen as `visibility`
/// (TrackFrame::pose_confidence): 1 when everything is visible; a covered eye, mouth or face
/// brings it below pose_trusted, a covered brow lowers it a little.
SLFACE_API double pose_confidence(const Visibility& visibility);

/// The TrackFrame of one FrameResult (what analyze() keeps of each frame).
SLFACE_API TrackFrame track_frame(const FrameResult& frame);

/// Where a FrameStream's time has gone (FrameStream::timings): wall-clock seconds summed over
/// the frames pushed so far, by stage, and how often the stages that vary ran. The stages
/// add up to less than `total` by the conversions and copies between them.
struct StreamTimings {
    double total = 0;            ///< push() and finish(), everything included
    double tracker = 0;          ///< FaceTracker::next and update, the detectors included
    double full_detection = 0;   ///< of which the frontal detector on the whole frame
    double region_detection = 0; ///< of which the frontal detector around the face
    double profile_detection = 0;///< of which the profile cascade
    double landmarks = 0;        ///< the 68-point predictor
    double landmarks_ahead = 0;  ///< of `landmarks`, the fits made ahead on a worker (outside `total`)
    double visibility = 0;       ///< VisibilityModel::observe
    /// The head pose, the ensemble's 22 points and the features; with workers
    /// (AnalyzerOptions::threads) made on a worker, or by the caller's thread while it waits.
    double observation = 0;
    /// Of `total`, push() and finish() waiting for the workers (or making their queued work
    /// meanwhile).
    double waiting = 0;
    double output = 0;           ///< the pose smoothing and the FrameCallback
    std::int64_t frames = 0;     ///< frames pushed
    std::int64_t fits = 0;       ///< 68-point fits (and visibility calls): one per frame with a box, two on a refit
    std::int64_t full_detections = 0, region_detections = 0, profile_detections = 0;  ///< runs
    int workers = 0;             ///< the stream's worker threads (0: serial)
    /// With workers: 68-point fits made ahead on a worker, on the box the tracker was expected
    /// to give the next frame, and how many of them it did give (their points used, counted in
    /// `fits` and `landmarks`; the others are discarded).
    std::int64_t speculative_fits = 0, speculative_hits = 0;
};

/// One video's analysis, fed frame by frame: for frames that come from elsewhere (a camera,
/// another decoder). VideoAnalyzer::run is this fed by a VideoReader. Results come out through
/// the callback in order, latency() frames after their push (the smoothing looks ahead), on
/// the thread that calls push() or finish(), and the last ones at finish(). The analyzer must
/// outlive the stream. A stream is used by one thread at a time; several streams on one
/// analyzer may run at once (see VideoAnalyzer).
class SLFACE_API FrameStream {
public:
    /// A serial stream (threads 1).
    FrameStream(VideoAnalyzer& analyzer, FrameCallback on_frame);
    /// With `threads` as AnalyzerOptions::threads describes (0: automatic, 1: serial, 2: one
    /// worker); negative: Error(invalid_argument). The results are the same; only latency()
    /// differs.
    FrameStream(VideoAnalyzer& analyzer, FrameCallback on_frame, int threads);
    ~FrameStream();
    FrameStream(const FrameStream&) = delete;
    FrameStream& operator=(const FrameStream&) = delete;

    /// Analyses the next frame (8-bit BGR, BGRA or grey) shown at `time_ms`. `gray`, when
    /// given, is the same frame in grey (saves a conversion). Throws Error(invalid_argument)
    /// for a frame larger than max_image_pixels. The frame's pixels may be reused once push()
    /// returns: with workers the stream keeps a copy (of `frame` unless BGRA, which it
    /// converts, and of `gray` when given) until the next push. With workers the last frame
    /// is finished in the next push() or finish(): an error of that work is thrown there, and
    /// neither that frame nor the one being pushed is handed out (without workers, only the
    /// frame whose push throws).
    void push(const cv::Mat& frame, double time_ms, const cv::Mat& gray = cv::Mat());
    /// How many frames later a frame is handed out: within a segment (see finish), the push
    /// of its frame k hands out its frame k - latency(), exactly. The smoothing's look-ahead,
    /// half its kernel (5 frames by default), and one more with workers (the last frame pushed
    /// is finished in the next push, while a worker fits the points of the new one).
    int latency() const;
    /// Hands out the frames still waiting for look-ahead. Further pushes start a new segment
    /// of the same video (the smoothing does not reach across).
    void finish();
    /// Frames pushed so far.
    std::int64_t frames() const;
    /// The time taken so far, by stage (what `slface bench` prints); the timing itself is a
    /// few clock reads per frame.
    StreamTimings timings() const;

private:
    friend class VideoAnalyzer;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace v1
}  // namespace slface
