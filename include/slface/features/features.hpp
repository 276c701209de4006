// Geometric features of the facial elements (Luzardo et al. section 4.2, equations 9-20), the
// per-video baseline that scales some of them, and the PCA that reduces each element's
// features. Plain value types; no Eigen or dlib type appears here.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "slface/face/landmarks.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// The four facial elements whose state is estimated (Table 4). Values are pinned.
enum class FacialElement : int { eyebrow = 0, eye = 1, vertical_mouth = 2, horizontal_mouth = 3 };
constexpr int facial_element_count = 4;

/// "eyebrow", "eye", "v_mouth", "h_mouth".
SLFACE_API const char* element_name(FacialElement element);
/// The inverse of element_name (also accepts "vertical_mouth", "horizontal_mouth");
/// std::nullopt for anything else.
SLFACE_API std::optional<FacialElement> parse_element(const std::string& name);

/// Which parts of the 22 extended points were measured in a frame (by the landmark detector or
/// the ensemble). "Left" and "right" are the sides of the image, as in ExtendedPoint.
struct MeasuredParts {
    bool left_brow = true;
    bool right_brow = true;
    bool left_eye = true;
    bool right_eye = true;
    bool mouth = true;
    /// Nothing measured (the face was lost).
    static MeasuredParts none() { return {false, false, false, false, false}; }
};

/// Index of each feature in FacialFeatures. Per side, "side 0" is the image-left brow and eye
/// (the signer's right), "side 1" the image-right ones (the signer's left).
///
/// Naming, so that a feature means the same on both sides: for each side the eyebrow points
/// are read from the face's midline outwards, *inner* end = the brow point nearest the midline
/// (ExtendedPoint 4 for side 0, 5 for side 1), *outer* end = the farthest (0 for side 0, 9 for
/// side 1); likewise the eye's inner corner (11 for side 0, 14 for side 1) and outer corner
/// (10, 17). This matches the paper's literal formulas for its "left" brow read on the
/// signer's left (image-right) side, where points run left to right in the image so that b1 is
/// the inner end: o^B0 = ||b5^r - b1^l|| is then the distance between the inner ends.
///
/// Geometry is measured in a face frame: the points are first turned about the mouth-corner
/// centre so that the mouth-corner line is level (rho, the face slope of eq. 14, from the mouth
/// corners; when the mouth is not measured, from the line through the eye centres; when
/// neither, rho-dependent features are unmeasured). Distances and the area are divided by the
/// face scale s = the distance between the two eye centres (each the mean of its two corners),
/// so that they do not depend on the image size; when either eye is unmeasured there is no face
/// scale and the distance features are unmeasured.
enum FeatureIndex : int {
    feat_brow_distance = 0,      ///< o^B0: inner brow ends, image-left to image-right, / s
    feat_brow_inner_eye = 1,     ///< o^B1 (side 0): inner brow end to inner eye corner, / s
    feat_brow_outer_eye = 2,     ///< o^B2 (side 0): outer brow end to outer eye corner, / s
    feat_brow_slope = 3,         ///< o^B3 (side 0): rise of the outer end over the inner one,
                                 ///< (y_inner - y_outer) / |x_outer - x_inner| (> 0: outer end higher)
    feat_brow_area = 4,          ///< o^B4 (side 0): width x height of the brow's box, / s^2
    feat_brow_height = 5,        ///< o^B5 (side 0): eq. 14, the brow points' mean above the eye
                                 ///< corners' mean, across the face slope, / s (signed: > 0 above)
    feat_side1_offset = 5,       ///< add to 1..5 for the same feature of side 1 (6..10)
    feat_eye_openness = 11,      ///< o^E (side 0) = ||e4 - e3|| / ||e2 - e1||; side 1 is 12
    feat_mouth_width = 13,       ///< o^Mw before the baseline: w_m / s (the baseline divides by w_m0)
    feat_mouth_upper = 14,       ///< o^M1 = h_m1 / w_m
    feat_mouth_lower = 15,       ///< o^M2 = h_m2 / w_m
    feat_mouth_aspect = 16,      ///< o^M3 = w_m / (h_m1 + h_m2)
    feat_mouth_lip_ratio = 17,   ///< o^M4 = h_m1 / h_m2
    /// Beyond the paper: the gap between the inner lip contours over the mouth width, from
    /// dlib's inner-lip points (the mean of 65, 66, 67 minus the mean of 61, 62, 63, measured
    /// along the face's vertical), whatever method placed the 22 points (LEM has no inner-lip
    /// points). The direct measure of "lips apart"; measured only by the FaceLandmarks overload
    /// of compute_facial_features.
    feat_mouth_inner_gap = 18,
    facial_feature_count = 19
};

