// The Track: everything the pipeline found in one video, per frame and over the whole video,
// with the options that made it. The pipeline (VideoAnalyzer::analyze, VideoAnalyzer::finish_track)
// computes it once; every exporter (EAF, CSV, time series, timeline, overlay, the C ABI) maps
// it and computes nothing, so no two outputs of one run can disagree.
//
// Thread safety: a Track is a plain value; a const Track may be read from several threads.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "slface/core/types.hpp"
#include "slface/core/video_reader.hpp"
#include "slface/ensemble/landmark_ensemble.hpp"
#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/face/visibility.hpp"
#include "slface/features/features.hpp"
#include "slface/pipeline/events.hpp"
#include "slface/pipeline/segments.hpp"
#include "slface/states/states.hpp"

namespace slface {
inline namespace v1 {

/// A pose whose TrackFrame::pose_confidence is below this is flagged: it was estimated from
/// points placed under a hand, or approximated where no 68 points could be fitted (a far
/// turn). Flagged poses are kept out of the smoothing of their neighbours and out of the
/// HeadMovement events (both treat them as gaps); they are still reported.
constexpr double pose_trusted = 0.5;

/// One frame of a Track. Everything is nullopt (states unknown) in a frame without a face.
struct TrackFrame {
    std::int64_t index = 0;   ///< 0-based frame number in decoding (or push) order
    double time_ms = 0.0;     ///< presentation time
    std::optional<Box> box;   ///< the signer's face box
    /// How the tracker found the box (none without a face; held when it was kept through an
    /// occlusion; profile when only the profile detector saw the face).
    TrackSource face_source = TrackSource::none;
    std::optional<std::array<Point2, shape_point_count>> shape;   ///< dlib's 68 points
    std::optional<std::array<Point2, ext_point_count>> extended;  ///< the 22 points (AnalyzerOptions::landmark_method)
    std::array<PointSource, ext_point_count> point_source{};      ///< who placed each of the 22
    std::optional<HeadPose> pose;      ///< unfiltered
    std::optional<HeadPose> smoothed;  ///< low-pass filtered (the unfiltered pose when smoothing is off)
    std::optional<FacialFeatures> features;  ///< equations 9-20 of the 22 points, before any baseline
    /// Per FaceRegion, what was seen (VisibilityModel); nullopt without a face or without
    /// fitted landmarks. The features of a covered region are unmeasured, so its states are
    /// unknown (with one eye covered the eye state comes from the other eye).
    std::optional<Visibility> visibility;
    /// How far `pose` can be trusted, in [0, 1]; see pose_trusted. The pipeline sets it for
    /// every frame (0 without a pose); a TrackFrame made by hand is trusted (1) by default.
    double pose_confidence = 1.0;
    /// Per FacialElement, final (baseline, classifier, median filter); unknown without a face,
    /// where the element was not measured, or without a model for it.
    std::array<StatePrediction, facial_element_count> states{};
};

/// The options of the whole-video analysis (analyze_track). AnalyzerOptions::analysis holds
/// the ones a VideoAnalyzer applies.
struct TrackAnalysisOptions {
    /// The direction segments of each angle (indexed by Angle: yaw, pitch, roll) over the
    /// smoothed pose, with default_labels.
    std::array<QuantiseOptions, 3> directions{{{10.0, 2.0, 200.0}, {10.0, 2.0, 200.0}, {8.0, 2.0, 200.0}}};
    HeadEventOptions head_events;  ///< nod, shake, tilt, turn
    BlinkOptions blinks;           ///< blinks and longer closures
};

/// A whole video's results.
struct SLFACE_API Track {
    /// The video's properties. video.frame_count is the frames decoded; video.container_frames
    /// the container's count and video.ended_early whether decoding stopped well before it
    /// (a truncated or damaged file).
    VideoInfo video;
    std::vector<TrackFrame> frames;
    double duration_ms = 0.0;  ///< end of the last frame
    /// The label set of TrackFrame::states, per FacialElement; nullopt where no state was
    /// estimated (no model for that element).
    std::array<std::optional<LabelSet>, facial_element_count> state_labels{};

    // ---- the whole-video analysis (analyze_track), empty until it ran
    TrackAnalysisOptions analysis;  ///< the options that made what follows
    /// By Angle (yaw, pitch, roll): segment_angle of the smoothed angle with
    /// analysis.directions and default_labels.
    std::array<std::vector<Segment>, 3> directions{};
    /// The signer's neutral pose the held positions are measured from (analysis.head_events
    /// .baseline, else head_baseline); nullopt without a smoothed pose.
    std::optional<HeadPose> head_baseline;
    std::vector<HeadEvent> head_events;  ///< head_movement_events with analysis.head_events
    std::vector<Segment> blinks;         ///< track_blinks with analysis.blinks
    /// Per FacialElement, the runs of TrackFrame::states (state_runs); empty without states.
    std::array<std::vector<Segment>, facial_element_count> state_segments{};
    /// The Occlusion tier: runs of consecutive frames with the same non-empty occlusion_label
    /// (values from occlusion_vocabulary), as state_runs makes them.
    std::vector<Segment> occlusions;

    std::size_t faces_found() const;
};

/// The states of `element` over `track` as segments: each run of consecutive frames with the
/// same known state is one segment [its first frame's time, the next frame's time) (the last
/// frame ends at Track::duration_ms); unknown frames are gaps. Values are state_name of
/// Track::state_labels. Empty when the track has no states for the element.
SLFACE_API std::vector<Segment> state_runs(const Track& track, FacialElement element);

/// The smoothed poses the whole-video analysis reads (the direction segments, the head
/// baseline, the HeadMovement events), one per frame: TrackFrame::smoothed where the pose is
/// trusted (pose_confidence >= pose_trusted); a flagged run of frames between two trusted ones
/// at most `bridge_ms` apart is replaced by the linear interpolation of those two (a hand
/// passing in front does not cut a nod in two); nullopt otherwise (no face, or a longer gap).
SLFACE_API std::vector<std::optional<HeadPose>> trusted_poses(const Track& track, double bridge_ms = 2000.0);

/// The runs of the frames' occlusion_label (frames without visibility: ""), as state_runs
/// makes runs; "" runs are gaps.
SLFACE_API std::vector<Segment> occlusion_runs(const Track& track);

/// Fills the whole-video analysis of `track` from its frames (which must be complete, states
/// included): Track::analysis = `options`, then directions, head_baseline, head_events, blinks,
/// state_segments and occlusions. Directions, baseline and events read trusted_poses. Idempotent. Throws Error(invalid_argument) for options the underlying
/// functions refuse (segment_angle, head_movement_events, blink_events).
SLFACE_API void analyze_track(Track& track, const TrackAnalysisOptions& options = {});

}  // namespace v1
}  // namespace slface
