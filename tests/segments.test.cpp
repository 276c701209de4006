// segment_angle on hand-made tracks: known angle series, gaps, jitter around the threshold.
#include <catch2/catch.hpp>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "slface/pipeline/segments.hpp"
#include "slface/pipeline/track.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

// One frame per value at `fps`; nullopt is a frame without a face. The angle goes into the
// smoothed pose (what segment_angle reads) and a different value into the raw pose, so a test
// fails if the raw pose is used.
Track make_track(const std::vector<std::optional<double>>& values, Angle angle = Angle::yaw, double fps = 25.0) {
    Track track;
    track.video.path = "synthetic.mp4";
    track.video.fps = fps;
    const double step = fps > 0 ? 1000.0 / fps : 40.0;
    for (std::size_t i = 0; i < values.size(); ++i) {
        TrackFrame f;
        f.index = static_cast<std::int64_t>(i);
        f.time_ms = static_cast<double>(i) * step;
        if (values[i]) {
            HeadPose p;
            double* target = angle == Angle::yaw ? &p.yaw : angle == Angle::pitch ? &p.pitch : &p.roll;
            *target = *values[i];
            f.smoothed = p;
            HeadPose raw;  // deliberately far from the smoothed one
            raw.yaw = raw.pitch = raw.roll = -90.0;
            f.pose = raw;
            f.box = Box{10, 10, 50, 50};
        }
        track.frames.push_back(f);
    }
    track.duration_ms = static_cast<double>(values.size()) * step;
    return track;
}

std::vector<std::optional<double>> repeat(double v, int n) { return std::vector<std::optional<double>>(n, v); }
std::vector<std::optional<double>> gap(int n) { return std::vector<std::optional<double>>(n, std::nullopt); }
std::vector<std::optional<double>> operator+(std::vector<std::optional<double>> a,
                                             const std::vector<std::optional<double>>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

QuantiseOptions opts(double threshold, double hysteresis, double min_ms) { return {threshold, hysteresis, min_ms}; }

std::vector<Segment> yaw_segments(const Track& t, const QuantiseOptions& o) {
    return segment_angle(t, Angle::yaw, o, default_labels(Angle::yaw));
}

void require_well_formed(const std::vector<Segment>& segs) {
    for (std::size_t i = 0; i < segs.size(); ++i) {
        REQUIRE(segs[i].start_ms < segs[i].end_ms);
        if (i > 0) REQUIRE(segs[i - 1].end_ms <= segs[i].start_ms);
    }
}

}  // namespace

TEST_CASE("default labels are image-relative and follow the sign of each angle", "[segments]") {
    const auto yaw = default_labels(Angle::yaw);
    CHECK(yaw.negative == "left");
    CHECK(yaw.neutral == "frontal");
    CHECK(yaw.positive == "right");
    const auto pitch = default_labels(Angle::pitch);
    CHECK(pitch.negative == "down");
    CHECK(pitch.neutral == "level");
    CHECK(pitch.positive == "up");
    // roll > 0 is counter-clockwise: the top of the head leans toward the image's left.
    const auto roll = default_labels(Angle::roll);
    CHECK(roll.negative == "right");
    CHECK(roll.neutral == "upright");
    CHECK(roll.positive == "left");
}

TEST_CASE("a constant angle is one segment covering every frame", "[segments]") {
    const auto segs = yaw_segments(make_track(repeat(0.0, 50)), opts(10, 2, 200));
    REQUIRE(segs.size() == 1);
    CHECK(segs[0].value == "frontal");
    CHECK(segs[0].start_ms == Approx(0.0));
    CHECK(segs[0].end_ms == Approx(2000.0));  // the last frame lasts 1000 / fps
}

TEST_CASE("steps in the angle give the matching labels and boundaries", "[segments]") {
    const auto t = make_track(repeat(0.0, 25) + repeat(20.0, 25) + repeat(-20.0, 25) + repeat(0.0, 25));
    const auto segs = yaw_segments(t, opts(10, 2, 200));
    REQUIRE(segs.size() == 4);
    CHECK(segs[0].value == "frontal");
    CHECK(segs[1].value == "right");
    CHECK(segs[2].value == "left");
    CHECK(segs[3].value == "frontal");
    CHECK(segs[1].start_ms == Approx(1000.0));
    CHECK(segs[1].end_ms == Approx(2000.0));
    CHECK(segs[2].start_ms == Approx(2000.0));
    CHECK(segs[3].end_ms == Approx(4000.0));
    require_well_formed(segs);
}

