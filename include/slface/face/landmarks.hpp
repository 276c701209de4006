// Facial landmarks: dlib's 68-point shape, the paper's 8 base ("flandmark") points and the
// paper's 22 extended points (Luzardo et al., Figure 1b), and the detector that finds them.
#pragma once

#include <array>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// The 8 base points, in this order. "Image-left" is the side of the image a viewer sees
/// on the left (the signer's right).
enum BasePoint : int {
    base_face_centre = 0,     ///< centroid of the inner-face points (dlib 17..67)
    base_left_eye_inner = 1,  ///< inner corner of the image-left eye (dlib 39)
    base_right_eye_inner = 2, ///< inner corner of the image-right eye (dlib 42)
    base_mouth_left = 3,      ///< image-left mouth corner (dlib 48)
    base_mouth_right = 4,     ///< image-right mouth corner (dlib 54)
    base_left_eye_outer = 5,  ///< outer corner of the image-left eye (dlib 36)
    base_right_eye_outer = 6, ///< outer corner of the image-right eye (dlib 45)
    base_nose = 7,            ///< nose tip (dlib 30)
    base_point_count = 8
};

/// The 22 extended points, in this order. Within each eyebrow and eye the points run from
/// the image's left to its right, on both sides, as in the paper's Figure 1b.
///  0..4   eyebrow on the image's left (signer's right), b1..b5
///  5..9   eyebrow on the image's right (signer's left), b1..b5
///  10..13 eye on the image's left: e1 left corner, e2 right corner, e3 upper lid, e4 lower lid
///  14..17 eye on the image's right: e1, e2, e3, e4 as above
///  18..21 mouth: m1 left corner, m2 right corner, m3 upper lip, m4 lower lip
enum ExtendedPoint : int {
    ext_left_brow = 0,
    ext_right_brow = 5,
    ext_left_eye = 10,
    ext_right_eye = 14,
    ext_mouth = 18,
    ext_point_count = 22
};

constexpr int shape_point_count = 68;

/// The landmarks of one face. A plain value.
struct SLFACE_API FaceLandmarks {
    std::array<Point2, shape_point_count> shape{};  ///< dlib / iBUG 300-W 68-point order
    std::array<Point2, base_point_count> base{};     ///< see BasePoint
    std::array<Point2, ext_point_count> extended{};  ///< see ExtendedPoint

    /// Fills `base` and `extended` from `shape` (the appearance-based mapping documented above).
    void derive_from_shape();

    /// Bounding box of the 68 shape points.
    Box shape_bounds() const;
};

/// Places dlib's 68-point shape predictor on a face box: dlib's model, run by libslface's own
/// kernels (the same points as dlib's, bit for bit; AVX2 where the CPU has it, chosen at run
/// time; SLFACE_SIMD=generic forces the plain x86-64 ones).
///
/// Holds the model (about 65 MB in memory); loading takes about half a second, so create one
/// and reuse it. `detect` is const and safe to call from several threads at once on one object.
class SLFACE_API LandmarkDetector {
public:
    /// Loads the shape predictor. Requires: `model_path` names dlib's
    /// shape_predictor_68_face_landmarks.dat; empty means default_model_path().
    /// Throws slface::Error (ErrorCode::model) if it is missing or malformed.
    explicit LandmarkDetector(const std::string& model_path = {});
    ~LandmarkDetector();
    LandmarkDetector(LandmarkDetector&&) noexcept;
    LandmarkDetector& operator=(LandmarkDetector&&) noexcept;

    /// The landmarks of the face in `box`. Requires: `image` is 8-bit grey (CV_8UC1) or BGR
    /// (CV_8UC3). Ensures: `shape`, `base` and `extended` are all filled.
    FaceLandmarks detect(const cv::Mat& image, const Box& box) const;

    /// $SLFACE_SHAPE_PREDICTOR if set, else /usr/share/dlib/shape_predictor_68_face_landmarks.dat.
    static std::string default_model_path();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace v1
}  // namespace slface