/// Short stable names ("B0", "B1_0", ..., "E_1", "Mw", "M1".."M4") for CSV headers and files.
SLFACE_API const char* feature_name(int feature);

/// The geometric features of one frame. A plain value. A default-constructed value has
/// nothing measured (the face was lost).
struct SLFACE_API FacialFeatures {
    std::array<double, facial_feature_count> value{};  ///< see FeatureIndex; 0 where unmeasured
    std::array<bool, facial_feature_count> measured{};  ///< false where the inputs were missing

    /// True when every feature the element uses (element_feature_indices) is measured.
    bool element_measured(FacialElement element) const;
};

/// The features of one frame from the 22 extended points (ExtendedPoint order).
///
/// Requires: nothing; any points are accepted.
/// Ensures: a feature is measured only when its parts are measured and its value is finite:
/// a denominator shorter than 1e-6 face scales (or 1e-6 px for ratios) leaves it unmeasured
/// (e.g. o^M4 when the lower lip height is 0, o^B3 when the brow ends are vertically aligned).
/// Mirroring the image swaps side 0 and side 1 and leaves every feature's meaning unchanged.
/// Never throws.
SLFACE_API FacialFeatures compute_facial_features(const std::array<Point2, ext_point_count>& points,
                                                  const MeasuredParts& measured = {});

/// compute_facial_features of `landmarks.extended`, plus feat_mouth_inner_gap from
/// `landmarks.shape` (dlib's inner lip) when the mouth is measured. Never throws.
SLFACE_API FacialFeatures compute_facial_features(const FaceLandmarks& landmarks, const MeasuredParts& measured = {});

/// The features that feed each element, in this order (the paper gives only the PCA sizes; the
/// mouth split is ours):
///  - eyebrow: the 11 eyebrow features 0..10;
///  - eye: the two eye openness features 11, 12;
///  - vertical mouth: o^M1, o^M2, o^M3 (how far the lips are apart relative to the width);
///  - horizontal mouth: o^Mw, o^M3, o^M4, o^M1, o^M2 (the width against the video's baseline
///    and the shape, which tells a narrowed, rounded mouth from a stretched one).
SLFACE_API const std::vector<int>& element_feature_indices(FacialElement element);

/// The paper's PCA size per element: eyebrow 4, eye 2, vertical mouth 1, horizontal mouth 3.
SLFACE_API int default_pca_components(FacialElement element);

/// The element's raw feature vector (element_feature_indices order), or std::nullopt when any
/// of its features is unmeasured. Never throws.
SLFACE_API std::optional<std::vector<double>> element_features(const FacialFeatures& features, FacialElement element);

/// How the per-video baseline of the scaled features is taken.
enum class BaselineMethod : int {
    none = 0,               ///< no scaling (every divisor 1)
    first_frames_mean = 1,  ///< the paper: the mean over the first `frames` frames
    median = 2,             ///< the median over the first `frames` frames (0: the whole video)
};

struct BaselineOptions {
    BaselineMethod method = BaselineMethod::first_frames_mean;
    /// For first_frames_mean: how many frames where the feature is measured (the paper's 5).
    /// For median: how many leading frames of the sequence are looked at (measured or not),
    /// e.g. seconds x fps; 0 means every frame.
    int frames = 5;
    /// Beyond the paper: also divide each eye's openness o^E by its reference (the signer's
    /// usual opening), so that "closed" and "wide" mean the same for people whose eyes are
    /// narrower or rounder at rest.
    bool scale_eyes = false;
    /// Beyond the paper: also divide the lip heights and the mouth aspect (o^M1, o^M2, o^M3) by
    /// their references, so that thin and full lips read alike. The inner-lip gap is never
    /// scaled (its reference, a closed mouth, is about 0).
    bool scale_mouth = false;
};

