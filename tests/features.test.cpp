// Geometric facial features (paper eqs 9-20), the per-video baseline and the PCA: on dlib's
// landmarks of real photos and of cap13_edit2.mp4, and pure maths where the property is one.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "slface/face/face_tracker.hpp"
#include "slface/features/features.hpp"
#include "slface/face/landmarks.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

const LandmarkDetector& detector() {
    static const LandmarkDetector d;
    return d;
}

const FaceDetector& face_detector() {
    static const FaceDetector d;
    return d;
}

std::optional<Box> face_in(const cv::Mat& img) {
    const auto signer = pick_signer(face_detector().detect(img), img.cols, img.rows);
    if (!signer) return std::nullopt;
    return signer->box;
}

std::optional<FaceLandmarks> landmarks_in(const cv::Mat& img) {
    const auto box = face_in(img);
    if (!box) return std::nullopt;
    return detector().detect(img, *box);
}

FacialFeatures features_of(const cv::Mat& img) {
    const auto lm = landmarks_in(img);
    REQUIRE(lm);
    return compute_facial_features(*lm);
}

// The same face box in the resized or the flipped image (the detector is not what is tested;
// its box would differ between the two images and dlib's shape with it).
Box scaled(const Box& b, float k) { return {b.x * k, b.y * k, b.width * k, b.height * k}; }
Box flipped_box(const Box& b, int width) { return {float(width) - b.x - b.width, b.y, b.width, b.height}; }

std::vector<std::string> stills() {
    return {slface_test::astronaut(), slface_test::grace_hopper(), slface_test::media("franck_02159.jpg"),
            slface_test::media("franck_03909.jpg")};
}

// Tolerance for comparing one feature across two landmark fits of the same face: dlib's points
// move by a pixel or so between fits (measured on these photos: up to 0.06 on distances, 0.12
// on a brow slope between the photo and its x2 pixel-replicated copy), which is a few percent
// of these quantities; a feature left in pixels would change by 100%.
double tolerance(int f) {
    if (f == feat_brow_area || f == feat_brow_area + feat_side1_offset) return 0.12;  // an area: errors add up
    if (f == feat_brow_slope || f == feat_brow_slope + feat_side1_offset) return 0.15;
    if (f == feat_mouth_aspect) return 0.6;     // w / h, h small
    if (f == feat_mouth_lip_ratio) return 0.25; // h1 / h2
    if (f == feat_eye_openness || f == feat_eye_openness + 1) return 0.05;
    return 0.075;
}

// The 22 points of the mirror image (x -> width - x), in ExtendedPoint order.
std::array<Point2, ext_point_count> mirrored(const std::array<Point2, ext_point_count>& p, float width) {
    auto m = [&](int i) { return Point2{width - p[std::size_t(i)].x, p[std::size_t(i)].y}; };
    std::array<Point2, ext_point_count> q{};
    for (int i = 0; i < 5; ++i) {
        q[std::size_t(ext_left_brow + i)] = m(ext_right_brow + 4 - i);
        q[std::size_t(ext_right_brow + i)] = m(ext_left_brow + 4 - i);
    }
    for (int side = 0; side < 2; ++side) {
        const int to = side ? ext_right_eye : ext_left_eye, from = side ? ext_left_eye : ext_right_eye;
        q[std::size_t(to + 0)] = m(from + 1);
        q[std::size_t(to + 1)] = m(from + 0);
        q[std::size_t(to + 2)] = m(from + 2);
        q[std::size_t(to + 3)] = m(from + 3);
    }
    q[ext_mouth + 0] = m(ext_mouth + 1);
    q[ext_mouth + 1] = m(ext_mouth + 0);
    q[ext_mouth + 2] = m(ext_mouth + 2);
    q[ext_mouth + 3] = m(ext_mouth + 3);
    return q;
}

// Feature f of the mirror image corresponds to feature swap_side(f) of the original.
int swap_side(int f) {
    if (f >= 1 && f <= 5) return f + feat_side1_offset;
    if (f >= 6 && f <= 10) return f - feat_side1_offset;
    if (f == feat_eye_openness) return f + 1;
    if (f == feat_eye_openness + 1) return f - 1;
    return f;
}

}  // namespace

