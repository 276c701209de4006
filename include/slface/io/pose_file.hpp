// A Track's landmarks as a `.pose` file, the binary format of the sign-language-processing
// community's pose-format library (its docs/specs/v0.2.md, pose_header.py and pose_body.py),
// which its segmentation and translation models read.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

#include "slface/core/export.hpp"
#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

/// Which of the Track's points a .pose file holds.
enum class PosePoints {
    shape68,     ///< dlib's 68 points (TrackFrame::shape), component "FACE_68"
    extended22,  ///< the 22 extended points (TrackFrame::extended), component "SLFACE_22"
};

/// "68" or "22"; parse_pose_points is the inverse (nullopt for anything else).
SLFACE_API const char* pose_points_name(PosePoints points);
SLFACE_API std::optional<PosePoints> parse_pose_points(const std::string& name);

/// Writes `track` as a pose-format version 0.2 file, little-endian throughout:
///   header: float32 version 0.2; uint16 width, height, depth (the video's size, depth 0);
///           uint16 number of components (1); the component: its name and its point format
///           "XYC" (each a uint16 byte count, then UTF-8 bytes), uint16 number of points,
///           limbs and colours, each point's name (as the strings before), each limb as two
///           uint16 point indices, each colour as three uint16 (R, G, B; one per limb);
///   body:   float32 fps (the video's; from the frame times when the container gives none);
///           uint32 number of frames (every frame of the track); uint16 number of people (1);
///           then float32 x, y of every frame, person and point (frame-major, in pixels),
///           then float32 confidence of every frame, person and point in the same order:
///           1 where the frame has the points, 0 (and x = y = 0) where it has none.
/// FACE_68's points are named as pose-format's OpenPose face component names the same dlib
/// points (FB_0..16 jaw, FEB_17..26 brows, FN_27..35 nose, FE_36..47 eyes, FLO_48..59 outer
/// lips, FLI_60..67 inner lips) with its limbs; SLFACE_22's after ExtendedPoint (the image's
/// left and right, as in landmarks.hpp): left_brow_1..5, right_brow_1..5, left_eye_left_corner,
/// left_eye_right_corner, left_eye_upper_lid, left_eye_lower_lid, the same for right_eye_,
/// mouth_left_corner, mouth_right_corner, mouth_upper_lip, mouth_lower_lip.
/// Atomic as write_frames_csv; Error(exists) / Error(io) as it; Error(invalid_argument) when
/// the video is larger than 65535 pixels on a side (the format's uint16).
SLFACE_API void write_pose_file(const Track& track, const std::string& path, PosePoints points = PosePoints::shape68,
                                bool overwrite = false);
/// The same bytes to `out`; throws Error(io) when the stream fails.
SLFACE_API void write_pose_file(const Track& track, std::ostream& out, PosePoints points = PosePoints::shape68);

}  // namespace v1
}  // namespace slface
