#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>

#include <cmath>

#include "slface/face/face_tracker.hpp"
#include "slface/headpose/head_pose.hpp"
#include "slface/headpose/pose_features.hpp"
#include "slface/research/pose_training.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include "test_support.hpp"

using namespace slface;

namespace {
struct Face {
    cv::Mat image;
    Box box;
    FaceLandmarks lm;
};
Face face_of(const std::string& path) {
    static const LandmarkDetector landmarks;
    Face f;
    f.image = cv::imread(path);
    REQUIRE_FALSE(f.image.empty());
    const auto faces = FaceDetector().detect(f.image);
    REQUIRE_FALSE(faces.empty());
    f.box = faces.front().box;
    f.lm = landmarks.detect(f.image, f.box);
    return f;
}
}  // namespace

TEST_CASE("the adapted skin mask covers the face and not the background, on real photos") {
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) {
        INFO(path);
        const Face f = face_of(path);
        const cv::Mat mask = skin_mask(f.image, f.box, f.lm);
        REQUIRE(mask.size() == cv::Size(int(f.box.width), int(f.box.height)));
        // The middle of the face (cheeks, nose) is skin...
        const cv::Rect centre(mask.cols / 3, mask.rows / 3, mask.cols / 3, mask.rows / 3);
        const double centre_skin = cv::countNonZero(mask(centre)) / double(centre.area());
        CHECK(centre_skin > 0.75);
        // ...and a box of the same size well away from the face mostly is not.
        const Box away{5, 5, f.box.width, f.box.height};
        const cv::Mat other = skin_mask(f.image, away, f.lm);
        CHECK(cv::countNonZero(other) / double(other.total()) < centre_skin - 0.3);
        const SkinFractions k = non_skin_fractions(mask);
        for (double v : {k.left, k.right, k.top, k.bottom}) {
            CHECK(v >= 0.0);
            CHECK(v <= 1.0);
        }
    }
}

TEST_CASE("turning a face shifts the non-skin area to the side it turns from") {
    // A mirrored photo swaps left and right fractions.
    const Face f = face_of(slface_test::grace_hopper());
    cv::Mat mirrored;
    cv::flip(f.image, mirrored, 1);
    const Face g = face_of(slface_test::grace_hopper());
    const SkinFractions a = pose_inputs(f.image, f.lm, f.box).skin;
    const Face m = [&] {
        static const LandmarkDetector landmarks;
        Face r;
        r.image = mirrored;
        r.box = FaceDetector().detect(mirrored).front().box;
        r.lm = landmarks.detect(mirrored, r.box);
        return r;
    }();
    const SkinFractions b = pose_inputs(m.image, m.lm, m.box).skin;
    CHECK(a.left == Approx(b.right).margin(0.08));
    CHECK(a.right == Approx(b.left).margin(0.08));
    (void)g;
}

TEST_CASE("the 16 feature variants have the sizes and contents of Table 1") {
    PoseInputs in;
    for (int i = 0; i < base_point_count; ++i) in.landmarks.base[i] = {float(110 + 10 * i), float(220 + 5 * i)};
    in.box = {100, 200, 100, 100};
    in.image_width = 400;
    in.image_height = 400;
    in.skin = {0.1, 0.3, 0.2, 0.05};
    for (int i = 0; i < 16; ++i) {
        const FeatureVariant v = FeatureVariant::from_index(i);
        CHECK(v.index() == i);
        const int points = v.seven_points ? 7 : 8;
        const int coords = v.single_coordinate ? 1 : 2;
        const int skin = v.skin_areas ? (v.single_coordinate ? 2 : 4) : 0;
        INFO(v.name());
        CHECK(pose_features(in, v, PoseTarget::yaw).size() == std::size_t(points * coords + skin));
        CHECK(pose_features(in, v, PoseTarget::pitch).size() == std::size_t(points * coords + skin));
        const auto with_box = pose_features(in, FeatureVariant::from_index(i, true, false), PoseTarget::yaw);
        CHECK(with_box.size() == std::size_t(points * coords + 4 + skin));
        CHECK(with_box[std::size_t(points * coords)] == Approx(100.0 / 400));  // x0 / image width
    }
    CHECK(FeatureVariant::from_index(0).name() == "8 x x,y");
    CHECK(FeatureVariant::from_index(7).name() == "7 x x',y' + L,R,T,B");
    CHECK(FeatureVariant::from_index(13).name() == "7 x x(y) + L,R(T,B)");
    // Offset normalisation, equations 1-2: x' = x - L + R, y' = y - T + B (box-normalised).
    // (the paper's coordinates: without the roll normalisation, which turns these points)
    const auto raw = pose_features(in, FeatureVariant::from_index(0, false, false), PoseTarget::yaw);
    const auto off = pose_features(in, FeatureVariant::from_index(2, false, false), PoseTarget::yaw);
    CHECK(raw[0] == Approx(0.1));
    CHECK(off[0] == Approx(0.1 - 0.1 + 0.3));
    CHECK(off[1] == Approx(raw[1] - 0.2 + 0.05));
    // Single coordinate: x for yaw, y for pitch, with L,R and T,B respectively.
    const auto yaw_only = pose_features(in, FeatureVariant::from_index(9, false, false), PoseTarget::yaw);
    const auto pitch_only = pose_features(in, FeatureVariant::from_index(9, false, false), PoseTarget::pitch);
    CHECK(yaw_only[0] == Approx(0.1));
    CHECK(pitch_only[0] == Approx(0.2));
    CHECK(yaw_only.back() == Approx(0.3));
    CHECK(pitch_only.back() == Approx(0.05));
    CHECK_THROWS_AS(FeatureVariant::from_index(16), Error);
}

