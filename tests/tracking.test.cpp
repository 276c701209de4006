#include <catch2/catch.hpp>

#include <atomic>
#include <exception>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "../src/core/image.hpp"
#include "../src/face/frontal_search.hpp"
#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/face/profile_detector.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {
const LandmarkDetector& landmarks() {
    static const LandmarkDetector d;
    return d;
}

// One frame through the tracker as VideoAnalyzer does it (no 68 points on a profile box).
std::optional<TrackedFace> track_frame(FaceTracker& tracker, const cv::Mat& frame) {
    auto face = tracker.next(frame);
    if (face && face->source != TrackSource::profile && !tracker.update(landmarks().detect(frame, face->box))) {
        face = tracker.next(frame);
        if (face && face->source != TrackSource::profile) tracker.update(landmarks().detect(frame, face->box));
    }
    return face;
}

// A hand-sized skin-coloured blob over `box`: an ellipse a third larger than the face, lit from
// one side (a shading gradient) with fine skin-like noise, so that it has the texture of a hand
// and not that of a flat card.
void cover_face(cv::Mat& frame, const Box& box, int seed) {
    const cv::Point2f c = {box.centre().x, box.centre().y};
    const cv::Size axes(int(box.width * 0.7), int(box.height * 0.75));
    cv::Mat mask(frame.size(), CV_8U, cv::Scalar(0));
    cv::ellipse(mask, c, axes, 0, 0, 360, cv::Scalar(255), cv::FILLED);
    cv::Mat blob(frame.size(), CV_8UC3);
    for (int y = 0; y < blob.rows; ++y)
        for (int x = 0; x < blob.cols; ++x) {
            const double shade = 0.75 + 0.5 * (x - c.x + box.width) / (3.0 * box.width);
            blob.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(120 * shade), cv::saturate_cast<uchar>(150 * shade),
                                                 cv::saturate_cast<uchar>(205 * shade));
        }
    cv::Mat noise(frame.size(), CV_8UC3);
    cv::RNG rng(std::uint64_t(seed) + 1);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(6));
    cv::add(blob, noise, blob);
    cv::GaussianBlur(blob, blob, cv::Size(3, 3), 0);
    blob.copyTo(frame, mask);
}

// The first `count` frames of a video.
std::vector<cv::Mat> read_frames(const std::string& name, int count) {
    cv::VideoCapture cap(slface_test::media(name));
    REQUIRE(cap.isOpened());
    std::vector<cv::Mat> frames;
    cv::Mat f;
    while (int(frames.size()) < count && cap.read(f)) frames.push_back(f.clone());
    REQUIRE(int(frames.size()) == count);
    return frames;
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

namespace {
// A SplitRunner with a real second thread, counting the shares it ran.
struct ThreadSplit {
    std::atomic<int> shares{0};
    SplitRunner runner() {
        return [this](const std::function<void()>& theirs, const std::function<void()>& mine) {
            std::exception_ptr error;
            std::thread other([&] {
                try {
                    theirs();
                } catch (...) {
                    error = std::current_exception();
                }
            });
            mine();
            other.join();
            ++shares;
            if (error) std::rethrow_exception(error);
        };
    }
};

void require_same(const std::vector<FaceDetection>& a, const std::vector<FaceDetection>& b) {
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        CHECK(a[i].score == b[i].score);
        CHECK(a[i].box.x == b[i].box.x);
        CHECK(a[i].box.y == b[i].box.y);
        CHECK(a[i].box.width == b[i].box.width);
        CHECK(a[i].box.height == b[i].box.height);
    }
}
}  // namespace

