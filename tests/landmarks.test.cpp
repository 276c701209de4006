#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <optional>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../src/face/shape_regressor.hpp"
#include "slface/core/video_reader.hpp"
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

// ---------------------------------------------------------------- our cascade against dlib's

namespace {
using slface::detail::DlibShapePredictor;
using slface::detail::ShapeRect;
using slface::detail::ShapeRegressor;
using slface::detail::Simd;

ShapeRegressor& regressor() {
    static ShapeRegressor r(LandmarkDetector::default_model_path());
    return r;
}
const DlibShapePredictor& dlib_predictor() {
    static const DlibShapePredictor p(LandmarkDetector::default_model_path());
    return p;
}

// As LandmarkDetector::detect turns a Box into dlib's rectangle.
ShapeRect rect_of(const Box& b) {
    return {long(b.x + 0.5f), long(b.y + 0.5f), long(b.x + b.width - 0.5f), long(b.y + b.height - 0.5f)};
}

// The box itself, and the same box pushed partly (and once wholly) out of the image on every
// side, doubled about its centre, and shrunk to a quarter.
std::vector<ShapeRect> boxes_around(const ShapeRect& r, long cols, long rows) {
    const long w = r.right - r.left + 1, h = r.bottom - r.top + 1;
    const auto moved = [&](long dx, long dy) { return ShapeRect{r.left + dx, r.top + dy, r.right + dx, r.bottom + dy}; };
    return {r,
            moved(-r.left - w / 2, 0),
            moved(cols - r.left - w / 2, 0),
            moved(0, -r.top - h / 3),
            moved(0, rows - r.top - (2 * h) / 3),
            moved(-r.left - w / 3, -r.top - h / 3),
            moved(cols + 10 - r.left, 0),
            {r.left - w / 2, r.top - h / 2, r.right + w / 2, r.bottom + h / 2},
            {r.left + 3 * w / 8, r.top + 3 * h / 8, r.left + 5 * w / 8, r.top + 5 * h / 8}};
}

struct Comparison {
    std::size_t calls = 0, differ_from_dlib = 0, leaves_differ = 0, generic_differs_from_avx2 = 0;
};

// dlib's points and leaves (the leaf each of the 7500 trees chose: a different feature pixel
// value anywhere would most likely show there) against ours, on both kernels; and the
// unrounded coordinates of the two kernels against each other, to the bit.
void compare_on(const cv::Mat& gray, const ShapeRect& rect, Comparison& c) {
    std::vector<long> want, got;
    std::vector<unsigned long> want_leaves, leaves;
    std::vector<double> generic, avx2;
    dlib_predictor().predict_points(gray, rect, want, &want_leaves);
    regressor().use_simd(Simd::generic);
    regressor().predict(gray, rect, generic, &leaves);
    regressor().predict_points(gray, rect, got);
    ++c.calls;
    c.differ_from_dlib += got != want;
    c.leaves_differ += leaves != want_leaves;
    if (slface::detail::simd_supported(Simd::avx2)) {
        regressor().use_simd(Simd::avx2);
        regressor().predict(gray, rect, avx2, &leaves);
        regressor().predict_points(gray, rect, got);
        c.differ_from_dlib += got != want;
        c.leaves_differ += leaves != want_leaves;
        c.generic_differs_from_avx2 += avx2 != generic;  // exact equality of the doubles
    }
}

// Tracks the face through `video` as the pipeline does and, on every `step`-th frame, compares
// on the tracked box and its variants (boxes_around).
void compare_on_video(const std::string& video, int step, Comparison& c) {
    VideoReader reader(slface_test::media(video));
    FaceTracker tracker;
    DecodedFrame frame;
    while (reader.read(frame)) {
        std::optional<TrackedFace> face = tracker.next(frame.gray);
        if (face && face->source != TrackSource::profile && !tracker.update(detector().detect(frame.gray, face->box))) {
            face = tracker.next(frame.gray);
            if (face && face->source != TrackSource::profile) tracker.update(detector().detect(frame.gray, face->box));
        }
        if (frame.index % step != 0) continue;
        const ShapeRect box = face ? rect_of(face->box) : ShapeRect{frame.gray.cols / 4, frame.gray.rows / 4,
                                                                   frame.gray.cols / 2, frame.gray.rows / 2};
        for (const ShapeRect& r : boxes_around(box, frame.gray.cols, frame.gray.rows)) compare_on(frame.gray, r, c);
    }
}
}  // namespace

