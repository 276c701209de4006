// Events over time: head movements (nod, shake, tilt, turn) from the smoothed angle tracks,
// and blinks from a per-frame eye state or eye openness. Plain functions over plain vectors
// (or a Track); they know nothing of the classifiers that produced the values.
//
// Time conventions are those of segment_angle (src/pipeline/segments.cpp): a frame covers
// [its time, the next frame's time); the last frame covers one frame period; a frame without a
// value (no face, a non-finite angle, an unknown eye state) is a gap, and no event spans a gap.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "slface/pipeline/segments.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

struct Track;  // slface/pipeline/track.hpp

// ------------------------------------------------------------------ head movements

enum class HeadEventKind {
    nod,    ///< pitch oscillation
    shake,  ///< yaw oscillation
    tilt,   ///< roll held away from the baseline
    turn,   ///< yaw held away from the baseline
};

/// "nod", "shake", "tilt", "turn".
SLFACE_API std::string to_string(HeadEventKind kind);

/// One head movement, [start_ms, end_ms).
struct HeadEvent {
    HeadEventKind kind = HeadEventKind::nod;
    double start_ms = 0.0;
    double end_ms = 0.0;
    /// tilt / turn: +1 when the angle is above its baseline (yaw: toward the image's right;
    /// roll: the top of the head toward the image's left, see head_pose.hpp), -1 below.
    /// nod / shake: the direction of the first swing (pitch: -1 down first; yaw: -1 toward
    /// the image's left first).
    int direction = 0;
    /// tilt / turn: the largest |angle - baseline| in the event, in degrees.
    /// nod / shake: the mean amplitude (peak to trough) of its swings, in degrees.
    double amplitude_deg = 0.0;
    int swings = 0;  ///< nod / shake: the number of alternating swings; 0 for tilt / turn
};

struct HeadEventOptions {
    // Oscillations (nod on pitch, shake on yaw). A swing is a movement between two turning
    // points of the angle that differ by at least swing_deg; turning points are found with a
    // hysteresis of swing_deg (a "zig-zag"), so noise smaller than that never makes one.
    double nod_swing_deg = 5.0;     ///< A for pitch, from peak to trough (a nod of +-2.5 degrees)
    double shake_swing_deg = 5.0;   ///< A for yaw, from peak to trough
    int min_swings = 2;             ///< alternating swings in a row for an oscillation
    double max_swing_ms = 600.0;    ///< a swing (half a cycle) lasts at most this
    double max_dwell_ms = 300.0;    ///< the head stays near a turning point at most this long
                                    ///< between two swings of one oscillation
    /// A turning point is "reached" within this fraction of the swing threshold of its
    /// extreme value: the event starts when the angle leaves its first turning point and ends
    /// when it arrives at its last one.
    double settle_fraction = 0.25;

    // Held positions (tilt on roll, turn on yaw), relative to the signer's baseline: a
    // Schmitt trigger that enters at threshold + hysteresis and leaves below threshold -
    // hysteresis, as segment_angle does.
    double tilt_deg = 8.0;          ///< T for roll
    double turn_deg = 10.0;         ///< T for yaw
    double hysteresis_deg = 2.0;
    double min_hold_ms = 400.0;     ///< D: shorter excursions are not events

    /// The signer's neutral pose. Default: the median of each smoothed angle over the frames
    /// with a face (head_baseline), since a webcam is seldom exactly frontal.
    std::optional<HeadPose> baseline;

    /// true: one tier, ordered and non-overlapping (see head_movement_events for the
    /// priority). false: every candidate of every kind, ordered by start, possibly overlapping
    /// (for one tier per kind).
    bool resolve_overlaps = true;
};

/// The median of each smoothed angle over the frames of `track` that have one (each angle on
/// its own frames with a finite value); std::nullopt when no frame has a smoothed pose.
SLFACE_API std::optional<HeadPose> head_baseline(const Track& track);

/// Head movement events from the smoothed angles of `track`.
///
/// Candidates: nods and shakes are runs of at least min_swings alternating swings of pitch /
/// yaw, each at least *_swing_deg from turning point to turning point, each at most
/// max_swing_ms long, with at most max_dwell_ms spent near each turning point in between.
/// Tilts and turns are runs of roll / yaw beyond baseline +- (threshold + hysteresis) until it
/// comes back within threshold - hysteresis, at least min_hold_ms long. A frame without a
/// smoothed pose (or with a non-finite angle) ends every candidate.
///
/// Overlaps (resolve_overlaps): oscillations come first, then held positions, and within each
/// class the stronger candidate first (amplitude divided by its kind's threshold; ties: the
/// earlier). An oscillation that overlaps one already placed is dropped; a held position is cut
/// around the events already placed and its pieces kept when they are at least min_hold_ms
/// long. So a shake that swings past the turn threshold is a shake, not a turn, and the turn
/// that a quick nod interrupts becomes two turns.
///
/// Requires: thresholds, durations and settle_fraction finite and >= 0, min_swings >= 1
/// (otherwise Error(invalid_argument)).
/// Ensures: events ordered by start, end_ms > start_ms, inside the frames' time span; with
/// resolve_overlaps, non-overlapping. An empty track, or one without faces, gives none.
SLFACE_API std::vector<HeadEvent> head_movement_events(const Track& track,
                                                       const HeadEventOptions& options = {});

