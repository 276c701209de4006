#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "slface/headpose/head_pose.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {
VideoAnalyzer& analyzer(const std::string& method) {
    static std::map<std::string, VideoAnalyzer> by_method;
    auto it = by_method.find(method);
    if (it == by_method.end()) {
        AnalyzerOptions o;
        o.pose_method = method;
        it = by_method.emplace(method, VideoAnalyzer(o)).first;
    }
    return it->second;
}

FaceObservation only_face(const cv::Mat& image, const std::string& method) {
    const auto faces = analyzer(method).analyze_image(image);
    REQUIRE(faces.size() >= 1);
    return faces.front();
}

cv::Mat rotate_in_plane(const cv::Mat& image, double degrees_ccw) {
    // Pad first so the face is not cut off, then rotate about the centre (OpenCV: positive = ccw).
    cv::Mat padded;
    const int pad = std::max(image.cols, image.rows) / 4;
    cv::copyMakeBorder(image, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
    const cv::Mat m = cv::getRotationMatrix2D(cv::Point2f(padded.cols / 2.0f, padded.rows / 2.0f), degrees_ccw, 1.0);
    cv::Mat out;
    cv::warpAffine(padded, out, m, padded.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    return out;
}

// The 3D mean face as shipped (index x y z; x right, y up, z toward the camera).
std::vector<cv::Point3d> mean_face() {
    std::ifstream in(default_models_dir() + "/mean_face_68.txt");
    REQUIRE(in);
    std::vector<cv::Point3d> pts(68);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream f(line);
        int i;
        double x, y, z;
        f >> i >> x >> y >> z;
        pts[std::size_t(i)] = {x, y, z};
    }
    return pts;
}

// Landmarks of the mean face turned by yaw (nose toward the image's right when > 0) and
// pitch (face up when > 0), seen by a pinhole camera 60 cm away; the face is moved (tx, ty) cm
// right and up of the optical axis.
FaceLandmarks project(double yaw, double pitch, double roll, cv::Size image, double tx = 0, double ty = 0) {
    const double y = yaw * M_PI / 180, p = pitch * M_PI / 180, r = roll * M_PI / 180;
    // In the model frame (x right, y up, z toward the camera): yaw turns +z toward +x (about +y),
    // pitch turns +z toward +y (about -x), roll turns +x toward +y (about +z: ccw as seen);
    // R = R_yaw R_pitch R_roll, the convention head_pose.hpp documents.
    const cv::Matx33d Ry(std::cos(y), 0, std::sin(y), 0, 1, 0, -std::sin(y), 0, std::cos(y));
    const cv::Matx33d Rx(1, 0, 0, 0, std::cos(p), std::sin(p), 0, -std::sin(p), std::cos(p));
    const cv::Matx33d Rz(std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1);
    const double f = std::max(image.width, image.height);
    FaceLandmarks lm;
    const auto model = mean_face();
    for (int i = 0; i < 68; ++i) {
        const cv::Vec3d m = Ry * Rx * Rz * cv::Vec3d(model[std::size_t(i)].x, model[std::size_t(i)].y, model[std::size_t(i)].z);
        const double depth = 60.0 - m[2];
        lm.shape[std::size_t(i)] = {float(image.width / 2.0 + f * (m[0] + tx) / depth),
                                    float(image.height / 2.0 - f * (m[1] + ty) / depth)};
    }
    lm.derive_from_shape();
    return lm;
}
}  // namespace

TEST_CASE("PnP recovers the yaw, pitch and roll of a projected mean face, with the documented signs") {
    const PnpHeadPose pnp;
    const cv::Mat image(480, 640, CV_8UC3);
    for (double yaw : {-40.0, -20.0, 0.0, 15.0, 35.0})
        for (double pitch : {-25.0, 0.0, 20.0}) {
            INFO("yaw " << yaw << " pitch " << pitch);
            const FaceLandmarks lm = project(yaw, pitch, 0.0, image.size());
            const HeadPose pose = pnp.estimate(image, lm, lm.shape_bounds());
            CHECK(pose.yaw == Approx(yaw).margin(1.0));
            CHECK(pose.pitch == Approx(pitch).margin(1.0));
            CHECK(std::abs(pose.roll) < 1.5);
        }
    const FaceLandmarks tilted = project(0.0, 0.0, 15.0, image.size());
    CHECK(roll_from_eyes(tilted) == Approx(15.0).margin(0.5));
    CHECK(pnp.estimate(image, tilted, tilted.shape_bounds()).yaw == Approx(0.0).margin(1.0));
}

