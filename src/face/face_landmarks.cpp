#include <algorithm>
#include <limits>

#include "slface/face/landmarks.hpp"

namespace slface {
inline namespace v1 {

namespace {
Point2 mid(const Point2& a, const Point2& b) { return {(a.x + b.x) / 2.0f, (a.y + b.y) / 2.0f}; }
}  // namespace

void FaceLandmarks::derive_from_shape() {
    const auto& s = shape;
    Point2 centre{};
    for (int i = 17; i < shape_point_count; ++i) {
        centre.x += s[i].x;
        centre.y += s[i].y;
    }
    centre.x /= float(shape_point_count - 17);
    centre.y /= float(shape_point_count - 17);

    base[base_face_centre] = centre;
    base[base_left_eye_inner] = s[39];
    base[base_right_eye_inner] = s[42];
    base[base_mouth_left] = s[48];
    base[base_mouth_right] = s[54];
    base[base_left_eye_outer] = s[36];
    base[base_right_eye_outer] = s[45];
    base[base_nose] = s[30];

    // Eyebrows: dlib's 5 brow points already run from the image's left to its right.
    for (int i = 0; i < 5; ++i) {
        extended[ext_left_brow + i] = s[17 + i];
        extended[ext_right_brow + i] = s[22 + i];
    }
    // Eyes: corners, then the middle of the upper and of the lower lid.
    extended[ext_left_eye + 0] = s[36];
    extended[ext_left_eye + 1] = s[39];
    extended[ext_left_eye + 2] = mid(s[37], s[38]);
    extended[ext_left_eye + 3] = mid(s[40], s[41]);
    extended[ext_right_eye + 0] = s[42];
    extended[ext_right_eye + 1] = s[45];
    extended[ext_right_eye + 2] = mid(s[43], s[44]);
    extended[ext_right_eye + 3] = mid(s[46], s[47]);
    // Mouth: corners, and the outer boundary of the upper and lower lip on the midline.
    extended[ext_mouth + 0] = s[48];
    extended[ext_mouth + 1] = s[54];
    extended[ext_mouth + 2] = s[51];
    extended[ext_mouth + 3] = s[57];
}

Box FaceLandmarks::shape_bounds() const {
    float x0 = std::numeric_limits<float>::max(), y0 = x0;
    float x1 = std::numeric_limits<float>::lowest(), y1 = x1;
    for (const auto& p : shape) {
        x0 = std::min(x0, p.x);
        y0 = std::min(y0, p.y);
        x1 = std::max(x1, p.x);
        y1 = std::max(y1, p.y);
    }
    return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace v1
}  // namespace slface
