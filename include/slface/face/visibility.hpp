// Which parts of the signer's face are visible in a frame: a hand (or anything else) in front
// of the mouth, an eye, a brow or the whole face. The shape predictor always returns 68
// points, also under a hand; the VisibilityModel tells which of them were seen, so that a
// covered element is reported as covered (and its state unknown) instead of being classified
// from invented points.
//
// Method (docs/OCCLUSION.md has the measurements). Each region's patch, taken in the face's own
// frame from the 68 points (origin at the region, axes along the eye line, unit = the eye
// distance), is compared with the signer's own looks of that region, learnt from this video's
// frames as they come: a bank of exemplars per region, so that an open and a closed mouth, or
// a blink, are the signer's own. A region is covered when
//  - its patch is far from every exemplar (relative to the spread its visible frames show), and
//    something has come over the face's outline at the same time (the band around the face is
//    unlike its own exemplars: a hand comes with its wrist and forearm from outside the face,
//    while an eye that closes leaves the band as it was); the mouth and the brows also count
//    the contour: the image shows little of the lip or brow contour where the points put it;
//    a brow needs both its look and its contour to have changed. Both eyes showing their
//    contour much more strongly than usual are closing eyes (a blink), not a hand; the whole
//    face is covered only when the mouth or an eye is too (a turned or bowed head changes the
//    face's look, a hand over it hides a part of it).
// New looks join a bank a few frames later, once no region looked doubtful around them; the
// band learns from every frame where each region of the face looked like itself, so that the
// head's own slow changes against the shoulders and the background are not taken for a hand.
// The model is per video (per FrameStream); it never looks at later frames.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"
#include "slface/face/landmarks.hpp"

namespace slface {
inline namespace v1 {

/// The regions whose visibility is reported. Values are pinned (CSV column order, C ABI).
/// "Left" and "right" are the sides of the image, as in ExtendedPoint (left_eye is the eye a
/// viewer sees on the left: the signer's right eye).
enum class FaceRegion : int { mouth = 0, left_eye = 1, right_eye = 2, left_brow = 3, right_brow = 4, face = 5 };
constexpr int face_region_count = 6;

/// "mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face".
SLFACE_API const char* region_name(FaceRegion region);
/// The inverse of region_name; std::nullopt for anything else.
SLFACE_API std::optional<FaceRegion> parse_region(const std::string& name);

/// One region in one frame.
struct RegionVisibility {
    /// The probability that the region is visible, in [0, 1]. The region is covered when it
    /// is below 0.5; the confidence of either call is max(visible, 1 - visible).
    float visible = 1.0f;
    bool covered() const { return visible < 0.5f; }
};

/// Indexed by FaceRegion.
using Visibility = std::array<RegionVisibility, face_region_count>;

/// The Occlusion tier's value for a frame: what is covered, in words, from a closed vocabulary
/// (occlusion_vocabulary): "face" when the face region is covered; otherwise the covered parts
/// joined with " + " in the order mouth, eyes ("eyes", "left eye" or "right eye"), brows
/// ("brows", "left brow", "right brow"); "" when nothing is covered.
SLFACE_API std::string occlusion_label(const Visibility& visibility);
/// Every value occlusion_label can return except "", in a fixed order (32 entries), for an
/// ELAN controlled vocabulary.
SLFACE_API const std::vector<std::string>& occlusion_vocabulary();

struct VisibilityOptions {
    /// Frames with a face the model learns from before it can call a region covered (every
    /// region's look joins its bank, and every region is visible with probability 1): the
    /// first 2 s at 25 fps. A hand in front of the face in these frames is not seen as such.
    int warmup_frames = 50;
    /// A region's look is unusual when its distance to its nearest exemplar exceeds the region's
    /// typical distance (a running median over visible frames) by this many robust spreads
    /// (the eyes and the face: 2 more; an eye whose own brow is called covered on the same
    /// frame: half of it).
    double threshold = 6.0;
    /// Exemplars kept per region.
    int bank_size = 24;
};

/// The per-video appearance model of the signer's face regions.
/// Not thread-safe: one per video stream. A plain value otherwise (copyable).
class SLFACE_API VisibilityModel {
public:
    explicit VisibilityModel(const VisibilityOptions& options = {});
    ~VisibilityModel();
    VisibilityModel(const VisibilityModel&);
    VisibilityModel& operator=(const VisibilityModel&);
    VisibilityModel(VisibilityModel&&) noexcept;
    VisibilityModel& operator=(VisibilityModel&&) noexcept;

    /// The visibility of each region of the face whose 68 points are `landmarks` in `image`
    /// (8-bit BGR or grey, the frame the points were placed on), and learns from the regions
    /// it finds visible. Call once per frame with a face, in time order. Never throws for a
    /// well-formed image (points outside the image give covered regions: nothing seen).
    Visibility observe(const cv::Mat& image, const FaceLandmarks& landmarks);

    /// Forgets the signer (a new video or a cut).
    void reset();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace v1
}  // namespace slface