TEST_CASE("features are measured and plausible on real faces", "[features]") {
    for (const auto& path : stills()) {
        INFO(path);
        const FacialFeatures f = features_of(cv::imread(path));
        for (int i = 0; i < facial_feature_count; ++i) {
            INFO(feature_name(i));
            CHECK(f.measured[std::size_t(i)]);
        }
        // Brow above the eye by a fraction of the inter-ocular distance, eyes open (dlib),
        // mouth about as wide as 0.7-1.2 eye distances.
        for (int side : {0, 1}) {
            CHECK(f.value[std::size_t(feat_brow_height + side * feat_side1_offset)] > 0.2);
            CHECK(f.value[std::size_t(feat_brow_height + side * feat_side1_offset)] < 0.8);
            CHECK(f.value[std::size_t(feat_eye_openness + side)] > 0.15);
            CHECK(f.value[std::size_t(feat_eye_openness + side)] < 0.6);
        }
        CHECK(f.value[feat_mouth_width] > 0.6);
        CHECK(f.value[feat_mouth_width] < 1.3);
        CHECK(f.value[feat_brow_distance] > 0.2);
        CHECK(f.value[feat_brow_distance] < 1.0);
        for (FacialElement e : {FacialElement::eyebrow, FacialElement::eye, FacialElement::vertical_mouth,
                                FacialElement::horizontal_mouth}) {
            const auto v = element_features(f, e);
            REQUIRE(v);
            CHECK(v->size() == element_feature_indices(e).size());
        }
    }
}

TEST_CASE("features do not depend on the image size (photo resized x2)", "[features]") {
    for (const auto& path : stills()) {
        INFO(path);
        const cv::Mat img = cv::imread(path);
        // Pixel replication: the same picture at twice the size. (A smoothing interpolation
        // changes what dlib sees: with cubic interpolation its eye openness on Grace Hopper
        // moves from 0.24 to 0.32, a change of the landmarks, not of the features.)
        cv::Mat big;
        cv::resize(img, big, cv::Size(), 2.0, 2.0, cv::INTER_NEAREST);
        const auto box = face_in(img);
        REQUIRE(box);
        const FaceLandmarks la = detector().detect(img, *box), lb = detector().detect(big, scaled(*box, 2.0f));
        const FacialFeatures a = compute_facial_features(la.extended), b = compute_facial_features(lb.extended);
        for (int i = 0; i < facial_feature_count; ++i) {
            INFO(feature_name(i) << ": " << a.value[std::size_t(i)] << " vs x2 " << b.value[std::size_t(i)]);
            CHECK(std::abs(a.value[std::size_t(i)] - b.value[std::size_t(i)]) <= tolerance(i));
        }
        // Not trivially so: the mouth's pixel width doubles.
        const double wa = std::hypot(la.extended[18].x - la.extended[19].x, la.extended[18].y - la.extended[19].y);
        const double wb = std::hypot(lb.extended[18].x - lb.extended[19].x, lb.extended[18].y - lb.extended[19].y);
        CHECK(wb / wa == Approx(2.0).epsilon(0.05));
    }
}

TEST_CASE("mirroring swaps the sides and nothing else", "[features]") {
    SECTION("exactly, on mirrored points") {
        const auto lm = landmarks_in(cv::imread(slface_test::astronaut()));
        REQUIRE(lm);
        const FacialFeatures a = compute_facial_features(lm->extended);
        const FacialFeatures b = compute_facial_features(mirrored(lm->extended, 512.0f));
        for (int i = 0; i < facial_feature_count; ++i) {
            INFO(feature_name(i));
            CHECK(b.value[std::size_t(i)] == Approx(a.value[std::size_t(swap_side(i))]).margin(1e-5));
        }
        // The two sides of this face differ, so the swap is a real test.
        CHECK(std::abs(a.value[feat_brow_slope] - a.value[feat_brow_slope + feat_side1_offset]) > 0.02);
    }
    SECTION("on dlib's landmarks of flipped photos") {
        for (const auto& path : stills()) {
            INFO(path);
            const cv::Mat img = cv::imread(path);
            cv::Mat flipped;
            cv::flip(img, flipped, 1);
            const auto box = face_in(img);
            REQUIRE(box);
            const FacialFeatures a = compute_facial_features(detector().detect(img, *box).extended);
            const FacialFeatures b = compute_facial_features(detector().detect(flipped, flipped_box(*box, img.cols)).extended);
            for (int i = 0; i < facial_feature_count; ++i) {
                INFO(feature_name(i) << ": flipped " << b.value[std::size_t(i)] << " vs original "
                                     << feature_name(swap_side(i)) << " " << a.value[std::size_t(swap_side(i))]);
                CHECK(std::abs(b.value[std::size_t(i)] - a.value[std::size_t(swap_side(i))]) <= tolerance(i) * 1.5);
            }
        }
    }
}

