// Per-frame CSV export of a Track: one row per video frame, for spreadsheets, R or pandas.
#pragma once

#include <string>

#include "slface/core/export.hpp"
#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

/// Writes `track` to `path` as CSV (UTF-8, "\n" line ends, "." as decimal point whatever the
/// locale), atomically (a temporary file in the same folder, then a rename). The header is
///     frame,time_ms,face,yaw,pitch,roll,eyebrow,eye,mouth_v,mouth_h,head_movement,blink,
///     face_source,pose_confidence,vis_mouth,vis_left_eye,vis_right_eye,vis_left_brow,
///     vis_right_brow,vis_face,occlusion
/// then one row per frame of `track`, in order:
///  - frame: the 0-based frame index; time_ms: the frame's time, at most 3 decimals;
///  - face: the index of the signer's face among the faces found in that frame (0, as in
///    `slface pose`), empty when no face was found;
///  - yaw, pitch, roll: the smoothed angles in degrees (see HeadPose), 2 decimals, empty
///    without a face;
///  - eyebrow, eye, mouth_v, mouth_h: the facial states (state_name of Track::state_labels,
///    paper Table 4), empty where unknown or not estimated;
///  - head_movement: the Track::head_events event covering the frame's time, as the EAF's
///    HeadMovement tier names it with directions ("nod", "shake", "tilt left", "turn right",
///    ...), empty where none; blink: the Track::blinks segment covering it ("blink", "closed"),
///    empty where none;
///  - face_source: how the tracker found the face (TrackFrame::face_source: "detected",
///    "tracked", "held" through an occlusion, "profile" seen by the profile detector only),
///    empty without a face;
///  - pose_confidence: TrackFrame::pose_confidence, 3 decimals (below pose_trusted, 0.5, the
///    pose is flagged), empty without a pose;
///  - vis_mouth .. vis_face: per FaceRegion (region_name after "vis_"), the probability that
///    the region is visible (TrackFrame::visibility, 3 decimals; covered below 0.5), empty
///    where the frame has no visibility (no face or no fitted landmarks); a covered element's
///    state is unknown (empty) in the state columns;
///  - occlusion: the Track::occlusions segment covering the frame's time (the EAF's Occlusion
///    tier: "mouth", "left eye", "eyes + brows", "face", ...), empty where nothing is covered.
/// So the CSV and the EAF of one Track always agree.
/// Throws Error(exists) when the file exists and !overwrite, Error(io) when it cannot write.
SLFACE_API void write_frames_csv(const Track& track, const std::string& path, bool overwrite = false);

}  // namespace v1
}  // namespace slface