TEST_CASE("angles are measured against the line of sight: a face looking at the camera reads 0 anywhere") {
    const PnpHeadPose pnp;
    const cv::Mat image(480, 640, CV_8UC3);
    for (const auto& offset : {std::pair<double, double>{15, 10}, {-20, -8}, {0, 18}}) {
        const double tx = offset.first, ty = offset.second;
        INFO("offset " << tx << ", " << ty << " cm");
        // The heading and elevation of the direction from the face to the camera.
        const double yaw0 = std::atan2(-tx, 60.0) * 180 / M_PI;
        const double pitch0 = std::atan2(-ty, std::hypot(tx, 60.0)) * 180 / M_PI;
        const FaceLandmarks at_camera = project(yaw0, pitch0, 0, image.size(), tx, ty);
        const HeadPose p = pnp.estimate(image, at_camera, at_camera.shape_bounds());
        CHECK(p.yaw == Approx(0).margin(1.0));
        CHECK(p.pitch == Approx(0).margin(1.0));
    }
}

TEST_CASE("roll is positive when the eye on the image's right is higher") {
    FaceLandmarks lm;
    lm.base[base_left_eye_outer] = {100, 200};
    lm.base[base_left_eye_inner] = {140, 200};
    lm.base[base_right_eye_inner] = {180, 180};
    lm.base[base_right_eye_outer] = {220, 180};
    CHECK(roll_from_eyes(lm) == Approx(std::atan2(20.0, 80.0) * 180 / M_PI));
}

TEST_CASE("a mirrored photo reads opposite yaw and roll and about the same pitch") {
    // PnP and the shipped SVR (trained on rendered heads only) both; the SVR's pitch is given
    // 5 degrees (its leave-one-head-out pitch error is about 6).
    for (const std::string method : {"pnp", "svr"})
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) {
        INFO(method << " " << path);
        const cv::Mat img = cv::imread(path);
        cv::Mat mirrored;
        cv::flip(img, mirrored, 1);
        const HeadPose a = only_face(img, method).pose, b = only_face(mirrored, method).pose;
        INFO("yaw " << a.yaw << " / " << b.yaw << ", pitch " << a.pitch << " / " << b.pitch << ", roll " << a.roll
                    << " / " << b.roll);
        CHECK(a.yaw * b.yaw < 0);
        CHECK(a.roll * b.roll < 0);
        CHECK(std::abs(a.yaw + b.yaw) < 3.0);
        CHECK(std::abs(a.roll + b.roll) < 2.0);
        CHECK(std::abs(a.pitch - b.pitch) < (method == "pnp" ? 4.0 : 5.0));
    }
}

TEST_CASE("a photo rotated in-plane by +20 degrees reads about 20 degrees more roll") {
    for (const std::string method : {"pnp", "svr"})
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) {
        INFO(method << " " << path);
        const cv::Mat img = cv::imread(path);
        const HeadPose upright = only_face(img, method).pose;
        const HeadPose turned = only_face(rotate_in_plane(img, 20.0), method).pose;
        INFO("roll " << upright.roll << " -> " << turned.roll);
        CHECK(turned.roll - upright.roll == Approx(20.0).margin(2.5));
        CHECK(std::abs(turned.yaw - upright.yaw) < 6.0);
    }
}