TEST_CASE("eye openness tells closed from open eyes in cap13_edit2", "[features][video]") {
    // Frames chosen by looking at a contact sheet of the eyes (dlib landmarks, every 6th
    // frame): lids down at 100-112, eyes wide open at 72-84, ordinary open at 150-200.
    const std::vector<int> closed = {100, 102, 105, 108, 110, 112};
    const std::vector<int> open = {72, 76, 80, 84, 150, 175, 200};
    cv::VideoCapture cap(slface_test::media("cap13_edit2.mp4"));
    REQUIRE(cap.isOpened());
    std::map<int, double> openness;
    cv::Mat frame;
    for (int i = 0; i <= 200 && cap.read(frame); ++i) {
        if (std::find(closed.begin(), closed.end(), i) == closed.end() && std::find(open.begin(), open.end(), i) == open.end())
            continue;
        const auto lm = landmarks_in(frame);
        REQUIRE(lm);
        const FacialFeatures f = compute_facial_features(lm->extended);
        openness[i] = (f.value[feat_eye_openness] + f.value[feat_eye_openness + 1]) / 2.0;
    }
    double max_closed = 0, min_open = 1;
    for (int i : closed) max_closed = std::max(max_closed, openness.at(i));
    for (int i : open) min_open = std::min(min_open, openness.at(i));
    INFO("closed at most " << max_closed << ", open at least " << min_open);
    CHECK(max_closed < 0.23);
    CHECK(min_open > 0.25);
    CHECK(min_open - max_closed > 0.03);
}

TEST_CASE("unmeasured parts leave their features unmeasured", "[features]") {
    const auto lm = landmarks_in(cv::imread(slface_test::grace_hopper()));
    REQUIRE(lm);
    MeasuredParts parts;
    parts.mouth = false;
    FacialFeatures f = compute_facial_features(lm->extended, parts);
    CHECK_FALSE(f.element_measured(FacialElement::vertical_mouth));
    CHECK_FALSE(f.element_measured(FacialElement::horizontal_mouth));
    CHECK(f.element_measured(FacialElement::eye));
    CHECK(f.element_measured(FacialElement::eyebrow));  // the face slope falls back to the eye line
    CHECK_FALSE(element_features(f, FacialElement::vertical_mouth));
    parts = MeasuredParts{};
    parts.left_eye = false;
    f = compute_facial_features(lm->extended, parts);
    CHECK_FALSE(f.measured[feat_eye_openness]);
    CHECK(f.measured[feat_eye_openness + 1]);
    CHECK_FALSE(f.measured[feat_brow_distance]);  // no face scale without both eyes
    CHECK(f.measured[feat_mouth_upper]);          // a ratio needs no face scale
    CHECK_FALSE(f.element_measured(FacialElement::eye));
    f = compute_facial_features(lm->extended, MeasuredParts::none());
    for (bool m : f.measured) CHECK_FALSE(m);
    // Degenerate points: all at one place.
    std::array<Point2, ext_point_count> same{};
    f = compute_facial_features(same);
    for (bool m : f.measured) CHECK_FALSE(m);
    CHECK_FALSE(FacialFeatures{}.element_measured(FacialElement::eye));
}

