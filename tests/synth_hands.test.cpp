// slface-synth hands (tools/synth/hands.hpp): the region polygons, the covered fraction, the
// rendered hand's size and mask, and the plan of the episodes.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgproc.hpp>

#include "hands.hpp"

using namespace slface_synth;

namespace {

const Head& left_hand() {
    static const Head hand = load_hand();
    return hand;
}

/// The covered fraction counted independently: pixel centres inside (or on) the polygon by
/// cv::pointPolygonTest.
double covered_by_test(const cv::Mat& alpha, const std::vector<cv::Point2f>& poly) {
    double sum = 0;
    long n = 0;
    for (int y = 0; y < alpha.rows; ++y)
        for (int x = 0; x < alpha.cols; ++x)
            if (cv::pointPolygonTest(poly, cv::Point2f(float(x), float(y)), false) >= 0) {
                sum += alpha.at<float>(y, x);
                ++n;
            }
    return n ? sum / double(n) : 0;
}

/// A simple frontal face's 68 points in the iBUG 300-W layout (face width 2 s, brows at
/// -0.45 s, eyes at -0.25 s, mouth at +0.45 s, chin at +1.0 s from c).
Landmarks68 synthetic_face(cv::Point2f c, float s) {
    Landmarks68 p;
    for (int i = 0; i <= 16; ++i) {  // jaw, image-left to image-right through the chin
        const double a = M_PI * (1.0 - i / 16.0);
        p[size_t(i)] = c + s * cv::Point2f(float(std::cos(a)), float(-0.2 + 1.2 * std::sin(a)));
    }
    for (int i = 0; i < 5; ++i) {
        const float lift = i == 2 ? 0.05f : 0.0f;
        p[size_t(17 + i)] = c + s * cv::Point2f(-0.75f + 0.12f * float(i), -0.45f - lift);
        p[size_t(22 + i)] = c + s * cv::Point2f(0.27f + 0.12f * float(i), -0.45f - lift);
    }
    for (int i = 27; i <= 30; ++i) p[size_t(i)] = c + s * cv::Point2f(0, -0.3f + 0.1f * float(i - 27));
    for (int i = 31; i <= 35; ++i) p[size_t(i)] = c + s * cv::Point2f(0.05f * float(i - 33), 0.1f);
    const float ex[6] = {-0.6f, -0.5f, -0.4f, -0.3f, -0.4f, -0.5f}, ey[6] = {0, -0.06f, -0.06f, 0, 0.06f, 0.06f};
    for (int i = 0; i < 6; ++i) {
        p[size_t(36 + i)] = c + s * cv::Point2f(ex[i], -0.25f + ey[i]);
        p[size_t(42 + i)] = c + s * cv::Point2f(ex[i] + 0.9f, -0.25f + ey[i]);
    }
    for (int i = 0; i < 12; ++i) {
        const double a = 2 * M_PI * i / 12.0;
        p[size_t(48 + i)] = c + s * cv::Point2f(float(-0.3 * std::cos(a)), float(0.45 - 0.1 * std::sin(a)));
    }
    for (int i = 0; i < 8; ++i) p[size_t(60 + i)] = c + s * cv::Point2f(float(-0.2 + 0.05 * i), 0.45f);
    return p;
}

}  // namespace

TEST_CASE("covered_fraction is the mean coverage inside the polygon", "[hands]") {
    cv::Mat alpha = cv::Mat::zeros(100, 100, CV_32F);
    alpha(cv::Rect(0, 0, 50, 100)).setTo(1.0f);  // the left half covered
    const std::vector<cv::Point2f> square = {{20, 20}, {79, 20}, {79, 79}, {20, 79}};
    CHECK(covered_fraction(alpha, square) == Approx(0.5).margin(0.01));
    const std::vector<cv::Point2f> left = {{5, 5}, {40, 5}, {40, 90}, {5, 90}};
    CHECK(covered_fraction(alpha, left) == Approx(1.0));
    const std::vector<cv::Point2f> right = {{60, 5}, {95, 5}, {95, 90}};
    CHECK(covered_fraction(alpha, right) == 0.0);
    const std::vector<cv::Point2f> outside = {{200, 200}, {300, 200}, {300, 300}};
    CHECK(covered_fraction(alpha, outside) == 0.0);
    CHECK(covered_fraction(alpha, {{1, 1}, {2, 2}}) == 0.0);  // not a polygon
}