TEST_CASE("PnP fitted to the visible points: a covered eye's points are left out, and the roll then comes from the fit") {
    const PnpHeadPose pnp;
    const auto covered = [](std::initializer_list<FaceRegion> regions) {
        Visibility v{};
        for (FaceRegion r : regions) v[std::size_t(r)].visible = 0.1f;
        return v;
    };
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) {
        INFO(path);
        const cv::Mat img = cv::imread(path);
        const FaceObservation face = only_face(img, "pnp");
        const HeadPose all = pnp.estimate(img, face.landmarks, face.box);
        // Nothing covered: the very same fit.
        const HeadPose same = pnp.estimate_visible(img, face.landmarks, face.box, Visibility{});
        CHECK(same.yaw == all.yaw);
        CHECK(same.pitch == all.pitch);
        CHECK(same.roll == all.roll);
        const double d = std::hypot(face.landmarks.shape[45].x - face.landmarks.shape[36].x,
                                    face.landmarks.shape[45].y - face.landmarks.shape[36].y);
        // The right eye covered, its points moved 15% of the eye distance (the points placed
        // under a hand follow it): the full fit changes, the visible one does not.
        FaceLandmarks moved = face.landmarks;
        for (int i = 42; i <= 47; ++i) moved.shape[std::size_t(i)].y += float(0.15 * d);
        moved.derive_from_shape();
        const Visibility eye = covered({FaceRegion::right_eye});
        const HeadPose visible = pnp.estimate_visible(img, face.landmarks, face.box, eye);
        const HeadPose visible_moved = pnp.estimate_visible(img, moved, face.box, eye);
        const HeadPose full_moved = pnp.estimate(img, moved, face.box);
        INFO("full " << all.yaw << " " << all.pitch << " " << all.roll << "; visible " << visible.yaw << " " << visible.pitch
                     << " " << visible.roll << "; moved: visible " << visible_moved.yaw << " " << visible_moved.pitch << " "
                     << visible_moved.roll << ", full " << full_moved.yaw << " " << full_moved.pitch << " " << full_moved.roll);
        CHECK(std::abs(full_moved.pitch - all.pitch) + std::abs(full_moved.roll - all.roll) > 1.0);
        CHECK(std::abs(visible_moved.yaw - visible.yaw) < 0.5);
        CHECK(std::abs(visible_moved.pitch - visible.pitch) < 0.5);
        // The roll from the fitted rotation, not the covered eye line: unmoved by the eye's
        // points, and within a few degrees of the eye line's on the photo's own points.
        CHECK(std::abs(visible_moved.roll - visible.roll) < 0.5);
        CHECK(std::abs(visible.roll - all.roll) < 4.0);
        CHECK(std::abs(visible.pitch - all.pitch) < 4.0);
        // Leaving the right eye out reads 5.6 and 5.7 degrees more yaw on these two photos (the
        // mean face's eye is not this face's): a bias of the person, which trusted_poses takes
        // out per video (the median difference from the full fit on frames with both eyes seen).
        CHECK(visible.yaw - all.yaw > 2.0);
        CHECK(visible.yaw - all.yaw < 8.0);
        // A covered mouth keeps its points (without the mouth corners and the chin the pitch
        // rests on the nose and the eyes alone): the full fit.
        const HeadPose mouth = pnp.estimate_visible(img, face.landmarks, face.box, covered({FaceRegion::mouth}));
        CHECK(mouth.pitch == all.pitch);
        CHECK(mouth.roll == all.roll);
        // The face covered: the full fit.
        const HeadPose face_covered = pnp.estimate_visible(img, face.landmarks, face.box, covered({FaceRegion::face}));
        CHECK(face_covered.yaw == all.yaw);
        CHECK(face_covered.roll == all.roll);
    }
    // The SVR does not leave points out: estimate_visible is its estimate.
    const auto svr = make_head_pose_estimator("svr");
    CHECK_FALSE(svr->uses_visibility());
    CHECK(pnp.uses_visibility());
    const cv::Mat img = cv::imread(slface_test::astronaut());
    const FaceObservation face = only_face(img, "svr");
    const HeadPose a = svr->estimate(img, face.landmarks, face.box);
    const HeadPose b = svr->estimate_visible(img, face.landmarks, face.box, covered({FaceRegion::right_eye}));
    CHECK(a.yaw == b.yaw);
    CHECK(a.pitch == b.pitch);
    CHECK(a.roll == b.roll);
}

TEST_CASE("the estimator factory and the mean-face loader refuse bad input") {
    CHECK(make_head_pose_estimator("pnp")->name() == "pnp");
    try {
        make_head_pose_estimator("magic");
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::invalid_argument);
    }
    const auto dir = slface_test::scratch_dir("headpose");
    const std::string bad = (dir / "bad.txt").string();
    std::ofstream(bad) << "# slface mean face 3D v1\n0 1 2\n";
    for (const std::string& path : {bad, std::string("/nonexistent/mean_face.txt")}) {
        try {
            PnpHeadPose p(path);
            FAIL("no error");
        } catch (const Error& e) {
            CHECK(e.code() == ErrorCode::model);
        }
    }
}