TEST_CASE("the baseline divides the scaled features by the first frames' mean or the median", "[features]") {
    // Five frames whose o^B1 (side 0) is 1..5, o^Mw 2, and eye openness 0.3 (not scaled).
    std::vector<FacialFeatures> seq;
    for (int i = 0; i < 8; ++i) {
        FacialFeatures f;
        f.measured.fill(true);
        f.value.fill(0.5);
        f.value[feat_brow_inner_eye] = double(i + 1);
        f.value[feat_mouth_width] = 2.0;
        f.value[feat_eye_openness] = 0.3;
        seq.push_back(f);
    }
    seq[1].measured[feat_brow_inner_eye] = false;  // skipped: the mean takes frames 0, 2, 3, 4, 5
    const FeatureBaseline mean5 = FeatureBaseline::compute(seq, {BaselineMethod::first_frames_mean, 5});
    CHECK(mean5.divisor(feat_brow_inner_eye) == Approx((1 + 3 + 4 + 5 + 6) / 5.0));
    CHECK(mean5.divisor(feat_mouth_width) == Approx(2.0));
    CHECK(mean5.divisor(feat_eye_openness) == 1.0);
    const FacialFeatures applied = mean5.apply(seq[7]);
    CHECK(applied.value[feat_brow_inner_eye] == Approx(8.0 / 3.8));
    CHECK(applied.value[feat_mouth_width] == Approx(1.0));
    CHECK(applied.value[feat_eye_openness] == Approx(0.3));
    CHECK_FALSE(mean5.apply(seq[1]).measured[feat_brow_inner_eye]);

    const FeatureBaseline med = FeatureBaseline::compute(seq, {BaselineMethod::median, 0});
    CHECK(med.divisor(feat_brow_inner_eye) == Approx(5.0));  // median of 1,3,4,5,6,7,8
    const FeatureBaseline med3 = FeatureBaseline::compute(seq, {BaselineMethod::median, 3});
    CHECK(med3.divisor(feat_brow_inner_eye) == Approx(2.0));  // frames 0..2, frame 1 unmeasured: 1, 3

    // No measured frame: the feature has no reference and is unmeasured after apply.
    for (auto& f : seq) f.measured[feat_mouth_width] = false;
    const FeatureBaseline none = FeatureBaseline::compute(seq, {});
    CHECK_FALSE(none.defined(feat_mouth_width));
    FacialFeatures x = seq[0];
    x.measured[feat_mouth_width] = true;
    CHECK_FALSE(none.apply(x).measured[feat_mouth_width]);
    CHECK_FALSE(none.apply(x).element_measured(FacialElement::horizontal_mouth));
    CHECK(FeatureBaseline::compute({}, {}).defined(feat_eye_openness));
    CHECK_FALSE(FeatureBaseline::compute({}, {}).defined(feat_brow_inner_eye));
    CHECK(FeatureBaseline::compute(seq, {BaselineMethod::none, 5}).divisor(feat_brow_inner_eye) == 1.0);
    CHECK_THROWS_AS(FeatureBaseline::compute(seq, {BaselineMethod::first_frames_mean, 0}), Error);
}

TEST_CASE("the baseline makes real brow distances relative to the video's start", "[features][video]") {
    cv::VideoCapture cap(slface_test::media("franck.mp4"));
    std::vector<FacialFeatures> seq;
    cv::Mat frame;
    FaceTracker tracker;
    for (int i = 0; i < 40 && cap.read(frame); ++i) {
        const auto t = tracker.next(frame);
        if (!t) {
            seq.push_back({});
            continue;
        }
        const auto lm = detector().detect(frame, t->box);
        tracker.update(lm);
        seq.push_back(compute_facial_features(lm.extended));
    }
    const FeatureBaseline b = FeatureBaseline::compute(seq, {});
    double mean_first = 0;
    int n = 0;
    for (const auto& f : seq) {
        const FacialFeatures s = b.apply(f);
        if (s.measured[feat_brow_height] && n < 5) {
            mean_first += s.value[feat_brow_height];
            ++n;
        }
    }
    REQUIRE(n == 5);
    CHECK(mean_first / 5 == Approx(1.0).margin(1e-9));
    CHECK(b.divisor(feat_brow_height) > 0.2);
}

