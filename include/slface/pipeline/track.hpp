// The Track: everything the pipeline found in one video, per frame and over the whole video,
// with the options that made it. The pipeline (VideoAnalyzer::analyze, VideoAnalyzer::finish_track)
// computes it once; every exporter (EAF, CSV, time series, timeline, overlay, the C ABI) maps
// it and computes nothing, so no two outputs of one run can disagree.
//
// Thread safety: a Track is a plain value; a const Track may be read from several threads.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <initializer_list>
#include <iterator>
#include <string>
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
    /// Unfiltered, fitted without the left eye's (0) or the right eye's (1) points: see
    /// FaceObservation::pose_without_eye.
    std::array<std::optional<HeadPose>, 2> pose_without_eye{};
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

/// The frames of a Track: a vector of TrackFrame (contiguous, indexable, references stable
/// until the next push_back or reserve, as std::vector's), which can move its records into a
/// temporary file when the video is long, so that a 10-hour video does not hold a gigabyte of
/// frame records in memory.
///
/// After spill_after(n, dir), the container keeps up to n frames in memory; when it holds more
/// (push_back, or reserve of more), it moves them into a file it makes in `dir` (empty: $TMPDIR,
/// else /tmp), unlinks at once (nothing is left behind, even after SIGKILL) and maps shared.
/// The records are then kept by the kernel's page cache, written back to the disk when memory
/// is short, not by the process: every 8192 frames touched (operator[], at, front, back,
/// iteration, push_back) the container gives back its resident pages (madvise DONTNEED), and
/// the next touch reads them back from the page cache. References and pointers stay valid
/// through that (the mapping does not move); only growth moves it, as a vector's reallocation.
/// Room on the disk is allocated before use (posix_fallocate), so a full disk is an
/// Error(io) at push_back or reserve, never a SIGBUS. 1272 bytes per frame: about 1.1 GB for
/// 10 hours at 25 frames per second.
///
/// Without spill_after (the default) it is an in-memory vector. Copies are deep (a copy of a
/// spilled container spills into a file of its own, so copying one can throw Error(io)). Linux only; elsewhere spill_after has no
/// effect. Thread safety: as std::vector (const members from several threads at once).
class SLFACE_API TrackFrames {
public:
    template <class T>
    class basic_iterator {
    public:
        using iterator_category = std::random_access_iterator_tag;
        using value_type = TrackFrame;
        using difference_type = std::ptrdiff_t;
        using pointer = T*;
        using reference = T&;
        basic_iterator() = default;
        basic_iterator(const TrackFrames* owner, T* p) : owner_(owner), p_(p) {}
        operator basic_iterator<const TrackFrame>() const { return {owner_, p_}; }
        T& operator*() const { owner_->touch(); return *p_; }
        T* operator->() const { owner_->touch(); return p_; }
        T& operator[](difference_type n) const { owner_->touch(); return p_[n]; }
        basic_iterator& operator++() { ++p_; return *this; }
        basic_iterator operator++(int) { auto t = *this; ++p_; return t; }
        basic_iterator& operator--() { --p_; return *this; }
        basic_iterator operator--(int) { auto t = *this; --p_; return t; }
        basic_iterator& operator+=(difference_type n) { p_ += n; return *this; }
        basic_iterator& operator-=(difference_type n) { p_ -= n; return *this; }
        friend basic_iterator operator+(basic_iterator a, difference_type n) { return a += n; }
        friend basic_iterator operator+(difference_type n, basic_iterator a) { return a += n; }
        friend basic_iterator operator-(basic_iterator a, difference_type n) { return a -= n; }
        friend difference_type operator-(const basic_iterator& a, const basic_iterator& b) { return a.p_ - b.p_; }
        friend bool operator==(const basic_iterator& a, const basic_iterator& b) { return a.p_ == b.p_; }
        friend bool operator!=(const basic_iterator& a, const basic_iterator& b) { return a.p_ != b.p_; }
        friend bool operator<(const basic_iterator& a, const basic_iterator& b) { return a.p_ < b.p_; }
        friend bool operator>(const basic_iterator& a, const basic_iterator& b) { return a.p_ > b.p_; }
        friend bool operator<=(const basic_iterator& a, const basic_iterator& b) { return a.p_ <= b.p_; }
        friend bool operator>=(const basic_iterator& a, const basic_iterator& b) { return a.p_ >= b.p_; }

