// The synthetic ground-truth generator (tools/synth): rendered MakeHuman heads at known angles
// are found by the library's detector and give poses of the right sign and size.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include <opencv2/imgcodecs.hpp>

#include <slface/face/face_tracker.hpp>
#include <slface/headpose/head_pose.hpp>
#include <slface/face/landmarks.hpp>

#include "synth.hpp"
#include "test_support.hpp"

namespace {

struct Measured {
    slface::HeadPose pose;
    double face_px = 0;
};

/// Renders MakeHuman at `pose` (640x480, grey background, head ~45% of the height: a face box
/// of about 150 px) and measures it with the library.
std::optional<Measured> measure(const slface_synth::Head& head, double yaw, double pitch, double roll) {
    static const slface::FaceDetector detector;
    static const slface::LandmarkDetector landmarks;
    static const slface::PnpHeadPose pnp;
    const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
    slface_synth::Shot shot;
    shot.pose = {yaw, pitch, roll};
    shot.head_frac = 0.45;
    shot.light.dir = cv::Vec3d(0.2, 0.4, 1.0);
    const cv::Mat img = slface_synth::render_shot(head, cam, shot);
    const auto faces = detector.detect(img);
    if (faces.empty()) {
        const auto path = slface_test::scratch_dir("synth_" + std::to_string(int(yaw)) + "_" + std::to_string(int(pitch)) +
                                                   "_" + std::to_string(int(roll))) / "render.png";
        cv::imwrite(path.string(), img);
        UNSCOPED_INFO("no face found in the render, written to " << path.string());
        return std::nullopt;
    }
    const slface::FaceLandmarks lm = landmarks.detect(img, faces.front().box);
    Measured m;
    m.pose = pnp.estimate(img, lm, faces.front().box);
    m.pose.roll = slface::roll_from_eyes(lm);
    m.face_px = faces.front().box.width;
    return m;
}

const slface_synth::Head& makehuman() {
    static const slface_synth::Head head = slface_synth::load_head("makehuman");
    return head;
}

}  // namespace

TEST_CASE("rotation_w follows the project's angle convention", "[synth]") {
    using slface_synth::rotation_w;
    // W: +x image right, +y image up, +z toward the camera; the nose is +z when frontal.
    const cv::Vec3d nose(0, 0, 1), right_eye_side(1, 0, 0);
    CHECK((rotation_w({30, 0, 0}) * nose)[0] > 0.4);   // yaw > 0: nose to the image's right
    CHECK((rotation_w({0, 20, 0}) * nose)[1] > 0.3);   // pitch > 0: nose up
    CHECK((rotation_w({0, 0, 15}) * right_eye_side)[1] > 0.2);  // roll > 0: right-side eye up
}

TEST_CASE("a frontal MakeHuman render is found and measured frontal", "[synth]") {
    const auto m = measure(makehuman(), 0, 0, 0);
    REQUIRE(m);
    INFO("yaw " << m->pose.yaw << " pitch " << m->pose.pitch << " roll " << m->pose.roll << " face " << m->face_px << " px");
    CHECK(m->face_px > 100);
    CHECK(std::fabs(m->pose.yaw) < 10);
    CHECK(std::fabs(m->pose.pitch) < 12);
    CHECK(std::fabs(m->pose.roll) < 3);
}

TEST_CASE("rendered yaw, pitch and roll have the library's signs", "[synth]") {
    const auto frontal = measure(makehuman(), 0, 0, 0);
    REQUIRE(frontal);
    SECTION("yaw +30 and -30") {
        const auto r = measure(makehuman(), 30, 0, 0);
        const auto l = measure(makehuman(), -30, 0, 0);
        REQUIRE(r);
        REQUIRE(l);
        INFO("yaw at +30: " << r->pose.yaw << ", at -30: " << l->pose.yaw);
        CHECK(r->pose.yaw > 15);
        CHECK(l->pose.yaw < -15);
    }
    SECTION("pitch +20") {
        const auto up = measure(makehuman(), 0, 20, 0);
        REQUIRE(up);
        INFO("pitch at +20: " << up->pose.pitch << ", frontal: " << frontal->pose.pitch);
        CHECK(up->pose.pitch > frontal->pose.pitch + 8);
    }
    SECTION("roll +15") {
        const auto tilt = measure(makehuman(), 0, 0, 15);
        REQUIRE(tilt);
        INFO("roll at +15: " << tilt->pose.roll);
        CHECK(std::fabs(tilt->pose.roll - 15) < 3);
    }
}

TEST_CASE("farturn swings to +-max_yaw and back, slowly", "[synth]") {
    using slface_synth::trajectory;
    const double fps = 25;
    double lo = 0, hi = 0, max_step = 0, prev = 0;
    for (int i = 0; i <= 250; ++i) {
        const auto p = trajectory("farturn", i / fps, 0, 1, 2);
        CHECK(p.pitch == 0);
        CHECK(p.roll == 0);
        lo = std::min(lo, p.yaw);
        hi = std::max(hi, p.yaw);
        if (i) max_step = std::max(max_step, std::fabs(p.yaw - prev));
        prev = p.yaw;
    }
    CHECK(hi == Approx(80).margin(0.1));   // reached at 2.5 s (frame 62.5)
    CHECK(lo == Approx(-80).margin(0.1));  // reached at 7.5 s
    CHECK(std::fabs(prev) < 1e-6);         // back to frontal after 10 s
    CHECK(max_step < 2.1);                 // at most ~2 degrees per frame at 25 fps
    // --max-yaw 75 scales the swing, and the same time gives the same pose (deterministic).
    CHECK(trajectory("farturn", 2.5, 0, 0, 0, 75).yaw == Approx(75));
    CHECK(trajectory("farturn", 1.3, 0, 0, 0).yaw == trajectory("farturn", 1.3, 0, 0, 0).yaw);
    CHECK_THROWS(trajectory("spin", 0, 0, 0, 0));
}

TEST_CASE("slface-synth track --motion farturn writes the video and the truth", "[synth]") {
    const auto dir = slface_test::scratch_dir("synth_farturn");
    const auto q = [](const std::filesystem::path& p) { return "'" + p.string() + "'"; };
    auto r = slface_test::run_program("slface-synth", "track --out " + q(dir) +
                                      " --motion farturn --max-yaw 75 --frames 8 --fps 2 --size 160x120", dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(std::filesystem::exists(dir / "makehuman_farturn.mp4"));
    const std::string truth = slface_test::slurp(dir / "truth.csv");
    // 2 fps: frame 1 is t = 0.5 s, yaw 75 sin(0.1 pi) = 23.176; frame 5 is 2.5 s, +75.
    CHECK(truth.rfind("frame,yaw,pitch,roll\n0,0.000,0.000,0.000\n1,23.176,0.000,0.000\n", 0) == 0);
    CHECK(truth.find("\n5,75.000,0.000,0.000\n") != std::string::npos);
    // --max-yaw belongs to farturn, and out of range is refused, both with a one-line reason.
    r = slface_test::run_program("slface-synth", "track --out " + q(dir) + " --motion turn --max-yaw 75 --frames 2", dir);
    CHECK(r.status == 2);
    CHECK(r.err.find("--max-yaw is for --motion farturn only") != std::string::npos);
    r = slface_test::run_program("slface-synth", "track --out " + q(dir) + " --motion farturn --max-yaw 95 --frames 2", dir);
    CHECK(r.status == 2);
    CHECK(r.err.find("bad --max-yaw") != std::string::npos);
}
