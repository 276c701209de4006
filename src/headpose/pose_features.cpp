#include "slface/headpose/pose_features.hpp"

#include <cmath>

#include "slface/headpose/head_pose.hpp"

namespace slface {
inline namespace v1 {

int FeatureVariant::index() const {
    return 8 * single_coordinate + 4 * seven_points + 2 * offset_normalised + int(skin_areas);
}

FeatureVariant FeatureVariant::from_index(int i, bool box_corners, bool roll_normalised) {
    if (i < 0 || i > 15) throw Error(ErrorCode::invalid_argument, "feature variant must be 0..15");
    FeatureVariant v;
    v.single_coordinate = i & 8;
    v.seven_points = i & 4;
    v.offset_normalised = i & 2;
    v.skin_areas = i & 1;
    v.box_corners = box_corners;
    v.roll_normalised = roll_normalised;
    return v;
}

std::string FeatureVariant::name() const {
    std::string s = seven_points ? "7 x " : "8 x ";
    if (single_coordinate) s += offset_normalised ? "x'(y')" : "x(y)";
    else s += offset_normalised ? "x',y'" : "x,y";
    if (skin_areas) s += single_coordinate ? " + L,R(T,B)" : " + L,R,T,B";
    if (box_corners) s += " + box";
    return s;
}

std::vector<double> pose_features(const PoseInputs& in, FeatureVariant v, PoseTarget target) {
    const Box& b = in.box;
    if (b.width <= 0 || b.height <= 0 || in.image_width <= 0 || in.image_height <= 0)
        throw Error(ErrorCode::invalid_argument, "pose_features: empty face box or image");
    const SkinFractions& k = in.skin;
    const bool want_x = !v.single_coordinate || target == PoseTarget::yaw;
    const bool want_y = !v.single_coordinate || target == PoseTarget::pitch;
    // Undo the in-plane tilt: turn the points clockwise (as seen) by the eye line's roll.
    const double roll = v.roll_normalised ? roll_from_eyes(in.landmarks) * M_PI / 180.0 : 0.0;
    const double c = std::cos(roll), s = std::sin(roll);
    const double cx = b.x + b.width / 2.0, cy = b.y + b.height / 2.0;
    std::vector<double> f;
    for (int i = v.seven_points ? 1 : 0; i < base_point_count; ++i) {
        const double dx = in.landmarks.base[i].x - cx, dy = in.landmarks.base[i].y - cy;
        double x = (cx + dx * c - dy * s - b.x) / b.width;
        double y = (cy + dx * s + dy * c - b.y) / b.height;
        if (v.offset_normalised) {
            x = x - k.left + k.right;
            y = y - k.top + k.bottom;
        }
        if (want_x) f.push_back(x);
        if (want_y) f.push_back(y);
    }
    if (v.box_corners) {
        f.push_back(b.x / in.image_width);
        f.push_back(b.y / in.image_height);
        f.push_back((b.x + b.width) / in.image_width);
        f.push_back((b.y + b.height) / in.image_height);
    }
    if (v.skin_areas) {
        if (want_x) {
            f.push_back(k.left);
            f.push_back(k.right);
        }
        if (want_y) {
            f.push_back(k.top);
            f.push_back(k.bottom);
        }
    }
    return f;
}

}  // namespace v1
}  // namespace slface