TEST_CASE("PCA is orthonormal, ordered, and reconstructs", "[features][pca]") {
    std::mt19937 rng(3);
    std::normal_distribution<double> n01;
    std::vector<std::vector<double>> X;
    for (int i = 0; i < 300; ++i) {
        const double a = 3.0 * n01(rng), b = 1.0 * n01(rng), c = 0.1 * n01(rng);
        X.push_back({a + b, a - b + 5.0 + 0.05 * n01(rng), 2.0 * c - 1.0, a + c});
    }
    for (bool standardise : {false, true})
        for (bool whiten : {false, true}) {
            INFO("standardise " << standardise << " whiten " << whiten);
            const Pca full = Pca::fit(X, 4, standardise, whiten);
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j) {
                    const auto ci = full.component(i), cj = full.component(j);
                    double dot = 0;
                    for (int k = 0; k < 4; ++k) dot += ci[std::size_t(k)] * cj[std::size_t(k)];
                    CHECK(dot == Approx(i == j ? 1.0 : 0.0).margin(1e-9));
                }
            for (int k = 0; k + 1 < 4; ++k) CHECK(full.eigenvalues()[std::size_t(k)] >= full.eigenvalues()[std::size_t(k + 1)]);
            for (const auto& x : {X[0], X[17], X[299]}) {
                const auto back = full.inverse_transform(full.transform(x));
                for (int k = 0; k < 4; ++k) CHECK(back[std::size_t(k)] == Approx(x[std::size_t(k)]).margin(1e-9));
            }
            // Outputs are centred; whitened ones have unit variance.
            std::vector<double> mean(4, 0.0), var(4, 0.0);
            for (const auto& x : X) {
                const auto y = full.transform(x);
                for (int k = 0; k < 4; ++k) mean[std::size_t(k)] += y[std::size_t(k)] / 300.0;
            }
            for (const auto& x : X) {
                const auto y = full.transform(x);
                for (int k = 0; k < 4; ++k) var[std::size_t(k)] += std::pow(y[std::size_t(k)] - mean[std::size_t(k)], 2) / 300.0;
            }
            for (int k = 0; k < 4; ++k) {
                CHECK(mean[std::size_t(k)] == Approx(0.0).margin(1e-9));
                if (whiten) CHECK(var[std::size_t(k)] == Approx(1.0).epsilon(1e-6));
                else CHECK(var[std::size_t(k)] == Approx(full.eigenvalues()[std::size_t(k)]).epsilon(1e-6));
            }
        }
    // Two components keep the two large directions: the error is the small third one.
    const Pca two = Pca::fit(X, 2, false, false);
    double err = 0;
    for (const auto& x : X) {
        const auto back = two.inverse_transform(two.transform(x));
        for (int k = 0; k < 4; ++k) err += std::pow(back[std::size_t(k)] - x[std::size_t(k)], 2) / 300.0;
    }
    // c (0, 0, 2, 1) outside the span of (1, 1, 0, 1) and (1, -1, 0, 0): 0.01 x (5 - 1/3).
    CHECK(err == Approx(0.0467).margin(0.015));
    // Save and load give identical outputs.
    std::stringstream s;
    two.save(s);
    const Pca loaded = Pca::load(s);
    CHECK(loaded.transform(X[5]) == two.transform(X[5]));
    std::stringstream bad("pca v2 4 2 standardise 0 whiten 0");
    CHECK_THROWS_AS(Pca::load(bad), Error);
    CHECK_THROWS_AS(Pca::fit({}, 1), Error);
    CHECK_THROWS_AS(Pca::fit(X, 5), Error);
    CHECK_THROWS_AS(Pca::fit({{1.0, 2.0}, {1.0}}, 1), Error);
    CHECK_THROWS_AS(two.transform({1.0}), Error);
    // One sample, or a constant feature: defined, no NaN.
    const Pca one = Pca::fit({{1.0, 2.0, 3.0}}, 2, true, true);
    for (double v : one.transform({1.0, 2.0, 3.0})) CHECK(v == Approx(0.0).margin(1e-9));
}

TEST_CASE("the eye-scaling baseline divides the openness by the signer's usual opening", "[features]") {
    const FacialFeatures f = features_of(cv::imread(slface_test::astronaut()));
    std::vector<FacialFeatures> frames(5, f);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        frames[i].value[feat_eye_openness] *= 0.8 + 0.1 * double(i);  // 0.8 .. 1.2 of the photo's
        frames[i].value[feat_eye_openness + 1] *= 0.8 + 0.1 * double(i);
    }
    BaselineOptions o{BaselineMethod::median, 0, false};
    const FeatureBaseline plain = FeatureBaseline::compute(frames, o);
    CHECK(plain.divisor(feat_eye_openness) == 1.0);
    o.scale_eyes = true;
    const FeatureBaseline eyes = FeatureBaseline::compute(frames, o);
    CHECK(eyes.divisor(feat_eye_openness) == Approx(f.value[feat_eye_openness]));
    const FacialFeatures scaled = eyes.apply(frames[0]);
    CHECK(scaled.value[feat_eye_openness] == Approx(0.8));
    CHECK(scaled.value[feat_eye_openness + 1] == Approx(0.8));
    // The mouth-opening features are never scaled.
    CHECK(scaled.value[feat_mouth_inner_gap] == Approx(frames[0].value[feat_mouth_inner_gap]));
    CHECK(scaled.measured[feat_mouth_inner_gap]);
}
