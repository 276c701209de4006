// dlib's frontal face detector searched level by level (internal; FaceDetector uses it).
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "shape_regressor.hpp"
#include "slface/face/face_tracker.hpp"

namespace slface::detail {

/// What dlib's own object_detector::operator() finds in `gray` (threshold 0), boxes in its
/// pixels: the reference the level-by-level search is held to.
SLFACE_API std::vector<FaceDetection> dlib_frontal_detections(const cv::Mat& gray);

/// The same, searched level by level, `split` (if any) taking a share of the levels, the
/// separable filters by the kernels of `simd` (AVX2 where the CPU has it, else dlib's own).
SLFACE_API std::vector<FaceDetection> frontal_search(const cv::Mat& gray, const SplitRunner& split, Simd simd);

/// Whether every filter bank of dlib's frontal detector takes dlib's separable path (the one
/// the AVX2 kernel runs).
SLFACE_API bool frontal_filters_separable();

}  // namespace slface::detail