TEST_CASE("the region polygons follow the 68 points", "[hands]") {
    const Landmarks68 p = synthetic_face({200, 200}, 100);
    const RegionPolygons r = region_polygons(p);
    REQUIRE(r[0].size() == 12);  // outer lips 48..59
    CHECK(r[0][0] == p[48]);
    CHECK(r[1].size() == 6);
    CHECK(r[1][0] == p[36]);
    CHECK(r[2][0] == p[42]);
    REQUIRE(r[3].size() == 10);  // the brow points, then the same moved 35% toward the eye's centre
    cv::Point2f eye(0, 0);
    for (int i = 36; i <= 41; ++i) eye += p[size_t(i)] / 6.0f;
    CHECK(r[3][0] == p[17]);
    CHECK(r[3][5].x == Approx(p[21].x + 0.35 * (eye.x - p[21].x)).margin(1e-3));
    CHECK(r[3][5].y == Approx(p[21].y + 0.35 * (eye.y - p[21].y)).margin(1e-3));
    CHECK(r[3][9].y == Approx(p[17].y + 0.35 * (eye.y - p[17].y)).margin(1e-3));
    CHECK(r[4][0] == p[22]);
    // face: the convex hull of 0..26 holds every other region's points
    for (int k = 0; k < 5; ++k)
        for (const auto& q : r[size_t(k)]) CHECK(cv::pointPolygonTest(r[5], q, false) >= 0);
}

TEST_CASE("the rendered hand has the asked size, an exact mask and the right coverage", "[hands]") {
    const Head& hand = left_hand();
    CHECK(hand.height == Approx(0.18).margin(0.02));  // wrist to middle fingertip, MakeHuman's metres
    CHECK(hand.mesh.tri.size() > 1000);
    HandPlacement where;
    where.anchor_px = {160, 170};
    where.anchor = {0, 0};  // the palm's centre
    where.angle_deg = 0;    // fingers up, palm toward the camera
    where.length_px = 100;
    const HandLayer layer = draw_hand(hand, where, cv::Size(320, 240), cv::Vec3f(120, 140, 190));
    double lo = 0, hi = 0;
    cv::minMaxLoc(layer.alpha, &lo, &hi);
    CHECK(lo >= 0);
    CHECK(hi <= 1.0001);
    // The fingertips are 0.65 hand lengths above the palm's centre (0.35 from the wrist).
    int top = -1;
    for (int y = 0; y < layer.alpha.rows && top < 0; ++y)
        if (cv::countNonZero(layer.alpha.row(y) > 0.5f) > 0) top = y;
    CHECK(top == Approx(170 - 65).margin(6));
    // The palm is covered, the corner of the picture is not.
    CHECK(layer.alpha.at<float>(170, 160) > 0.99f);
    CHECK(layer.alpha.at<float>(5, 5) == 0.0f);
    // Coverage of a polygon over the hand's edge, against an independent count.
    const std::vector<cv::Point2f> poly = {{120, 100}, {200, 110}, {210, 180}, {150, 200}, {110, 160}};
    const double cov = covered_fraction(layer.alpha, poly);
    CHECK(cov > 0.2);
    CHECK(cov < 0.95);
    CHECK(cov == Approx(covered_by_test(layer.alpha, poly)).margin(0.02));
    // The colour is premultiplied: the composite over black is the colour itself.
    cv::Mat black = cv::Mat::zeros(240, 320, CV_8UC3);
    composite(black, layer);
    const cv::Vec3b palm = black.at<cv::Vec3b>(170, 160);
    CHECK(std::abs(int(palm[2]) - 190) < 40);  // tinted toward the skin colour asked (red channel)
    // The mirrored hand (a right hand) is the same shape mirrored.
    const Head right = mirror_hand(hand);
    float lx = 0, rx = 0;
    for (const auto& q : hand.mesh.pos) lx = std::max(lx, q[0]);
    for (const auto& q : right.mesh.pos) rx = std::min(rx, q[0]);
    CHECK(rx == Approx(-lx));
}