TEST_CASE("the detector's search shared level by level with another thread and filtered by the AVX2 kernel finds exactly what dlib's detector finds") {
    // The AVX2 kernel runs for dlib's frontal filters (all separable) where the CPU has AVX2.
    CHECK(detail::frontal_filters_separable());
    const detail::Simd fast = detail::simd_supported(detail::Simd::avx2) ? detail::Simd::avx2 : detail::Simd::generic;
    ThreadSplit split;
    const SplitRunner runner = split.runner();
    std::vector<cv::Mat> images;
    for (const std::string& path : {slface_test::astronaut(), slface_test::grace_hopper()}) images.push_back(cv::imread(path, cv::IMREAD_GRAYSCALE));
    for (const char* name : {"franck.mp4", "cap13_edit2.mp4"}) {
        cv::VideoCapture cap(slface_test::media(name));
        REQUIRE(cap.isOpened());
        cv::Mat frame, gray;
        for (int i = 0; cap.read(frame); ++i)
            if (i % 97 == 0) {
                cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
                images.push_back(gray.clone());
            }
    }
    REQUIRE(images.size() >= 55);
    const FaceDetector detector;
    long found = 0, none = 0;
    for (const cv::Mat& img : images) {
        // The whole image, and regions around its faces scaled as detect_in scales them
        // (faces of about 90 px in a region 1.6 times their size), and off the faces.
        std::vector<cv::Mat> searched{img};
        for (const auto& f : detector.detect(img))
            for (double grow : {1.3, 1.6, 2.2}) {
                const cv::Rect r = cv::Rect(int(f.box.centre().x - grow * f.box.width / 2), int(f.box.centre().y - grow * f.box.height / 2),
                                            int(grow * f.box.width), int(grow * f.box.height)) &
                                   cv::Rect(0, 0, img.cols, img.rows);
                cv::Mat region;
                const double scale = 1.6 * 90.0 / std::min(r.width, r.height);
                cv::resize(img(r), region, cv::Size(), scale, scale, scale > 1.0 ? cv::INTER_LINEAR : cv::INTER_AREA);
                searched.push_back(region);
            }
        searched.push_back(img(cv::Rect(0, 0, img.cols / 3, img.rows / 3)).clone());
        for (const cv::Mat& s : searched) {
            const auto reference = detail::dlib_frontal_detections(s);
            (reference.empty() ? none : found) += 1;
            // Both kernels of the separable filters: AVX2 (where the CPU has it) and dlib's.
            require_same(detail::frontal_search(s, runner, fast), reference);
            require_same(detail::frontal_search(s, SplitRunner(), fast), reference);
            require_same(detail::frontal_search(s, SplitRunner(), detail::Simd::generic), reference);
        }
    }
    CHECK(found >= 150);  // faces in the regions and frames, none in the corners mostly
    CHECK(none >= 40);
    CHECK(split.shares >= long(found + none));
}