/// Whether the baseline scales this feature: o^B1, o^B2, o^B5 (both sides) and o^Mw, as the
/// paper does.
SLFACE_API bool baseline_scaled(int feature);
/// baseline_scaled, plus o^E of both eyes when options.scale_eyes, and o^M1, o^M2, o^M3 when
/// options.scale_mouth.
SLFACE_API bool baseline_scaled(int feature, const BaselineOptions& options);

/// The per-video reference values that o^B1, o^B2, o^B5 and o^Mw are divided by. A plain value.
class SLFACE_API FeatureBaseline {
public:
    /// An identity baseline (every divisor 1, every feature defined).
    FeatureBaseline();

    /// The baseline of a sequence of frames, in time order. Unmeasured frames of a feature are
    /// skipped: first_frames_mean averages the first `frames` frames where that feature is
    /// measured (fewer if the video has fewer); median looks at the leading `frames` frames.
    /// Requires: options.frames >= 0, and >= 1 for first_frames_mean (otherwise
    /// Error(invalid_argument)).
    /// Ensures: a scaled feature with no measured frame, or whose reference is below 1e-9, has
    /// no divisor (defined(f) is false) and apply() leaves it unmeasured.
    static FeatureBaseline compute(const std::vector<FacialFeatures>& frames, const BaselineOptions& options);
    /// compute() of frames given one at a time, for a sequence too long to hold: frame(i) for
    /// i in [0, n) in order is a frame's features, or nullptr for a frame that has none (it is
    /// skipped, as if not in the vector). frame() is called again for each scaled feature; the
    /// memory is one double per frame (the values of one feature, for the median).
    static FeatureBaseline compute(std::size_t n, const std::function<const FacialFeatures*(std::size_t)>& frame,
                                   const BaselineOptions& options);

    /// `frame` with each scaled feature divided by its reference. Never throws.
    FacialFeatures apply(const FacialFeatures& frame) const;

    bool defined(int feature) const;    ///< false for a scaled feature without a reference
    double divisor(int feature) const;  ///< 1 for features that are not scaled

private:
    std::array<double, facial_feature_count> divisor_{};
    std::array<bool, facial_feature_count> defined_{};
};

/// Principal component analysis of one element's features, fitted with Eigen. A plain value:
/// copyable, immutable after fit or load, safe to use from several threads.
///
/// transform(x) = W^T (z - 0) where z = (x - mean) / scale (scale = the features' standard
/// deviations when `standardise`, else 1), W the eigenvectors of the covariance of z with the
/// largest eigenvalues, each signed so that its largest-magnitude coefficient is positive;
/// with `whiten` each output is further divided by sqrt(its eigenvalue) (floored at 1e-12).
class SLFACE_API Pca {
public:
    Pca();

    /// Requires: X non-empty, every row of the same length d >= 1, finite values,
    /// 1 <= components <= d. Otherwise Error(invalid_argument). A constant feature gets scale 1.
    static Pca fit(const std::vector<std::vector<double>>& X, int components, bool standardise = true, bool whiten = false);

    /// Requires: x.size() == input_dims() (otherwise Error(invalid_argument)).
    std::vector<double> transform(const std::vector<double>& x) const;
    /// Back to the input space (the projection onto the kept components, unstandardised).
    /// Requires: y.size() == components().
    std::vector<double> inverse_transform(const std::vector<double>& y) const;

    int input_dims() const;
    int components() const;
    bool standardised() const;
    bool whitened() const;
    const std::vector<double>& mean() const;
    const std::vector<double>& eigenvalues() const;  ///< kept ones, descending
    /// Component k as a unit vector in the standardised input space.
    std::vector<double> component(int k) const;

    /// Versioned text ("pca v1 ..."); load() reads exactly what save() wrote (17 digits) and
    /// throws Error(model) naming what is wrong.
    void save(std::ostream& out) const;
    static Pca load(std::istream& in);

private:
    int d_ = 0, k_ = 0;
    bool standardise_ = false, whiten_ = false;
    std::vector<double> mean_, scale_, eigenvalues_, basis_;  ///< basis_: k rows of d
};

}  // namespace v1
}  // namespace slface
