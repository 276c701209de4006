// Per-frame CSV export of a Track: one row per video frame, for spreadsheets, R or pandas.
#pragma once

#include <string>

#include "slface/core/export.hpp"
#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

/// Writes `track` to `path` as CSV (UTF-8, "\n" line ends, "." as decimal point whatever the
/// locale), atomically (a temporary file in the same folder, then a rename). The header is
///     frame,time_ms,face,yaw,pitch,roll,eyebrow,eye,mouth_v,mouth_h,head_movement,blink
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
///    empty where none. So the CSV and the EAF of one Track always agree.
/// Throws Error(exists) when the file exists and !overwrite, Error(io) when it cannot write.
SLFACE_API void write_frames_csv(const Track& track, const std::string& path, bool overwrite = false);

}  // namespace v1
}  // namespace slface