TEST_CASE("our shape predictor gives dlib's points to the pixel, on the generic and the AVX2 kernels") {
    Comparison c;
    compare_on_video("franck.mp4", 10, c);
    compare_on_video("cap13_edit2.mp4", 10, c);
    // A photo, whole and as a view into a larger image (a row stride wider than the row).
    const cv::Mat photo = cv::imread(slface_test::grace_hopper(), cv::IMREAD_GRAYSCALE);
    const auto faces = FaceDetector().detect(photo);
    REQUIRE_FALSE(faces.empty());
    cv::Mat wide(photo.rows, photo.cols + 37, CV_8UC1, cv::Scalar(0));
    photo.copyTo(wide(cv::Rect(0, 0, photo.cols, photo.rows)));
    for (const cv::Mat& img : {photo, wide(cv::Rect(0, 0, photo.cols, photo.rows))})
        for (const ShapeRect& r : boxes_around(rect_of(faces.front().box), img.cols, img.rows)) compare_on(img, r, c);
    INFO("calls " << c.calls << ", AVX2 " << (slface::detail::simd_supported(Simd::avx2) ? "yes" : "no (not compared)"));
    CHECK(c.calls > 1000);
    CHECK(c.differ_from_dlib == 0);
    CHECK(c.leaves_differ == 0);
    CHECK(c.generic_differs_from_avx2 == 0);
    regressor().use_simd(slface::detail::default_simd());
}

TEST_CASE("LandmarkDetector::detect is dlib's shape predictor, on grey and BGR") {
    const cv::Mat bgr = cv::imread(slface_test::media("franck_02159.jpg"));
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    const auto faces = FaceDetector().detect(gray);
    REQUIRE_FALSE(faces.empty());
    std::vector<long> want;
    dlib_predictor().predict_points(gray, rect_of(faces.front().box), want);
    for (const cv::Mat& img : {gray, bgr}) {
        const FaceLandmarks lm = detector().detect(img, faces.front().box);
        for (int i = 0; i < shape_point_count; ++i) {
            CHECK(lm.shape[i].x == float(want[2 * i]));
            CHECK(lm.shape[i].y == float(want[2 * i + 1]));
        }
    }
}

TEST_CASE("a truncated shape-predictor file is a model error") {
    const auto dir = slface_test::scratch_dir("landmarks");
    const std::string cut = (dir / "cut.dat").string();
    {
        std::ifstream in(LandmarkDetector::default_model_path(), std::ios::binary);
        std::vector<char> head(1 << 20);
        in.read(head.data(), std::streamsize(head.size()));
        std::ofstream(cut, std::ios::binary).write(head.data(), in.gcount());
    }
    try {
        LandmarkDetector truncated(cut);
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::model);
    }
}

// A shape predictor of another size than dlib's 68 points (5 points: 10 floats, not a multiple
// of the 8 an AVX2 register holds; 21 trees and 30 pixels per level, neither a multiple of 4 or
// 8; trees 3 deep), written in dlib's serialisation format, so that the kernels' general paths
// and their tails are compared with dlib too.
namespace {
struct DlibWriter {  // dlib/serialize.h: integers as a size byte (| 0x80 when negative) and the
                     // bytes, little end first; a float as mantissa * 2^exponent, two integers
    std::ofstream out;
    void integer(long long v) {
        unsigned char buf[9];
        unsigned char size = 0;
        unsigned long long u = v < 0 ? 0ull - (unsigned long long)v : (unsigned long long)v;
        do buf[++size] = static_cast<unsigned char>(u & 0xff);
        while ((u >>= 8) != 0);
        buf[0] = static_cast<unsigned char>(size | (v < 0 ? 0x80 : 0));
        out.write(reinterpret_cast<const char*>(buf), size + 1);
    }
    void real(float f) {
        int e = 0;
        const float m = std::frexp(f, &e);  // f = m * 2^e exactly, |m| in [0.5, 1)
        integer((long long)std::ldexp(m, 24));
        integer(f == 0.0f ? 0 : e - 24);
    }
    void column(const std::vector<float>& v) {  // a dlib::matrix<float,0,1>
        integer(-(long long)v.size());
        integer(-1);
        for (float f : v) real(f);
    }
};

std::string write_small_predictor(const std::string& path) {
    cv::RNG rng(12345);
    const int parts = 5, levels = 4, trees = 21, depth = 3, pixels = 30;
    const int splits = (1 << depth) - 1;
    DlibWriter w{std::ofstream(path, std::ios::binary)};
    w.integer(1);  // version
    std::vector<float> initial;
    for (const float v : {0.3f, 0.35f, 0.7f, 0.35f, 0.5f, 0.55f, 0.35f, 0.75f, 0.65f, 0.75f}) initial.push_back(v);
    w.column(initial);
    w.integer(levels);
    for (int l = 0; l < levels; ++l) {
        w.integer(trees);
        for (int t = 0; t < trees; ++t) {
            w.integer(splits);
            for (int s = 0; s < splits; ++s) {
                w.integer(rng.uniform(0, pixels));
                w.integer(rng.uniform(0, pixels));
                w.real(rng.uniform(-60.0f, 60.0f));
            }
            w.integer(splits + 1);
            for (int leaf = 0; leaf <= splits; ++leaf) {
                std::vector<float> delta;
                for (int k = 0; k < 2 * parts; ++k) delta.push_back(rng.uniform(-0.01f, 0.01f));
                w.column(delta);
            }
        }
    }
    w.integer(levels);
    for (int l = 0; l < levels; ++l) {
        w.integer(pixels);
        for (int i = 0; i < pixels; ++i) w.integer(rng.uniform(0, parts));
    }
    w.integer(levels);
    for (int l = 0; l < levels; ++l) {
        w.integer(pixels);
        for (int i = 0; i < 2 * pixels; ++i) w.real(rng.uniform(-0.3f, 0.3f));
    }
    return path;
}
}  // namespace

