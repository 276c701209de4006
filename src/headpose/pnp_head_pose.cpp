#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "headpose/mean_face.hpp"
#include "slface/headpose/head_pose.hpp"

namespace slface {
inline namespace v1 {

namespace {
// The points that move with the skull: brows, nose bridge and base, eye corners and lids,
// mouth corners and the chin. The jaw contour slides over the cheek as the head turns and the
// lips move with speech, so they are left out.
constexpr int rigid_points[] = {17, 19, 21, 22, 24, 26, 27, 28, 29, 30, 31, 33, 35,
                                36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 54, 8};
}  // namespace

struct PnpHeadPose::Impl {
    std::vector<cv::Point3d> model;
};

PnpHeadPose::PnpHeadPose(const std::string& mean_face_path) : impl_(std::make_unique<Impl>()) {
    const std::string path = mean_face_path.empty() ? default_models_dir() + "/mean_face_68.txt" : mean_face_path;
    const detail::MeanFace face = detail::load_mean_face(path);
    for (int i : rigid_points) {
        const auto& p = face.points[i];
        // Model frame (x right, y up, z toward the camera) to OpenCV's camera-like frame of a
        // frontal face (x right, y down, z away from the camera).
        impl_->model.emplace_back(p[0], -p[1], -p[2]);
    }
}

PnpHeadPose::~PnpHeadPose() = default;

namespace {
bool covered(const Visibility& v, FaceRegion r) { return v[std::size_t(r)].covered(); }

// The rigid points of a covered region (rigid_points' indices into the 68).
bool hidden(int point, const Visibility& v) {
    const bool left_eye = covered(v, FaceRegion::left_eye), right_eye = covered(v, FaceRegion::right_eye);
    if (point >= 36 && point <= 41) return left_eye;
    if (point >= 42 && point <= 47) return right_eye;
    if (point >= 17 && point <= 21) return left_eye || covered(v, FaceRegion::left_brow);
    if (point >= 22 && point <= 26) return right_eye || covered(v, FaceRegion::right_brow);
    // A covered mouth's corners and the chin stay in: without them the fit's pitch rests on
    // the nose and the eyes alone and moved by 4.6 degrees with its starting point (the
    // headpose test), no closer to the clean pose than the full fit (docs/RESULTS.md).
    return false;
}
}  // namespace

HeadPose PnpHeadPose::estimate(const cv::Mat& image, const FaceLandmarks& lm, const Box& box) const {
    return fit(image, lm, box, nullptr);
}

HeadPose PnpHeadPose::estimate_visible(const cv::Mat& image, const FaceLandmarks& lm, const Box& box,
                                       const Visibility& visibility) const {
    if (covered(visibility, FaceRegion::face)) return fit(image, lm, box, nullptr);
    return fit(image, lm, box, &visibility);
}

HeadPose PnpHeadPose::fit(const cv::Mat& image, const FaceLandmarks& lm, const Box& box, const Visibility* visibility) const {
    std::vector<cv::Point2d> observed;
    std::vector<cv::Point3d> model;
    observed.reserve(std::size(rigid_points));
    model.reserve(std::size(rigid_points));
    for (std::size_t k = 0; k < std::size(rigid_points); ++k) {
        const int i = rigid_points[k];
        if (visibility && hidden(i, *visibility)) continue;
        observed.emplace_back(lm.shape[i].x, lm.shape[i].y);
        model.push_back(impl_->model[k]);
    }
    if (observed.size() < 8) return fit(image, lm, box, nullptr);
    const bool eye_line = !visibility || (!covered(*visibility, FaceRegion::left_eye) && !covered(*visibility, FaceRegion::right_eye));

    const double w = image.empty() ? 2.0 * (box.x + box.width) : image.cols;
    const double h = image.empty() ? 2.0 * (box.y + box.height) : image.rows;
    const double f = std::max(w, h);
    const cv::Matx33d camera(f, 0, w / 2.0, 0, f, h / 2.0, 0, 0, 1);

    // Start from a frontal face at the distance the face's size implies, so the iterative
    // solver never falls into the mirror solution behind the camera.
    const double face_width_cm = 9.0;
    const double eye_span = std::hypot(lm.base[base_right_eye_outer].x - lm.base[base_left_eye_outer].x,
                                       lm.base[base_right_eye_outer].y - lm.base[base_left_eye_outer].y);
    const double z = f * face_width_cm / std::max(1.0, eye_span);
    const cv::Point2f c = {lm.base[base_face_centre].x, lm.base[base_face_centre].y};
    cv::Vec3d rvec(0, 0, 0);
    cv::Vec3d tvec((c.x - w / 2.0) * z / f, (c.y - h / 2.0) * z / f, z);
    cv::solvePnP(model, observed, camera, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);

    cv::Matx33d r;
    cv::Rodrigues(rvec, r);
    // The face's forward direction (the model's +z, toward the camera when frontal) in camera
    // coordinates; the frame flip above makes that the model's -z axis here. Turned into a
    // viewer's frame: x right, y up, z from the camera into the scene.
    const cv::Vec3d forward = r * cv::Vec3d(0, 0, -1);
    cv::Vec3d u(forward[0], -forward[1], -forward[2]);
    // Measured against the line of sight, not the optical axis: a face that looks straight at
    // the camera reads 0, wherever it is in the image, as a viewer of the video sees it.
    const cv::Vec3d sight = cv::normalize(cv::Vec3d(tvec[0], -tvec[1], tvec[2]));
    const double yaw0 = std::atan2(-sight[0], sight[2]);
    const double pitch0 = std::atan2(-sight[1], std::hypot(sight[0], sight[2]));
    const cv::Matx33d undo_yaw(std::cos(yaw0), 0, -std::sin(yaw0), 0, 1, 0, std::sin(yaw0), 0, std::cos(yaw0));
    const cv::Matx33d undo_pitch(1, 0, 0, 0, std::cos(pitch0), -std::sin(pitch0), 0, std::sin(pitch0), std::cos(pitch0));
    u = undo_pitch * (undo_yaw * u);
    HeadPose pose;
    pose.yaw = std::atan2(u[0], u[2]) * 180.0 / M_PI;
    pose.pitch = std::atan2(u[1], std::hypot(u[0], u[2])) * 180.0 / M_PI;
    if (eye_line) {
        pose.roll = roll_from_eyes(lm);
    } else {
        // The head's left-to-right axis (the model's +x) in the same frame, turned back by the
        // head's yaw and pitch: its angle in the image plane is the roll (counter-clockwise > 0).
        const cv::Vec3d across = r * cv::Vec3d(1, 0, 0);
        cv::Vec3d a = undo_pitch * (undo_yaw * cv::Vec3d(across[0], -across[1], -across[2]));
        const double hy = pose.yaw * M_PI / 180.0, hp = pose.pitch * M_PI / 180.0;
        const cv::Matx33d head_yaw(std::cos(hy), 0, -std::sin(hy), 0, 1, 0, std::sin(hy), 0, std::cos(hy));
        const cv::Matx33d head_pitch(1, 0, 0, 0, std::cos(hp), -std::sin(hp), 0, std::sin(hp), std::cos(hp));
        a = head_pitch * (head_yaw * a);
        pose.roll = std::atan2(a[1], a[0]) * 180.0 / M_PI;
    }
    return pose;
}

}  // namespace v1
}  // namespace slface