TEST_CASE("pitch and roll read their own angle with their own labels", "[segments]") {
    const auto pitch = make_track(repeat(15.0, 20) + repeat(-15.0, 20), Angle::pitch);
    const auto p = segment_angle(pitch, Angle::pitch, opts(10, 2, 200), default_labels(Angle::pitch));
    REQUIRE(p.size() == 2);
    CHECK(p[0].value == "up");
    CHECK(p[1].value == "down");
    // Yaw is 0 in that track: one frontal segment.
    const auto y = yaw_segments(pitch, opts(10, 2, 200));
    REQUIRE(y.size() == 1);
    CHECK(y[0].value == "frontal");

    const auto roll = make_track(repeat(12.0, 20) + repeat(-12.0, 20), Angle::roll);
    const auto r = segment_angle(roll, Angle::roll, opts(8, 2, 200), default_labels(Angle::roll));
    REQUIRE(r.size() == 2);
    CHECK(r[0].value == "left");   // counter-clockwise
    CHECK(r[1].value == "right");  // clockwise
}

TEST_CASE("hysteresis: jitter around the threshold does not change the label", "[segments]") {
    // T = 10, H = 2: enter "right" above 12, leave it below 8.
    std::vector<std::optional<double>> jitter_low, jitter_high;
    for (int i = 0; i < 40; ++i) jitter_low.push_back(i % 2 ? 11.5 : 9.0);   // never above 12
    for (int i = 0; i < 40; ++i) jitter_high.push_back(i % 2 ? 8.5 : 11.0);  // never below 8
    const auto t = make_track(repeat(0.0, 10) + jitter_low + repeat(13.0, 10) + jitter_high + repeat(7.0, 10));

    const auto segs = yaw_segments(t, opts(10, 2, 0));
    REQUIRE(segs.size() == 3);
    CHECK(segs[0].value == "frontal");
    CHECK(segs[0].end_ms == Approx(50 * 40.0));  // frontal through the low jitter
    CHECK(segs[1].value == "right");
    CHECK(segs[1].start_ms == Approx(50 * 40.0));
    CHECK(segs[1].end_ms == Approx(100 * 40.0));  // right through the high jitter
    CHECK(segs[2].value == "frontal");

    // Without hysteresis the same series flickers: the hysteresis is what keeps it calm.
    const auto flicker = yaw_segments(t, opts(10, 0, 0));
    CHECK(flicker.size() > 20);
    require_well_formed(flicker);
}

TEST_CASE("the first frame after a gap takes the plain threshold", "[segments]") {
    // 11 is inside the hysteresis band: no history, so the threshold (10) decides.
    const auto segs = yaw_segments(make_track(repeat(11.0, 10)), opts(10, 2, 0));
    REQUIRE(segs.size() == 1);
    CHECK(segs[0].value == "right");
}

TEST_CASE("short runs merge into a neighbour", "[segments]") {
    SECTION("between two equal neighbours the three become one") {
        const auto t = make_track(repeat(0.0, 25) + repeat(20.0, 3) + repeat(0.0, 25));  // right for 120 ms
        const auto merged = yaw_segments(t, opts(10, 2, 200));
        REQUIRE(merged.size() == 1);
        CHECK(merged[0].value == "frontal");
        CHECK(merged[0].start_ms == Approx(0.0));
        CHECK(merged[0].end_ms == Approx(53 * 40.0));

        const auto kept = yaw_segments(t, opts(10, 2, 100));
        REQUIRE(kept.size() == 3);
        CHECK(kept[1].value == "right");
        CHECK(kept[1].end_ms - kept[1].start_ms == Approx(120.0));
    }
    SECTION("into the neighbour with the closer label, not the longer one") {
        // frontal 1 s, right 80 ms, left 2 s: the brief "right" is a passage through frontal.
        const auto t = make_track(repeat(0.0, 25) + repeat(20.0, 2) + repeat(-20.0, 50));
        const auto segs = yaw_segments(t, opts(10, 2, 200));
        REQUIRE(segs.size() == 2);
        CHECK(segs[0].value == "frontal");
        CHECK(segs[0].end_ms == Approx(27 * 40.0));
        CHECK(segs[1].value == "left");
        CHECK(segs[1].start_ms == Approx(27 * 40.0));
    }
    SECTION("on a tie of labels, into the longer neighbour") {
        // right 400 ms, frontal 80 ms, left 1 s: both neighbours are one step away.
        const auto t = make_track(repeat(20.0, 10) + repeat(0.0, 2) + repeat(-20.0, 25));
        const auto segs = yaw_segments(t, opts(10, 2, 200));
        REQUIRE(segs.size() == 2);
        CHECK(segs[0].value == "right");
        CHECK(segs[0].end_ms == Approx(10 * 40.0));
        CHECK(segs[1].value == "left");
        CHECK(segs[1].start_ms == Approx(10 * 40.0));
    }
}

