// dlib's frontal face detector searched level by level (internal; FaceDetector uses it).
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/face/face_tracker.hpp"

namespace slface::detail {

/// What dlib's own object_detector::operator() finds in `gray` (threshold 0), boxes in its
/// pixels: the reference the level-by-level search is held to.
SLFACE_API std::vector<FaceDetection> dlib_frontal_detections(const cv::Mat& gray);

/// The same, searched level by level, `split` (if any) taking a share of the levels.
SLFACE_API std::vector<FaceDetection> frontal_search(const cv::Mat& gray, const SplitRunner& split);

}  // namespace slface::detail
