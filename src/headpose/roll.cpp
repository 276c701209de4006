#include <cmath>

#include "slface/headpose/head_pose.hpp"

namespace slface {
inline namespace v1 {

double roll_from_eyes(const FaceLandmarks& lm) {
    const auto& b = lm.base;
    const double lx = (b[base_left_eye_inner].x + b[base_left_eye_outer].x) / 2.0;
    const double ly = (b[base_left_eye_inner].y + b[base_left_eye_outer].y) / 2.0;
    const double rx = (b[base_right_eye_inner].x + b[base_right_eye_outer].x) / 2.0;
    const double ry = (b[base_right_eye_inner].y + b[base_right_eye_outer].y) / 2.0;
    // Image y grows downwards: the image-right eye being higher means ry < ly, a positive roll.
    return std::atan2(ly - ry, rx - lx) * 180.0 / M_PI;
}

HeadPoseEstimator::~HeadPoseEstimator() = default;

HeadPose HeadPoseEstimator::estimate_visible(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box,
                                             const Visibility&) const {
    return estimate(image, landmarks, box);
}

}  // namespace v1
}  // namespace slface