TEST_CASE("roll-normalised features do not change when the face tilts in the image plane") {
    PoseInputs level;
    const float pts[8][2] = {{150, 160}, {135, 140}, {165, 140}, {135, 185}, {165, 185}, {115, 140}, {185, 140}, {150, 165}};
    for (int i = 0; i < 8; ++i) level.landmarks.base[i] = {pts[i][0], pts[i][1]};
    level.box = {100, 100, 100, 100};
    level.image_width = level.image_height = 300;
    PoseInputs tilted = level;
    const double a = 20 * M_PI / 180;  // counter-clockwise as seen, about the box centre
    for (auto& p : tilted.landmarks.base) {
        const double dx = p.x - 150, dy = p.y - 150;
        p = {float(150 + dx * std::cos(a) + dy * std::sin(a)), float(150 - dx * std::sin(a) + dy * std::cos(a))};
    }
    REQUIRE(roll_from_eyes(tilted.landmarks) == Approx(20).margin(0.01));
    const auto f0 = pose_features(level, FeatureVariant::from_index(0), PoseTarget::yaw);
    const auto f1 = pose_features(tilted, FeatureVariant::from_index(0), PoseTarget::yaw);
    REQUIRE(f0.size() == f1.size());
    for (std::size_t i = 0; i < f0.size(); ++i) CHECK(f1[i] == Approx(f0[i]).margin(1e-4));
    // The paper's plain coordinates do change.
    const auto g1 = pose_features(tilted, FeatureVariant::from_index(0, false, false), PoseTarget::yaw);
    double largest_change = 0;
    for (std::size_t i = 0; i < f0.size(); ++i) largest_change = std::max(largest_change, std::abs(g1[i] - f0[i]));
    CHECK(largest_change > 0.1);
}

TEST_CASE("set B fills every pose cell to the fullest one with synthetic samples near the cell's mean") {
    std::vector<PoseSample> a;
    auto add = [&](double yaw, double pitch, int n) {
        for (int i = 0; i < n; ++i) {
            PoseSample s;
            s.identity = "p" + std::to_string(i % 3);
            s.yaw = yaw + (i % 2 ? 1 : -1);
            s.pitch = pitch;
            for (int k = 0; k < base_point_count; ++k) s.inputs.landmarks.base[k] = {float(yaw + k + i * 0.1), float(pitch + k)};
            s.inputs.box = {10, 10, 100, 100};
            s.inputs.image_width = s.inputs.image_height = 300;
            a.push_back(s);
        }
    };
    add(0, 0, 10);
    add(30, 15, 3);
    add(-45, -30, 1);
    const auto b = balance_set_b(a, 7);
    CHECK(b.size() == 30);
    std::map<std::pair<double, double>, int> count;
    for (const auto& s : b) count[{nearest_grid_value(s.yaw, yaw_grid()), nearest_grid_value(s.pitch, pitch_grid())}]++;
    for (const auto& c : count) CHECK(c.second == 10);
    for (const auto& s : b)
        if (s.synthetic && s.yaw == 30) {
            // r in [-0.75, 0.75] times the cell's deviation around its mean
            CHECK(s.inputs.landmarks.base[0].x >= 30 - 1.0f);
            CHECK(s.inputs.landmarks.base[0].x <= 30 + 1.0f);
        }
}

TEST_CASE("the Pointing'04 reader takes identity, tilt and pan from the file names") {
    const auto dir = slface_test::scratch_dir("pointing04");
    std::filesystem::create_directories(dir / "Person01");
    std::filesystem::copy_file(slface_test::grace_hopper(), dir / "Person01" / "personne01146-30+45.jpg");
    std::filesystem::copy_file(slface_test::grace_hopper(), dir / "Person01" / "personne01100+15-30.jpg");
    std::filesystem::copy_file(slface_test::grace_hopper(), dir / "Person01" / "notes.jpg");  // not the layout: ignored
    const FaceDetector detector;
    const LandmarkDetector landmarks;
    PoseLoadStats st;
    auto samples = load_pointing04(dir.string(), detector, landmarks, false, &st);
    CHECK(st.images == 2);
    REQUIRE(samples.size() == 2);
    std::sort(samples.begin(), samples.end(), [](const PoseSample& a, const PoseSample& b) { return a.yaw < b.yaw; });
    CHECK(samples[0].identity == "01");
    CHECK(samples[0].pitch == 15);
    CHECK(samples[0].yaw == -30);
    CHECK(samples[1].pitch == -30);
    CHECK(samples[1].yaw == 45);
    CHECK(load_pointing04(dir.string(), detector, landmarks, true).front().yaw * samples[0].yaw < 0);
    CHECK_THROWS_AS(load_pointing04((dir / "missing").string(), detector, landmarks), Error);
}