TEST_CASE("frames without a face break segments", "[segments]") {
    const auto t = make_track(repeat(0.0, 10) + gap(5) + repeat(0.0, 10));
    const auto segs = yaw_segments(t, opts(10, 2, 200));
    REQUIRE(segs.size() == 2);
    CHECK(segs[0].start_ms == Approx(0.0));
    CHECK(segs[0].end_ms == Approx(400.0));    // up to the first frame without a face
    CHECK(segs[1].start_ms == Approx(600.0));  // from the next frame with one
    CHECK(segs[1].end_ms == Approx(1000.0));

    SECTION("a face glimpsed between gaps is kept only if it lasts min_duration") {
        const auto glimpse = make_track(gap(5) + repeat(20.0, 3) + gap(5));  // 120 ms
        CHECK(yaw_segments(glimpse, opts(10, 2, 200)).empty());
        const auto kept = yaw_segments(glimpse, opts(10, 2, 100));
        REQUIRE(kept.size() == 1);
        CHECK(kept[0].value == "right");
        CHECK(kept[0].start_ms == Approx(200.0));
        CHECK(kept[0].end_ms == Approx(320.0));
    }
    SECTION("a short run next to a gap merges into its only neighbour") {
        const auto edge = make_track(repeat(0.0, 20) + repeat(20.0, 2) + gap(3) + repeat(0.0, 20));
        const auto segs2 = yaw_segments(edge, opts(10, 2, 200));
        REQUIRE(segs2.size() == 2);
        CHECK(segs2[0].value == "frontal");
        CHECK(segs2[0].end_ms == Approx(22 * 40.0));
        CHECK(segs2[1].start_ms == Approx(25 * 40.0));
    }
    SECTION("no face at all: no segment") {
        CHECK(yaw_segments(make_track(gap(30)), opts(10, 2, 200)).empty());
        CHECK(yaw_segments(Track{}, opts(10, 2, 200)).empty());
    }
}

TEST_CASE("the last frame lasts one frame period, or the median spacing", "[segments]") {
    auto t = make_track(repeat(0.0, 10), Angle::yaw, 25.0);
    CHECK(yaw_segments(t, opts(10, 2, 0)).back().end_ms == Approx(400.0));
    t.video.fps = 0.0;  // unknown rate: the frames are 40 ms apart
    t.duration_ms = 0.0;
    CHECK(yaw_segments(t, opts(10, 2, 0)).back().end_ms == Approx(400.0));
}

TEST_CASE("an empty label yields no segment", "[segments]") {
    const auto t = make_track(repeat(0.0, 25) + repeat(20.0, 25));
    DirectionLabels turns_only{"left", "", "right"};
    const auto segs = segment_angle(t, Angle::yaw, opts(10, 2, 200), turns_only);
    REQUIRE(segs.size() == 1);
    CHECK(segs[0].value == "right");
}

TEST_CASE("noisy tracks give ordered, long enough segments that never span a gap", "[segments]") {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 3.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<std::optional<double>> values;
    double base = 0.0;
    for (int i = 0; i < 3000; ++i) {
        if (i % 60 == 0) base = (u(rng) < 0.5) ? 0.0 : (u(rng) < 0.5 ? 18.0 : -18.0);
        values.push_back(u(rng) < 0.03 ? std::nullopt : std::optional<double>(base + noise(rng)));
    }
    const auto t = make_track(values);
    const QuantiseOptions o = opts(10, 2, 200);
    const auto segs = yaw_segments(t, o);
    REQUIRE(!segs.empty());
    require_well_formed(segs);
    for (const auto& s : segs) {
        CHECK(s.end_ms - s.start_ms >= 200.0 - 1e-9);
        // No frame without a face lies inside a segment.
        for (const auto& f : t.frames)
            if (!f.smoothed) {
                const double fs = f.time_ms, fe = f.time_ms + 40.0;
                CHECK_FALSE((fs < s.end_ms && fe > s.start_ms));
            }
    }
}

TEST_CASE("invalid options are refused", "[segments]") {
    const auto t = make_track(repeat(0.0, 5));
    CHECK_THROWS_AS(yaw_segments(t, opts(-1, 2, 200)), Error);
    CHECK_THROWS_AS(yaw_segments(t, opts(10, -2, 200)), Error);
    CHECK_THROWS_AS(yaw_segments(t, opts(10, 2, std::nan(""))), Error);
    try {
        yaw_segments(t, opts(-1, 2, 200));
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::invalid_argument);
    }
}
