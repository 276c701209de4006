// Views of a whole Track for people: the timeline figure of the facial states (paper Figure 5)
// and a video with the landmarks and states drawn on every frame.
#pragma once

#include <string>

#include "slface/io/eaf.hpp"
#include "slface/views/plot.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface {
inline namespace v1 {

/// The timeline of `track`: one row per element with states (Table 7 colours), rows of the
/// head movements, blinks and occlusions ("Head", "Blink", "Occlusion": the segments of the
/// EAF's HeadMovement, Blink and Occlusion tiers), and, when `truth` is given, the
/// state tiers of that .eaf (named by `tiers`, progressive Table 4 values) as the reference
/// block below, mapped to the label set the track's states use.
SLFACE_API TimelinePlot track_timeline(const Track& track, const EafContents* truth = nullptr,
                                       const FacialStateLabelOptions& tiers = {});

/// What write_overlay_video draws.
struct OverlayOptions {
    /// The face box by TrackFrame::face_source: green detected, yellow tracked, and, thicker
    /// with their name above, orange "held" (kept through an occlusion) and magenta "profile".
    bool box = true;
    bool landmarks = true;  ///< the 22 extended points (draw_landmarks)
    /// The states and the pose as text in the top-left corner ("(pose flagged)" after a pose
    /// whose pose_confidence is below pose_trusted).
    bool states = true;
    /// Each covered region (TrackFrame::visibility) outlined in red, the hull of its dlib
    /// points, with "covered" beside it; a covered face: its box in red.
    bool occlusion = true;
};

/// Decodes `video` again and writes `out_path` (MPEG-4 part 2 in the container of its
/// extension, e.g. .mp4 or .avi; same size and frame rate) with `track` drawn on each frame.
/// `track` must come from the same video (frame i of the track is frame i of the video; frames
/// beyond the track are copied undrawn). Written to a temporary file in the same folder, then
/// renamed into place.
/// Throws Error(exists) when `out_path` exists and !overwrite, Error(io) when it cannot be
/// written (no encoder, missing folder), Error(io / decode) as VideoReader for `video`.
SLFACE_API void write_overlay_video(const std::string& video, const Track& track, const std::string& out_path,
                                    const OverlayOptions& options = {}, bool overwrite = false);

}  // namespace v1
}  // namespace slface
