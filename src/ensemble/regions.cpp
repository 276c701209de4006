// Facial-element regions of the LEM from the base points (see slface/ensemble.hpp).
#include <algorithm>
#include <cmath>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

// Proportions, in inter-ocular distances (the distance between the eyes' corner centres).
constexpr float eye_half_width = 0.6f;
constexpr float eye_above = 0.75f;  // from the eye line up, past the brow
constexpr float eye_below = 0.35f;  // from the eye line down, past the lower lid
constexpr float mouth_half_width = 0.8f;
constexpr float mouth_above = 0.45f;  // from the corners' line up, past the upper lip
constexpr float mouth_below = 0.6f;   // from the corners' line down, past an open lower lip

Point2 mid(const Point2& a, const Point2& b) { return {(a.x + b.x) / 2.0f, (a.y + b.y) / 2.0f}; }

Box clipped(float x0, float y0, float x1, float y1, const cv::Size& image) {
    const float cx0 = std::max(x0, 0.0f), cy0 = std::max(y0, 0.0f);
    const float cx1 = std::min(x1, float(image.width)), cy1 = std::min(y1, float(image.height));
    if (!(cx1 > cx0) || !(cy1 > cy0)) return {};  // also catches NaN
    return {cx0, cy0, cx1 - cx0, cy1 - cy0};
}

}  // namespace

FacialRegions facial_regions(const FaceLandmarks& landmarks, const cv::Size& image) {
    FacialRegions r;
    if (image.width <= 0 || image.height <= 0) return r;
    const auto& b = landmarks.base;
    const Point2 left = mid(b[base_left_eye_inner], b[base_left_eye_outer]);
    const Point2 right = mid(b[base_right_eye_inner], b[base_right_eye_outer]);
    const float d = std::hypot(right.x - left.x, right.y - left.y);
    if (!(d >= 1.0f) || !std::isfinite(d)) return r;
    auto eye = [&](const Point2& c) {
        return clipped(c.x - eye_half_width * d, c.y - eye_above * d, c.x + eye_half_width * d, c.y + eye_below * d,
                       image);
    };
    r.left_eye = eye(left);
    r.right_eye = eye(right);
    const Point2 m = mid(b[base_mouth_left], b[base_mouth_right]);
    r.mouth = clipped(m.x - mouth_half_width * d, m.y - mouth_above * d, m.x + mouth_half_width * d,
                      m.y + mouth_below * d, image);
    return r;
}

}  // namespace v1
}  // namespace slface
