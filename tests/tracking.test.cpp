#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {
const LandmarkDetector& landmarks() {
    static const LandmarkDetector d;
    return d;
}

// One frame through the tracker as VideoAnalyzer does it.
std::optional<TrackedFace> track_frame(FaceTracker& tracker, const cv::Mat& frame) {
    auto face = tracker.next(frame);
    if (face && !tracker.update(landmarks().detect(frame, face->box))) {
        face = tracker.next(frame);
        if (face) tracker.update(landmarks().detect(frame, face->box));
    }
    return face;
}
}  // namespace

TEST_CASE("the HOG detector finds the faces of real photos and none in a blank image") {
    const FaceDetector detector;
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) {
        INFO(path);
        const cv::Mat img = cv::imread(path);
        const auto faces = detector.detect(img);
        REQUIRE(faces.size() >= 1);
        const Box& b = faces.front().box;
        CHECK(b.width > 60);
        CHECK(b.x >= -b.width * 0.2);
        CHECK(b.x + b.width <= img.cols + b.width * 0.2);
        // The face is found again within a region around it, and not in a region away from it.
        const Box around{b.x - b.width / 2, b.y - b.height / 2, b.width * 2, b.height * 2};
        const auto again = detector.detect_in(img, around);
        REQUIRE(again.size() == 1);
        CHECK(iou(again.front().box, b) > 0.5);
    }
    CHECK(detector.detect(cv::Mat(300, 400, CV_8UC3, cv::Scalar(128, 128, 128))).empty());
    CHECK(detector.detect_in(cv::imread(slface_test::astronaut()), Box{400, 400, 100, 100}).empty());
    CHECK_THROWS_AS(detector.detect(cv::Mat()), Error);
}

TEST_CASE("pick_signer prefers the largest, most central face") {
    const std::vector<FaceDetection> faces{{{10, 10, 50, 50}, 1.0}, {{300, 200, 100, 100}, 0.5},
                                           {{700, 10, 100, 100}, 2.0}};
    const auto pick = pick_signer(faces, 800, 600);
    REQUIRE(pick);
    CHECK(pick->box.x == 300);
    CHECK_FALSE(pick_signer({}, 800, 600));
}

TEST_CASE("in video the tracker follows the face with few detector runs, and loses and re-finds it") {
    cv::VideoCapture cap(slface_test::media("franck.mp4"));
    REQUIRE(cap.isOpened());
    FaceTracker tracker;
    cv::Mat frame;
    std::optional<Box> previous;
    int found = 0, frames = 0;
    while (frames < 120 && cap.read(frame)) {
        ++frames;
        const auto face = track_frame(tracker, frame);
        if (!face) continue;
        ++found;
        if (previous) CHECK(iou(*previous, face->box) > 0.6);  // no jumps between frames
        previous = face->box;
    }
    CHECK(found == frames);
    // Far fewer detector runs than frames: the full-frame one only to start and at its interval.
    CHECK(tracker.full_detections() <= 1 + frames / TrackerOptions{}.redetect_interval + 2);
    CHECK(tracker.region_detections() <= frames / 3);

    // A blank stretch (a cut, a hand over the whole view): the face is reported gone quickly...
    const cv::Mat blank(frame.size(), frame.type(), cv::Scalar(90, 90, 90));
    int reported_on_blank = 0;
    for (int i = 0; i < 10; ++i) reported_on_blank += track_frame(tracker, blank).has_value();
    CHECK(reported_on_blank <= 1);
    // ...and found again when it is back.
    int refound = 0;
    for (int i = 0; i < 10 && cap.read(frame); ++i) refound += track_frame(tracker, frame).has_value();
    CHECK(refound == 10);
}

TEST_CASE("with two faces the tracker stays on the one it started with") {
    // Two real faces side by side: the signer (larger, started on) and a bystander.
    cv::Mat signer = cv::imread(slface_test::astronaut());
    cv::Mat other = cv::imread(slface_test::grace_hopper());
    cv::resize(other, other, cv::Size(), 0.6, 0.6);
    cv::Mat canvas(700, 1300, CV_8UC3, cv::Scalar(40, 40, 40));
    signer.copyTo(canvas(cv::Rect(20, 20, signer.cols, signer.rows)));
    FaceTracker tracker;
    const auto first = track_frame(tracker, canvas);
    REQUIRE(first);
    // Now the bystander appears; the tracker must not switch to them, even at full re-detection.
    other.copyTo(canvas(cv::Rect(700, 40, other.cols, other.rows)));
    for (int i = 0; i < 60; ++i) {
        const auto face = track_frame(tracker, canvas);
        REQUIRE(face);
        CHECK(face->box.x < 520);
    }
}