TEST_CASE("shrink_area is INTER_AREA below a 16-fold shrink, and close to it beyond") {
    // A real face, as large as in a 1920x1080 frame and as small as in a 360x288 one.
    const cv::Mat photo = detail::to_gray(cv::imread(slface_test::grace_hopper()));
    REQUIRE(!photo.empty());
    const cv::Size patch(24, 24);
    // Normalised cross-correlation of two images, as the tracker compares its face patches.
    const auto correlation = [](const cv::Mat& a, const cv::Mat& b) {
        cv::Mat fa, fb;
        a.convertTo(fa, CV_64F);
        b.convertTo(fb, CV_64F);
        cv::Scalar ma, sa, mb, sb;
        cv::meanStdDev(fa, ma, sa);
        cv::meanStdDev(fb, mb, sb);
        return (fa - ma[0]).dot(fb - mb[0]) / (double(fa.total()) * sa[0] * sb[0]);
    };
    int halved = 0;
    for (const cv::Size face : {cv::Size(150, 110), cv::Size(383, 500), cv::Size(384, 384), cv::Size(800, 590),
                                cv::Size(1900, 1070), cv::Size(397, 1201)}) {
        INFO(face.width << "x" << face.height);
        cv::Mat image, area;
        cv::resize(photo, image, face, 0, 0, cv::INTER_LINEAR);
        cv::resize(image, area, patch, 0, 0, cv::INTER_AREA);
        const cv::Mat shrunk = detail::shrink_area(image, patch);
        REQUIRE(shrunk.size() == patch);
        REQUIRE(shrunk.type() == CV_8U);
        // The halvings shrink_area takes, and the pixels they keep.
        cv::Size kept = face;
        int halvings = 0;
        const auto factor = [&] { return std::min(kept.width / patch.width, kept.height / patch.height); };
        if (factor() >= 16)
            for (; factor() >= 8; ++halvings) kept = {kept.width / 2, kept.height / 2};
        if (halvings == 0) {
            CHECK(cv::norm(shrunk, area, cv::NORM_INF) == 0);  // the very same call
            continue;
        }
        // Against INTER_AREA of the same pixels: rounding, and the edge pixels of each halving
        // weighted as a whole.
        cv::Mat same;
        cv::resize(image(cv::Rect(0, 0, kept.width << halvings, kept.height << halvings)), same, patch, 0, 0, cv::INTER_AREA);
        CHECK(cv::norm(shrunk, same, cv::NORM_INF) <= 8);
        CHECK(cv::norm(shrunk, same, cv::NORM_L1) / double(patch.area()) < 0.75);
        // Against INTER_AREA of the whole image the halvings leave a few columns and rows out,
        // as a box placed a pixel or two smaller would: to the tracker's comparison of patches
        // (a change is a correlation under 0.6) the same patch.
        CHECK(correlation(shrunk, area) > 0.995);
        ++halved;
    }
    CHECK(halved == 4);
    // halve: 2x2 averages, the odd last column and row left out; colour as grey.
    cv::Mat colour;
    cv::resize(cv::imread(slface_test::grace_hopper()), colour, cv::Size(301, 201));
    const cv::Mat half = detail::halve(colour);
    REQUIRE(half.size() == cv::Size(150, 100));
    REQUIRE(half.type() == CV_8UC3);
    for (const cv::Point p : {cv::Point(0, 0), cv::Point(149, 99), cv::Point(77, 31)})
        for (int c = 0; c < 3; ++c) {
            int sum = 0;
            for (int dy = 0; dy < 2; ++dy)
                for (int dx = 0; dx < 2; ++dx) sum += colour.at<cv::Vec3b>(2 * p.y + dy, 2 * p.x + dx)[c];
            CHECK(std::abs(4 * int(half.at<cv::Vec3b>(p)[c]) - sum) <= 2);
        }
    CHECK_THROWS_AS(detail::halve(cv::Mat(1, 5, CV_8U)), Error);
    CHECK_THROWS_AS(detail::shrink_area(cv::Mat(), patch), Error);
    CHECK_THROWS_AS(detail::shrink_area(photo, cv::Size(0, 5)), Error);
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

TEST_CASE("a hand over the whole face for 40 frames: the box is held in place, and the face is back within 5 frames") {
    // cap13_edit2.mp4, clean: the face's box in every frame (the reference).
    const int start = 60, covered = 40, after = 30;
    const std::vector<cv::Mat> clean = read_frames("cap13_edit2.mp4", start + covered + after);
    std::vector<Box> reference;
    {
        FaceTracker tracker;
        for (const auto& f : clean) {
            const auto face = track_frame(tracker, f);
            REQUIRE(face);
            reference.push_back(face->box);
        }
    }
    // Again with a hand-like blob over the face (where the clean pass saw it) for 40 frames.
    FaceTracker tracker;
    std::optional<Box> before;
    int held = 0, back_at = -1;
    for (int i = 0; i < int(clean.size()); ++i) {
        cv::Mat frame = clean[std::size_t(i)].clone();
        const bool hand = i >= start && i < start + covered;
        if (hand) cover_face(frame, reference[std::size_t(i)], i);
        const auto face = track_frame(tracker, frame);
        INFO("frame " << i);
        REQUIRE(face);
        if (i == start - 1) before = face->box;
        if (hand) {
            // Never lost, never moved by the points placed under the hand.
            held += face->source == TrackSource::held;
            CHECK(iou(face->box, *before) > 0.8);
        } else if (i >= start + covered && back_at < 0 && face->source != TrackSource::held &&
                   iou(face->box, reference[std::size_t(i)]) > 0.6) {
            back_at = i - (start + covered);
        }
    }
    CHECK(held >= covered - 3);  // the first frame or two may still follow the points
    CHECK(back_at >= 0);
    CHECK(back_at < 5);
    CHECK(tracker.region_detections() < long(clean.size()));
}

TEST_CASE("during a hold the tracker never jumps to a second face elsewhere in the frame") {
    const int start = 40, covered = 45;
    const std::vector<cv::Mat> clean = read_frames("franck.mp4", start + covered + 20);
    std::vector<Box> reference;
    {
        FaceTracker tracker;
        for (const auto& f : clean) {
            const auto face = track_frame(tracker, f);
            REQUIRE(face);
            reference.push_back(face->box);
        }
    }
    // A second real face (a photo) pasted away from the signer while the signer is covered.
    cv::Mat other = cv::imread(slface_test::grace_hopper());
    REQUIRE(!other.empty());
    const Box& signer = reference[std::size_t(start)];
    const double k = 0.9 * signer.height / other.rows;
    cv::resize(other, other, cv::Size(), k, k);
    const int frame_w = clean.front().cols;
    const int ox = signer.centre().x < frame_w / 2.0 ? frame_w - other.cols - 5 : 5;
    const cv::Rect paste(ox, clean.front().rows - other.rows - 5, other.cols, other.rows);
    REQUIRE(iou(Box{float(paste.x), float(paste.y), float(paste.width), float(paste.height)}, signer) == 0.0);
    {
        const auto photo_faces = FaceDetector().detect(other);
        REQUIRE(photo_faces.size() == 1);  // the pasted face is one the detector finds
    }
    FaceTracker tracker;
    for (int i = 0; i < int(clean.size()); ++i) {
        cv::Mat frame = clean[std::size_t(i)].clone();
        if (i >= start && i < start + covered) {
            cover_face(frame, reference[std::size_t(i)], i);
            other(cv::Rect(0, 0, paste.width, paste.height)).copyTo(frame(paste));
        }
        const auto face = track_frame(tracker, frame);
        INFO("frame " << i);
        REQUIRE(face);
        CHECK(iou(face->box, reference[std::size_t(i)]) > 0.3);  // on the signer, never on the photo
    }
}

TEST_CASE("a hold ends after max_hold frames without a confirmation") {
    const int start = 30;
    const std::vector<cv::Mat> clean = read_frames("franck.mp4", start + 30);
    TrackerOptions options;
    options.max_hold = 10;
    FaceTracker tracker(options);
    Box box;
    for (int i = 0; i < start; ++i) box = track_frame(tracker, clean[std::size_t(i)])->box;
    int reported = 0, held = 0;
    for (int i = start; i < int(clean.size()); ++i) {
        cv::Mat frame = clean[std::size_t(i)].clone();
        cover_face(frame, box, i);
        const auto face = track_frame(tracker, frame);
        reported += face.has_value();
        held += face && face->source == TrackSource::held;
    }
    CHECK(held >= 5);
    CHECK(held <= options.max_hold);
    CHECK(reported <= options.max_hold + 2);
}

TEST_CASE("a visibility hint with a covered region keeps the points from moving the box") {
    const std::vector<cv::Mat> frames = read_frames("franck.mp4", 12);
    FaceTracker tracker;
    for (int i = 0; i < 10; ++i) track_frame(tracker, frames[std::size_t(i)]);
    auto face = tracker.next(frames[10]);
    REQUIRE(face);
    // Points placed 12 px off the box (as if dragged by a hand): with the mouth reported
    // covered, the next box does not follow them.
    FaceLandmarks lm = landmarks().detect(frames[10], face->box);
    for (auto& p : lm.shape) p.x += 12;
    Visibility vis;
    vis[int(FaceRegion::mouth)].visible = 0.1f;
    REQUIRE(tracker.update(lm, vis));
    const auto again = tracker.next(frames[11]);
    REQUIRE(again);
    CHECK(std::abs(again->box.x - face->box.x) < 6);
}

TEST_CASE("the profile detector: none in a blank image, a clear error for a missing cascade") {
    const ProfileDetector profiles;
    CHECK(profiles.detect(cv::Mat(300, 400, CV_8UC3, cv::Scalar(128, 128, 128))).empty());
    CHECK_THROWS_AS(ProfileDetector("/nonexistent/profile.xml"), Error);
    CHECK_THROWS_AS(FaceTracker(TrackerOptions{96, 8, true, 720, 0.0, 50, "/nonexistent/profile.xml"}), Error);
    CHECK_NOTHROW(FaceTracker(TrackerOptions{96, 8, true, 720, 0.0, 50, "none"}));
}