TEST_CASE("the episodes are spaced, cycled and deterministic", "[hands]") {
    const double fps = 24;
    const auto eps = plan_episodes(1500, fps, 1);
    REQUIRE(eps.size() >= 18);
    std::map<HandKind, int> count;
    CHECK(eps.front().first >= long(2 * fps));  // a clean lead
    CHECK(eps.front().kind == HandKind::left_eye);  // seed 1: the cycle starts at the second kind
    for (size_t i = 0; i < eps.size(); ++i) {
        const Episode& e = eps[i];
        ++count[e.kind];
        CHECK(e.first < e.hold_first);
        CHECK(e.hold_first <= e.hold_last);
        CHECK(e.hold_last < e.last);
        CHECK(e.last < 1500);
        const long n = e.last - e.first + 1;
        if (e.kind == HandKind::flash) {
            CHECK(e.hold_last - e.hold_first + 1 == 3);
            CHECK(n == 7);
        } else {
            CHECK(n >= long(0.4 * fps) - 1);
            CHECK(n <= long(std::ceil(1.6 * fps)) + 1);
        }
        CHECK(e.size >= 0.8);
        CHECK(e.size <= 1.0);
        if (i > 0) CHECK(e.first - eps[i - 1].last - 1 >= long(2 * fps));  // >= 2 s of clean frames
        if (i > 0) CHECK(int(e.kind) == (int(eps[i - 1].kind) + 1) % hand_kind_count);
    }
    for (int k = 0; k < hand_kind_count; ++k) CHECK(count[HandKind(k)] >= 2);
    const auto again = plan_episodes(1500, fps, 1);
    REQUIRE(again.size() == eps.size());
    for (size_t i = 0; i < eps.size(); ++i) {
        CHECK(again[i].first == eps[i].first);
        CHECK(again[i].last == eps[i].last);
        CHECK(again[i].size == eps[i].size);
    }
    const auto other = plan_episodes(1500, fps, 5);
    CHECK(other.front().kind == HandKind::lower_face);
    CHECK(plan_episodes(40, fps, 1).empty());  // shorter than the lead: no episode
    CHECK_THROWS(plan_episodes(100, 0, 1));
}

TEST_CASE("a hand near the face is placed beside it", "[hands]") {
    const Landmarks68 p = synthetic_face({160, 130}, 45);
    Episode e;
    e.kind = HandKind::near;
    e.first = 0;
    e.hold_first = 3;
    e.hold_last = 10;
    e.last = 13;
    for (int side = 0; side < 2; ++side) {
        e.side = side;
        const HandPlacement where = place_hand(e, 5, p, cv::Size(320, 240), 25);
        // beside the outline of 0..26, on the episode's side
        float lo = 1e9f, hi = -1e9f;
        for (int i = 0; i <= 26; ++i) { lo = std::min(lo, p[size_t(i)].x); hi = std::max(hi, p[size_t(i)].x); }
        if (side == 0) CHECK(where.anchor_px.x < lo);
        else CHECK(where.anchor_px.x > hi);
    }
    // entering: the first frame is on its way from below the picture
    e.side = 0;
    const HandPlacement first = place_hand(e, 0, p, cv::Size(320, 240), 25);
    const HandPlacement held = place_hand(e, 5, p, cv::Size(320, 240), 25);
    CHECK(first.anchor_px.y > held.anchor_px.y + 20);
}