/// The same from plain vectors: frame times (ascending) and the smoothed pose of each frame
/// (nullopt without a face). `frame_ms` is how long the last frame lasts (<= 0: the median
/// spacing of the frames). Requires times_ms.size() == poses.size() (otherwise
/// Error(invalid_argument)).
SLFACE_API std::vector<HeadEvent> head_movement_events(const std::vector<double>& times_ms,
                                                       const std::vector<std::optional<HeadPose>>& poses,
                                                       double frame_ms,
                                                       const HeadEventOptions& options = {});

/// Events as ELAN-ready segments, value to_string(kind) ("nod", "shake", "tilt", "turn"), or
/// with `with_direction` "tilt left" / "tilt right", "turn left" / "turn right" (the
/// default_labels sides, as seen in the image); nods and shakes keep their plain name.
SLFACE_API std::vector<Segment> head_event_segments(const std::vector<HeadEvent>& events,
                                                    bool with_direction = false);

// ------------------------------------------------------------------ blinks

struct BlinkOptions {
    double min_blink_ms = 50.0;   ///< closures shorter than this are noise: no segment
    double max_blink_ms = 500.0;  ///< closures longer than this are eyes closed, not a blink
    std::string blink_label = "blink";
    std::string closed_label = "closed";  ///< the value for longer closures; empty = no segment
    /// How long the last frame lasts; <= 0: the median spacing of the frames.
    double frame_ms = 0.0;
};

/// Blinks from a per-frame eye state: `states[i]` is frame i's state index (-1 or any negative
/// value = unknown), `closed_state` the index that means closed.
///
/// A closure is a run of frames in `closed_state`, from the start of its first frame to the end
/// of its last. Only closures observed whole count: preceded and followed by a known state
/// other than closed (an unknown frame, or the start or end of the series, next to a closure
/// leaves its length unknown, so it yields nothing). A closure of duration d gives
///   nothing              when d < min_blink_ms,
///   blink_label          when min_blink_ms <= d <= max_blink_ms,
///   closed_label         when d > max_blink_ms (unless closed_label is empty).
///
/// Requires: times_ms.size() == states.size(), times ascending, min_blink_ms <= max_blink_ms,
/// both >= 0 (otherwise Error(invalid_argument)).
/// Ensures: segments ordered and non-overlapping, within the frames' span.
SLFACE_API std::vector<Segment> blink_events(const std::vector<double>& times_ms,
                                             const std::vector<int>& states, int closed_state,
                                             const BlinkOptions& options = {});

/// How an openness series is turned into closed / open frames.
struct OpennessOptions {
    /// Closed when openness < close_fraction * the median openness of the known frames (the
    /// signer's usual opening), open again when > open_fraction * that median (hysteresis).
    double close_fraction = 0.5;
    double open_fraction = 0.65;
    /// Absolute thresholds instead, when set (close_below <= open_above).
    std::optional<double> close_below;
    std::optional<double> open_above;
};

/// The eye state of each frame from an openness series (any unit that grows with the opening,
/// e.g. eyelid distance over eye width): 1 closed, 0 open, -1 unknown (nullopt or non-finite
/// openness). A frame keeps the previous frame's state while the openness is between the two
/// thresholds; the first frame after an unknown one is closed below the closing threshold.
/// All frames unknown, or a median <= 0 with relative thresholds: all -1.
/// Requires: fractions finite, 0 < close_fraction <= open_fraction (otherwise
/// Error(invalid_argument)).
SLFACE_API std::vector<int> eye_states_from_openness(const std::vector<std::optional<double>>& openness,
                                                     const OpennessOptions& options = {});

/// blink_events over eye_states_from_openness (closed state 1).
SLFACE_API std::vector<Segment> blink_events_from_openness(const std::vector<double>& times_ms,
                                                           const std::vector<std::optional<double>>& openness,
                                                           const OpennessOptions& openness_options = {},
                                                           const BlinkOptions& options = {});

/// The blinks of `track`: from the eye states when the track has them (the closed state is
/// index 0 in both label sets), otherwise from the eye openness of the features
/// (blink_events_from_openness, the mean of both eyes). Values "blink" and, for closures longer
/// than options.max_blink_ms, "closed".
SLFACE_API std::vector<Segment> track_blinks(const Track& track, const BlinkOptions& options = {});

}  // namespace v1
}  // namespace slface