TEST_CASE("a 5-point cascade of odd sizes gives dlib's points too (the kernels' general paths)") {
    const std::string path = write_small_predictor((slface_test::scratch_dir("landmarks") / "small.dat").string());
    const DlibShapePredictor reference(path);
    ShapeRegressor ours(path);
    REQUIRE(ours.num_parts() == 5);
    const cv::Mat photo = cv::imread(slface_test::grace_hopper(), cv::IMREAD_GRAYSCALE);
    std::vector<long> want, got;
    std::vector<unsigned long> want_leaves, leaves;
    std::vector<double> generic, avx2;
    std::size_t calls = 0, differ = 0, simd_differ = 0, distinct = 0;
    std::vector<unsigned long> previous;
    for (long x = -100; x < photo.cols; x += 37)
        for (long y = -100; y < photo.rows; y += 41) {
            const ShapeRect r{x, y, x + 150 + x % 50, y + 170 + y % 30};
            reference.predict_points(photo, r, want, &want_leaves);
            distinct += want_leaves != previous;  // (the cascade does take other paths)
            previous = want_leaves;
            ours.use_simd(Simd::generic);
            ours.predict(photo, r, generic, &leaves);
            ours.predict_points(photo, r, got);
            ++calls;
            differ += got != want || leaves != want_leaves;
            if (slface::detail::simd_supported(Simd::avx2)) {
                ours.use_simd(Simd::avx2);
                ours.predict(photo, r, avx2, &leaves);
                ours.predict_points(photo, r, got);
                differ += got != want || leaves != want_leaves;
                simd_differ += avx2 != generic;
            }
        }
    INFO("calls " << calls);
    CHECK(calls > 100);
    CHECK(distinct > calls / 2);
    CHECK(differ == 0);
    CHECK(simd_differ == 0);
}

// test_landmarks "[.bench]": time per call of dlib's predictor and ours (generic, AVX2) on the
// same tracked boxes of franck.mp4 (every 5th frame), each over all the boxes in frame order (as
// in a video, where a call finds in the cache much of what the previous frame's call read), the
// three in turn, three rounds in rotated order; CPU time (the machine may be shared), and wall
// time beside it. A measurement, not a test: hidden, and it checks nothing.
TEST_CASE("shape predictor time per call: dlib's against ours", "[.bench]") {
    std::vector<std::pair<cv::Mat, ShapeRect>> boxes;
    {
        VideoReader reader(slface_test::media("franck.mp4"));
        FaceTracker tracker;
        DecodedFrame frame;
        while (reader.read(frame)) {
            const std::optional<TrackedFace> face = tracker.next(frame.gray);
            if (!face || face->source == TrackSource::profile) continue;
            tracker.update(detector().detect(frame.gray, face->box));
            if (frame.index % 5 == 0) boxes.emplace_back(frame.gray.clone(), rect_of(face->box));
        }
    }
    using clock = std::chrono::steady_clock;
    double seconds[3] = {0, 0, 0}, cpu[3] = {0, 0, 0};
    const bool avx2 = slface::detail::simd_supported(Simd::avx2);
    std::vector<long> xy;
    for (int round = 0; round < 3; ++round)
        for (int j = 0; j < 3; ++j) {
            const int k = (round + j) % 3;
            if (k == 2 && !avx2) continue;
            if (k > 0) regressor().use_simd(k == 1 ? Simd::generic : Simd::avx2);
            const auto t0 = clock::now();
            const std::clock_t c0 = std::clock();  // (the reader's thread has ended: this thread's time)
            for (const auto& [gray, rect] : boxes) {
                if (k == 0) dlib_predictor().predict_points(gray, rect, xy);
                else regressor().predict_points(gray, rect, xy);
            }
            cpu[k] += double(std::clock() - c0) / CLOCKS_PER_SEC;
            seconds[k] += std::chrono::duration<double>(clock::now() - t0).count();
        }
    const double calls = 3.0 * double(boxes.size());
    std::printf("shape predictor, %zu boxes x 3 rounds, CPU (wall) us per call:\n", boxes.size());
    const char* names[3] = {"dlib", "ours, generic", "ours, AVX2"};
    for (int k = 0; k < 3; ++k) {
        if (k == 2 && !avx2) {
            std::printf("  %-14s not on this CPU\n", names[k]);
            continue;
        }
        std::printf("  %-14s %7.1f (%7.1f)  %.2fx dlib's CPU time\n", names[k], 1e6 * cpu[k] / calls,
                    1e6 * seconds[k] / calls, cpu[0] / cpu[k]);
    }
    regressor().use_simd(slface::detail::default_simd());
}
