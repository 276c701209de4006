// What a Track becomes in ELAN: the tiers of the complete export (head pose, head movements,
// facial states, blinks, occlusions) with their controlled vocabularies. eaf.hpp is the file format; this
// header is the mapping from a Track's results to tiers (it computes nothing).
#pragma once

#include <array>
#include <string>

#include "slface/io/eaf.hpp"
#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

/// The tier names of the facial states, per FacialElement (paper Table 4).
struct StateTierNames {
    std::array<std::string, facial_element_count> names{"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal"};
};

/// The controlled vocabulary of one element's states in `labels` (Table 4 values, each with a
/// description of what it looks like). Its id is e.g. "EyebrowsProgressive".
SLFACE_API ControlledVocabulary state_vocabulary(FacialElement element, LabelSet labels);

/// Appends to `doc` one tier per element that `track` has states for (Track::state_segments),
/// named by `names`, each with its vocabulary (added once).
SLFACE_API void add_state_tiers(EafDocument& doc, const Track& track, const StateTierNames& names = {});

/// Which tiers the complete export writes. What is in them is the Track's (Track::directions,
/// head_events, state_segments, blinks, made with Track::analysis): choose the analysis
/// options in AnalyzerOptions::analysis (or analyze_track), not here.
struct TrackDocumentOptions {
    bool head_pose = true;           ///< HeadYaw, HeadPitch, HeadRoll
    bool head_movements = true;      ///< the HeadMovement tier (nod, shake, tilt, turn)
    bool event_directions = true;    ///< "tilt left", "turn right" rather than plain "tilt", "turn"
    bool states = true;              ///< one tier per element that has states
    StateTierNames state_tiers;
    bool blinks = true;              ///< the Blink tier
    bool occlusion = true;           ///< the Occlusion tier (what covers the face: Track::occlusions)
};

/// The controlled vocabulary of the HeadMovement tier ("HeadMovementEvent").
SLFACE_API ControlledVocabulary head_movement_vocabulary(bool with_directions);

/// The controlled vocabulary of the Occlusion tier (id "occlusion"): every value of
/// occlusion_vocabulary(), in its order, each with an English description of what is covered
/// (sides as seen in the image).
SLFACE_API ControlledVocabulary occlusion_tier_vocabulary();

/// The continuous values of `track` for ELAN's time-series viewer: head_pose_time_series (the
/// smoothed yaw, pitch, roll) and, per frame, the raw geometric features that show the states
/// best: the eye openness of each eye (o^E), the brow height over each eye (o^B5), the mouth
/// width over the face scale (o^Mw before the baseline) and the upper and lower lip heights
/// over the mouth width (o^M1, o^M2), and the inner-lip gap over the mouth width; then
/// pose_confidence (TrackFrame::pose_confidence, range 0..1) and, per FaceRegion in its order,
/// vis_mouth, vis_left_eye, vis_right_eye, vis_left_brow, vis_right_brow, vis_face (the
/// probability that the region is visible, range 0..1). Frames without a face have no value;
/// pose_confidence has none without a pose, the vis_ columns none without
/// TrackFrame::visibility.
SLFACE_API TimeSeries track_time_series(const Track& track);

/// The complete document of `track`: the head-pose tiers (head_pose_document), then
/// HeadMovement (head_event_segments of Track::head_events), the four state tiers, Blink
/// (Track::blinks) and Occlusion (Track::occlusions, occlusion_tier_vocabulary), as `options`
/// asks; the header PROPERTYs slface:frames-decoded,
/// slface:frames-in-container and slface:ended-early from Track::video.
SLFACE_API EafDocument track_document(const Track& track, const TrackDocumentOptions& options = {});

}  // namespace v1
}  // namespace slface
