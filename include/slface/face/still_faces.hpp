// The one face finder for still images: `slface pose` (through VideoAnalyzer::analyze_image),
// `slface landmarks` and the landmark evaluation all find the faces of a photo this way.
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// One face of a still image.
struct StillFace {
    Box box;                  ///< the detector's box, in the image's coordinates
    double score = 0.0;       ///< the detector's confidence (FaceDetection::score)
    FaceLandmarks landmarks;  ///< complete (derive_from_shape), in the image's coordinates
};

/// Every face of a still image with its dlib landmarks, largest first. Faces are found with
/// `detector` on the grey image (FaceDetector::detect: large images on a scaled-down copy);
/// when none is found, once more on the image padded by a quarter of its size on every side
/// with a replicated border (a tight face crop leaves the HOG window no margin): the landmarks
/// are then placed on the padded image, and they and the box are shifted back (the box may
/// then reach outside the image). An image without a face therefore costs two searches (the
/// second on 2.25 times the pixels, itself bounded by max_detection_pixels).
/// Requires: `image` is empty (no face) or 8-bit grey, BGR or BGRA (otherwise
/// slface::Error(invalid_argument)). Thread safety: as `detector` (one call at a time per
/// FaceDetector); `landmarks` may be shared.
SLFACE_API std::vector<StillFace> find_still_faces(const cv::Mat& image, const FaceDetector& detector,
                                                   const LandmarkDetector& landmarks);

}  // namespace v1
}  // namespace slface
