#include <catch2/catch.hpp>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {
const LandmarkDetector& detector() {
    static const LandmarkDetector d;  // loading takes a second: once per program
    return d;
}
FaceLandmarks landmarks_of(const std::string& path) {
    const cv::Mat img = cv::imread(path);
    REQUIRE_FALSE(img.empty());
    const auto faces = FaceDetector().detect(img);
    REQUIRE_FALSE(faces.empty());
    return detector().detect(img, faces.front().box);
}
}  // namespace

TEST_CASE("the 8 base and 22 extended points are where their documented order says, on real photos") {
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper(),
                                    slface_test::media("franck_02159.jpg")}) {
        INFO(path);
        const FaceLandmarks lm = landmarks_of(path);
        const auto& b = lm.base;
        const auto& e = lm.extended;
        // Base: outer corners outside inner ones, left of right, mouth below the eyes, nose between.
        CHECK(b[base_left_eye_outer].x < b[base_left_eye_inner].x);
        CHECK(b[base_left_eye_inner].x < b[base_right_eye_inner].x);
        CHECK(b[base_right_eye_inner].x < b[base_right_eye_outer].x);
        CHECK(b[base_mouth_left].x < b[base_mouth_right].x);
        CHECK(b[base_nose].y > b[base_left_eye_inner].y);
        CHECK(b[base_nose].y < b[base_mouth_left].y);
        const Box bounds = lm.shape_bounds();
        CHECK(b[base_face_centre].x > bounds.x);
        CHECK(b[base_face_centre].x < bounds.x + bounds.width);
        // Extended: brows run left to right and sit above their eyes.
        for (int brow : {ext_left_brow, ext_right_brow})
            for (int i = 0; i < 4; ++i) CHECK(e[brow + i].x < e[brow + i + 1].x);
        // (Per point only against the lower lid: with the head tilted, an outer brow end can sit
        // lower than the middle of the upper lid; on average the brow is above it.)
        for (int side : {0, 1}) {
            const int brow = side ? ext_right_brow : ext_left_brow, eye = side ? ext_right_eye : ext_left_eye;
            float mean_y = 0;
            for (int i = 0; i < 5; ++i) {
                mean_y += e[brow + i].y / 5;
                CHECK(e[brow + i].y < e[eye + 3].y);
            }
            CHECK(mean_y < e[eye + 2].y);
        }
        CHECK(e[ext_left_brow + 4].x < e[ext_right_brow + 0].x);
        for (int eye : {ext_left_eye, ext_right_eye}) {
            CHECK(e[eye + 0].x < e[eye + 1].x);  // e1 left corner, e2 right corner
            CHECK(e[eye + 2].y < e[eye + 3].y);  // e3 upper lid above e4 lower lid
            CHECK(e[eye + 2].x > e[eye + 0].x);
            CHECK(e[eye + 2].x < e[eye + 1].x);
        }
        CHECK(e[ext_mouth + 0].x < e[ext_mouth + 1].x);
        CHECK(e[ext_mouth + 2].y < e[ext_mouth + 3].y);
        CHECK(e[ext_mouth + 2].y > b[base_nose].y);
    }
}

TEST_CASE("derive_from_shape maps dlib's indices as documented") {
    FaceLandmarks lm;
    for (int i = 0; i < shape_point_count; ++i) lm.shape[i] = {float(i), float(100 + i)};
    lm.derive_from_shape();
    CHECK(lm.base[base_left_eye_inner].x == 39);
    CHECK(lm.base[base_right_eye_inner].x == 42);
    CHECK(lm.base[base_mouth_left].x == 48);
    CHECK(lm.base[base_mouth_right].x == 54);
    CHECK(lm.base[base_left_eye_outer].x == 36);
    CHECK(lm.base[base_right_eye_outer].x == 45);
    CHECK(lm.base[base_nose].x == 30);
    CHECK(lm.base[base_face_centre].x == Approx(42.0));  // mean of 17..67
    CHECK(lm.extended[ext_left_brow].x == 17);
    CHECK(lm.extended[ext_right_brow + 4].x == 26);
    CHECK(lm.extended[ext_left_eye + 2].x == Approx(37.5));
    CHECK(lm.extended[ext_right_eye + 3].x == Approx(46.5));
    CHECK(lm.extended[ext_mouth + 2].x == 51);
    CHECK(lm.extended[ext_mouth + 3].x == 57);
}

TEST_CASE("a missing or wrong shape-predictor file is a model error") {
    try {
        LandmarkDetector missing("/nonexistent/shape_predictor.dat");
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::model);
        CHECK(std::string(e.what()).find("/nonexistent/shape_predictor.dat") != std::string::npos);
    }
    const auto dir = slface_test::scratch_dir("landmarks");
    const std::string bogus = (dir / "bogus.dat").string();
    std::ofstream(bogus) << "this is not a dlib model\n";
    try {
        LandmarkDetector wrong(bogus);
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::model);
    }
}

TEST_CASE("landmark detection refuses an empty image") {
    CHECK_THROWS_AS(detector().detect(cv::Mat(), Box{0, 0, 10, 10}), Error);
}