    private:
        const TrackFrames* owner_ = nullptr;
        T* p_ = nullptr;
    };
    using value_type = TrackFrame;
    using size_type = std::size_t;
    using reference = TrackFrame&;
    using const_reference = const TrackFrame&;
    using iterator = basic_iterator<TrackFrame>;
    using const_iterator = basic_iterator<const TrackFrame>;

    TrackFrames() = default;
    TrackFrames(std::vector<TrackFrame> frames);  // NOLINT: implicit, a vector is a Track's frames
    TrackFrames(std::initializer_list<TrackFrame> frames) : TrackFrames(std::vector<TrackFrame>(frames)) {}
    TrackFrames(const TrackFrames& other);
    TrackFrames(TrackFrames&& other) noexcept;
    TrackFrames& operator=(const TrackFrames& other);
    TrackFrames& operator=(TrackFrames&& other) noexcept;
    ~TrackFrames();

    /// Keep at most `frames` frames in memory (0: no limit, the default), the rest as
    /// described above, in `dir`. Takes effect at the next push_back or reserve. Throws
    /// Error(io) when the file cannot be made (naming `dir`).
    void spill_after(std::size_t frames, std::string dir = {});
    /// Whether the frames are in a file now.
    bool spilled() const { return map_ != nullptr; }
    /// The folder a spill file goes to (resolved: $TMPDIR, else /tmp when none was given).
    std::string spill_dir() const;

    std::size_t size() const { return spilled() ? size_ : vec_.size(); }
    bool empty() const { return size() == 0; }
    std::size_t capacity() const { return spilled() ? capacity_ : vec_.capacity(); }
    /// Room for `n` frames; past the spill limit the frames move to their file now (and its
    /// room on the disk is allocated), so a folder that cannot take them fails early.
    void reserve(std::size_t n);
    void push_back(const TrackFrame& frame);
    void clear();
    /// An in-memory copy of all frames (for a short track; a long one's gigabytes come back).
    std::vector<TrackFrame> to_vector() const;

    TrackFrame* data() { return spilled() ? map_ : vec_.data(); }
    const TrackFrame* data() const { return spilled() ? map_ : vec_.data(); }
    TrackFrame& operator[](std::size_t i) { touch(); return data()[i]; }
    const TrackFrame& operator[](std::size_t i) const { touch(); return data()[i]; }
    /// Error(invalid_argument) past the end.
    TrackFrame& at(std::size_t i);
    const TrackFrame& at(std::size_t i) const;
    TrackFrame& front() { return (*this)[0]; }
    const TrackFrame& front() const { return (*this)[0]; }
    TrackFrame& back() { return (*this)[size() - 1]; }
    const TrackFrame& back() const { return (*this)[size() - 1]; }
    iterator begin() { return {this, data()}; }
    iterator end() { return {this, data() + size()}; }
    const_iterator begin() const { return {this, data()}; }
    const_iterator end() const { return {this, data() + size()}; }
    const_iterator cbegin() const { return begin(); }
    const_iterator cend() const { return end(); }

private:
    void touch() const {
        if (map_ && ((touches_.fetch_add(1, std::memory_order_relaxed) + 1) & (release_every - 1)) == 0) release();
    }
    void release() const;
    void spill(std::size_t capacity);
    void grow_file(std::size_t capacity);
    void unmap() noexcept;
    static constexpr std::uint32_t release_every = 8192;  // a power of 2

    std::vector<TrackFrame> vec_;
    std::size_t limit_ = 0;  // 0: never spill
    std::string dir_;
    int fd_ = -1;
    TrackFrame* map_ = nullptr;
    std::size_t size_ = 0, capacity_ = 0;  // when spilled
    mutable std::atomic<std::uint32_t> touches_{0};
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
    /// In memory, or in a temporary file past VideoAnalyzer's AnalyzerOptions::spill_after_frames.
    TrackFrames frames;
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
/// In such a run, a frame where one eye alone is covered (the mouth and the face seen) keeps a
/// measured yaw and roll: its TrackFrame::pose_without_eye for that eye plus the median of
/// (pose - pose_without_eye) over the track's trusted frames with both eyes seen that have one
/// (at least 25; fewer: the line), unfiltered as a flagged frame's own pose is; its pitch stays
/// the line's.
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
