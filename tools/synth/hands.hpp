// slface-synth hands: a rendered hand (MakeHuman's) composited over real video, with the covered
// fraction of each face region as the truth (issue 11). The geometry here is independent of
// the library: the 68 points come in as plain image points (dlib / iBUG 300-W order).
//
// Regions (image-left = the side a viewer sees on the left, as in slface/face/visibility.hpp):
// mouth = the outer lip polygon 48..59; left_eye = 36..41; right_eye = 42..47; left_brow =
// the band between the brow points 17..21 and the same points moved toward the image-left
// eye's centre by 35% of their distance to it; right_brow = 22..26 with the image-right eye;
// face = the convex hull of 0..26. The order is slface::FaceRegion's.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "synth.hpp"

namespace slface_synth {

constexpr int region_count = 6;
using Landmarks68 = std::array<cv::Point2f, 68>;
using RegionPolygons = std::array<std::vector<cv::Point2f>, region_count>;

/// "mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face".
const char* region_key(int region);

/// The six region polygons of a face.
RegionPolygons region_polygons(const Landmarks68& p);

/// The covered fraction of `polygon`: the mean of `alpha` (CV_32F, 0..1) over the pixels whose
/// centres lie inside the polygon (filled as cv::fillPoly fills it); 0 for an empty polygon.
double covered_fraction(const cv::Mat& alpha, const std::vector<cv::Point2f>& polygon);

/// The kinds of episode, cycled in this order: a hand over the mouth, the image-left eye, the
/// image-right eye, both eyes, one brow, the lower face (mouth and chin), the whole face, a
/// 3-frame flash over the mouth or the eyes, and near the face without covering it.
enum class HandKind { mouth, left_eye, right_eye, eyes, brow, lower_face, face, flash, near };
constexpr int hand_kind_count = 9;
const char* hand_kind_name(HandKind k);

/// One episode: the hand is on screen in frames first..last: it enters from outside the frame
/// (entry edge: 0 bottom, 1 image-left, 2 image-right) until `hold_first`, holds on the target
/// until `hold_last`, leaves toward `exit_edge`.
struct Episode {
    int index = 0;
    HandKind kind = HandKind::mouth;
    long first = 0, hold_first = 0, hold_last = 0, last = 0;
    int entry_edge = 0, exit_edge = 0;
    int side = 0;            ///< brow, eyes, mouth: which side the hand comes from (0 image-left, 1 right)
    bool flash_eyes = false; ///< flash: over the eyes (else over the mouth)
    bool mirrored = false;   ///< a right hand (the left hand's mirror image)
    double size = 0.9;       ///< hand length / face height, 0.8..1.0
    double tint = 1.0;       ///< brightness variation of the skin tint, 0.9..1.1
    double phase = 0;        ///< of the slow rotation, radians
};

/// The episodes of a video of `frames` frames at `fps` (deterministic for `seed`): a clean lead
/// of 2 s, then episodes of 0.4..1.6 s (flash: 2 frames in, 3 held, 2 out) separated by 2.0..2.4 s
/// of clean frames, kinds cycled from (seed % 9); none runs past the end.
std::vector<Episode> plan_episodes(long frames, double fps, std::uint64_t seed);

/// The face height used for the hand's size: chin (8) to the brows' middle (mean of 19, 24),
/// times 1.3 (brow line to hairline).
double face_height(const Landmarks68& p);

/// The hand's drawing for one frame: premultiplied colour (CV_32FC3, 0..255) and coverage
/// (CV_32F, 0..1), both softened by one pixel (a 3x3 Gaussian).
struct HandLayer {
    cv::Mat colour, alpha;
};

/// Where the hand is in one frame.
struct HandPlacement {
    cv::Point2d anchor_px;   ///< where the hand's anchor point goes in the image
    cv::Point2d anchor;      ///< the anchor in the hand frame, in hand lengths (x across, y along)
    double angle_deg = 0;    ///< the fingers' direction in the image: 0 up, +90 image-left, -90 image-right
    double yaw_deg = 0, pitch_deg = 0;  ///< the hand turned about its fingers' and its across axis
    double length_px = 100;  ///< the hand's length (wrist to middle fingertip) in the image
};

/// Draws the hand (of skin colour `skin_bgr`, 0..255, shaded about it) for a camera of the
/// frame's size (focal length = the larger side).
HandLayer draw_hand(const Head& hand, const HandPlacement& where, const cv::Size& frame_size, const cv::Vec3f& skin_bgr);

/// frame = frame (1 - alpha) + colour, in place (CV_8UC3).
void composite(cv::Mat& frame, const HandLayer& layer);

/// The hand's placement in frame `frame_index` of `ep` over a face with points `p` (the clean
/// frame's) in an image of `size`: the target follows the points; entering and leaving move
/// along a smooth path from / to outside the frame.
HandPlacement place_hand(const Episode& ep, long frame_index, const Landmarks68& p, const cv::Size& size, double fps);

/// The signer's skin colour: the median of two cheek patches of the frame (BGR).
cv::Vec3f cheek_colour(const cv::Mat& frame, const Landmarks68& p);

/// The left hand's mirror image (a right hand), in the same frame.
Head mirror_hand(const Head& hand);

}  // namespace slface_synth
