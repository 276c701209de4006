// Per-frame CSV export of a Track: one row per video frame, for spreadsheets, R or pandas.
#pragma once

#include <array>
#include <iosfwd>
#include <optional>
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

/// The layouts of the per-frame CSV.
enum class CsvFormat {
    slface,    ///< the header above, "," between cells (the default)
    openface,  ///< OpenFace 2.2's, for scripts written against OpenFace (below)
};

/// "slface" or "openface".
SLFACE_API const char* csv_format_name(CsvFormat format);
/// The inverse of csv_format_name; nullopt for anything else.
SLFACE_API std::optional<CsvFormat> parse_csv_format(const std::string& name);

/// As above, in `format`. CsvFormat::openface is the CSV OpenFace 2.2's FeatureExtraction
/// writes with `-pose -2Dfp` (RecorderCSV: ", " between cells and in the header, fixed decimals
/// as it writes them), exactly that header, then slface's own columns:
///     frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx,
///     pose_Ry, pose_Rz, x_0, ..., x_67, y_0, ..., y_67, yaw, pitch, roll, eyebrow, eye,
///     mouth_v, mouth_h, head_movement, blink, face_source, pose_confidence, vis_mouth,
///     vis_left_eye, vis_right_eye, vis_left_brow, vis_right_brow, vis_face, occlusion
///  - frame: 1-based, as OpenFace counts; face_id 0 (the signer); timestamp: seconds, 3 decimals;
///  - confidence: TrackFrame::pose_confidence (2 decimals), 0 without a pose; success: 1 when
///    the frame has dlib's 68 points, else 0 (its x_i, y_i are then 0, and pose_R* are 0 where
///    there is no pose: OpenFace too writes numbers, not blanks, for a frame it did not track,
///    so that every reader parses them; read the rows with success 1);
///  - pose_Tx, pose_Ty, pose_Tz: always 0 (libslface does not estimate where the head is);
///  - pose_Rx, pose_Ry, pose_Rz: openface_rotation of the smoothed pose, radians, 3 decimals;
///  - x_i, y_i: dlib's 68 points (TrackFrame::shape) in pixels, 1 decimal;
///  - yaw ... occlusion: the cells of the slface format (same precision, "" where it has none).
/// OpenFace's gaze, eye landmarks, 3D landmarks (X_, Y_, Z_), shape parameters (p_) and action
/// units (AUxx_r, AUxx_c) are not written: libslface has none of them.
SLFACE_API void write_frames_csv(const Track& track, const std::string& path, CsvFormat format, bool overwrite = false);
/// The same bytes to `out` (e.g. std::cout); throws Error(io) when the stream fails.
SLFACE_API void write_frames_csv(const Track& track, std::ostream& out, CsvFormat format = CsvFormat::slface);

/// OpenFace's pose_Rx, pose_Ry, pose_Rz (radians) of a slface HeadPose (degrees). OpenFace's
/// rotation is R = Rx * Ry * Rz of the head in OpenCV's camera frame (x right, y down, z away
/// from the camera; RotationHelpers.h), the model facing the camera at R = I. Rx and Ry give
/// exactly the face's forward direction of `pose` (so Rx < 0 when the face looks up, Ry < 0 when
/// the nose turns toward the image's right); Rz = -roll (OpenFace's z turns clockwise as the image
/// shows it; slface's roll is the eye line's angle, counter-clockwise). One difference remains:
/// slface's yaw and pitch are measured against the line of sight from the camera to the face,
/// OpenFace's (LandmarkDetector::GetPose) against the camera's optical axis; they differ by the
/// angle at which the camera sees the face off the image's centre.
SLFACE_API std::array<double, 3> openface_rotation(const HeadPose& pose);

}  // namespace v1
}  // namespace slface
