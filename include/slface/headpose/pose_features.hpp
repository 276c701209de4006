// The features of the paper's head-pose regression (Luzardo et al., section 3.1): the 8 base
// landmarks normalised to the face box, the box itself, and the skin mask's non-skin fractions.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/landmarks.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

struct SkinOptions {
    /// Pixels within this Mahalanobis distance of the face's own skin colour are skin.
    double max_distance = 3.0;
    /// Pixels darker than this luma (0..255) are never skin (hair, pupils, shadow).
    int min_luma = 35;
};

/// A skin mask of `box` in `image` (8-bit BGR or grey): CV_8UC1 of the box's size (clipped to
/// the image), 255 where the pixel is skin.
///
/// The colour model adapts to the face: a Gaussian over chroma (Cr, Cb of YCrCb) is fitted to
/// pixels sampled under the eyes and along the nose, where a face is skin (outliers beyond 2.5
/// standard deviations dropped and the fit repeated); a pixel is skin when its Mahalanobis
/// distance to that Gaussian is at most SkinOptions::max_distance and its luma at least
/// min_luma. When too few pixels can be sampled (under 30), the fixed range of Chai and Ngan
/// (Cr 133..173, Cb 77..127) is used instead. A grey image uses a Gaussian over luma alone.
SLFACE_API cv::Mat skin_mask(const cv::Mat& image, const Box& box, const FaceLandmarks& landmarks,
                             const SkinOptions& options = {});

/// The paper's L, R, T, B: the fractions of non-skin pixels in the left, right, top and bottom
/// halves of the mask (the face box), each in [0, 1].
struct SkinFractions {
    double left = 0, right = 0, top = 0, bottom = 0;
};
SLFACE_API SkinFractions non_skin_fractions(const cv::Mat& mask);

/// What the pose features are computed from: one face in one image.
struct PoseInputs {
    FaceLandmarks landmarks;
    Box box;
    int image_width = 0;
    int image_height = 0;
    SkinFractions skin;
};

/// Measures the skin fractions and bundles the rest.
SLFACE_API PoseInputs pose_inputs(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box,
                                  const SkinOptions& options = {});

/// Which angle a feature vector is for (single-coordinate variants differ).
enum class PoseTarget { yaw, pitch };

/// One of the 16 feature variants of the paper's Table 1, indexed 0..15 in the table's order:
/// index = 8 * single_coordinate + 4 * seven_points + 2 * offset_normalised + skin_areas.
struct SLFACE_API FeatureVariant {
    bool single_coordinate = false;  ///< x only for yaw, y only for pitch (else both)
    bool seven_points = false;       ///< leave out the face centre (else all 8 base points)
    bool offset_normalised = false;  ///< x' = x - L + R, y' = y - T + B (equations 1-2)
    bool skin_areas = false;         ///< append L, R, T, B (single coordinate: L, R for yaw, T, B for pitch)
    /// Append the face box's corners normalised to the image size, as the paper does (3.1). Not
    /// part of index(): it holds for all 16. Off by default: where a face sits in the frame
    /// says nothing about its pose once the framing differs from the training data's.
    bool box_corners = false;
    /// Turn the landmarks about the box centre so that the eye line is level before they are
    /// normalised (not in the paper, whose training data has no roll): an in-plane tilt of the
    /// head then does not read as yaw or pitch. Not part of index().
    bool roll_normalised = true;

    int index() const;
    static FeatureVariant from_index(int index, bool box_corners = false, bool roll_normalised = true);  ///< throws Error(invalid_argument) outside 0..15
    /// The row label of Table 1, e.g. "8 x x',y' + L,R,T,B".
    std::string name() const;
};

/// The feature vector: the chosen landmark coordinates normalised to the face box ([0, 1]),
/// optionally offset-normalised, optionally the box corners normalised to the image size, and
/// optionally the skin fractions.
SLFACE_API std::vector<double> pose_features(const PoseInputs& inputs, FeatureVariant variant, PoseTarget target);

}  // namespace v1
}  // namespace slface
