// Head movement events and blinks: synthetic angle tracks with known events (pure maths),
// then a real run over the first 30 s of franck.mp4.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "slface/pipeline/events.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFps = 25.0;
constexpr double kFrameMs = 1000.0 / kFps;

// A track of `seconds` at 25 fps whose smoothed pose at time t (s) is pose(t); std::nullopt
// makes a frame without a face. Deterministic jitter of +-jitter degrees on every angle.
Track make_track(double seconds, const std::function<std::optional<HeadPose>(double)>& pose, double jitter = 0.15) {
    Track track;
    track.video.fps = kFps;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> noise(-jitter, jitter);
    const int n = static_cast<int>(std::lround(seconds * kFps));
    for (int i = 0; i < n; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * kFrameMs;
        auto p = pose(f.time_ms / 1000.0);
        if (p) {
            p->yaw += noise(rng);
            p->pitch += noise(rng);
            p->roll += noise(rng);
            f.smoothed = p;
            f.pose = p;
        }
        track.frames.push_back(f);
    }
    track.duration_ms = n * kFrameMs;
    return track;
}

// A webcam that is not frontal: the signer's rest pose.
const HeadPose kRest{6.0, -4.0, 5.0};

HeadPose rest() { return kRest; }

double bump(double t, double from, double to) { return t >= from && t < to ? 1.0 : 0.0; }

void require_well_formed(const std::vector<HeadEvent>& events, const Track& track) {
    const double first = track.frames.empty() ? 0.0 : track.frames.front().time_ms;
    for (std::size_t i = 0; i < events.size(); ++i) {
        CHECK(events[i].end_ms > events[i].start_ms);
        CHECK(events[i].start_ms >= first);
        CHECK(events[i].end_ms <= track.duration_ms + 1e-6);
        if (i > 0) CHECK(events[i].start_ms >= events[i - 1].end_ms);
    }
}

std::string describe(const std::vector<HeadEvent>& events) {
    std::string s;
    char buf[160];
    for (const auto& e : events) {
        std::snprintf(buf, sizeof buf, "  %-5s %8.0f - %8.0f ms  dir %+d  amplitude %5.1f deg  swings %d\n",
                      to_string(e.kind).c_str(), e.start_ms, e.end_ms, e.direction, e.amplitude_deg, e.swings);
        s += buf;
    }
    return s.empty() ? "  (none)\n" : s;
}

}  // namespace

TEST_CASE("a pitch oscillation is a nod with the right times", "[events]") {
    // Two cycles of +-8 degrees at 2 Hz between 2 s and 3 s, rest elsewhere.
    const Track track = make_track(5.0, [](double t) {
        HeadPose p = rest();
        p.pitch += 8.0 * std::sin(2 * kPi * 2.0 * (t - 2.0)) * bump(t, 2.0, 3.0);
        return p;
    });
    const auto events = head_movement_events(track);
    INFO(describe(events));
    REQUIRE(events.size() == 1);
    CHECK(events[0].kind == HeadEventKind::nod);
    CHECK(events[0].start_ms == Approx(2000).margin(100));
    CHECK(events[0].end_ms == Approx(3000).margin(100));
    CHECK(events[0].swings >= 4);
    CHECK(events[0].direction == 1);  // the sine rises first: up first
    CHECK(events[0].amplitude_deg > 10.0);
    require_well_formed(events, track);
}

TEST_CASE("a yaw oscillation is a shake, even past the turn threshold", "[events]") {
    // +-14 degrees: beyond turn_deg + hysteresis on both sides, but oscillating.
    const Track track = make_track(6.0, [](double t) {
        HeadPose p = rest();
        p.yaw += 14.0 * std::sin(2 * kPi * 1.5 * (t - 2.0)) * bump(t, 2.0, 2.0 + 2.0 / 1.5);
        return p;
    });
    // Short holds allowed, so that each peak past the turn threshold is a turn candidate.
    HeadEventOptions options;
    options.min_hold_ms = 150;
    const auto events = head_movement_events(track, options);
    INFO(describe(events));
    REQUIRE(events.size() == 1);
    CHECK(events[0].kind == HeadEventKind::shake);
    CHECK(events[0].start_ms == Approx(2000).margin(100));
    CHECK(events[0].end_ms == Approx(2000 + 2000 / 1.5).margin(120));

    // Without resolving overlaps the turn candidates are there too, overlapping the shake.
    HeadEventOptions all = options;
    all.resolve_overlaps = false;
    const auto candidates = head_movement_events(track, all);
    INFO(describe(candidates));
    CHECK(candidates.size() > 1);
    CHECK(std::count_if(candidates.begin(), candidates.end(),
                        [](const HeadEvent& e) { return e.kind == HeadEventKind::turn; }) >= 2);
}

TEST_CASE("a single swing is not a nod", "[events]") {
    SECTION("down and staying down") {
        const Track track = make_track(5.0, [](double t) {
            HeadPose p = rest();
            p.pitch -= 12.0 * std::clamp((t - 2.0) / 0.25, 0.0, 1.0);
            return p;
        });
        const auto events = head_movement_events(track);
        INFO(describe(events));
        CHECK(events.empty());
    }
    SECTION("a swing too small") {
        const Track track = make_track(5.0, [](double t) {
            HeadPose p = rest();
            // +-2 degrees: 4 degrees from peak to trough, under the 5 degree swing.
            p.pitch += 2.0 * std::sin(2 * kPi * 2.0 * (t - 2.0)) * bump(t, 2.0, 3.0);
            return p;
        });
        const auto events = head_movement_events(track);
        INFO(describe(events));
        CHECK(events.empty());
    }
    SECTION("out, held, and back is a turn") {
        const Track track = make_track(5.0, [](double t) {
            HeadPose p = rest();
            const double out = std::clamp((t - 1.5) / 0.2, 0.0, 1.0) - std::clamp((t - 2.7) / 0.2, 0.0, 1.0);
            p.yaw -= 18.0 * out;
            return p;
        });
        const auto events = head_movement_events(track);
        INFO(describe(events));
        REQUIRE(events.size() == 1);
        CHECK(events[0].kind == HeadEventKind::turn);
        CHECK(events[0].direction == -1);
        CHECK(events[0].start_ms == Approx(1500 + 0.2 * 1000 * 12.0 / 18.0).margin(60));
        CHECK(events[0].end_ms == Approx(2700 + 0.2 * 1000 * 10.0 / 18.0).margin(60));
        const auto segs = head_event_segments(events, true);
        CHECK(segs[0].value == "turn left");
    }
}

TEST_CASE("a roll step held 1 s is a tilt relative to the signer's baseline", "[events]") {
    const Track track = make_track(6.0, [](double t) {
        HeadPose p = rest();
        p.roll += 12.0 * bump(t, 2.0, 3.0);
        return p;
    });
    const auto base = head_baseline(track);
    REQUIRE(base);
    CHECK(base->roll == Approx(kRest.roll).margin(0.3));
    CHECK(base->yaw == Approx(kRest.yaw).margin(0.3));
    const auto events = head_movement_events(track);
    INFO(describe(events));
    REQUIRE(events.size() == 1);
    CHECK(events[0].kind == HeadEventKind::tilt);
    CHECK(events[0].direction == 1);
    CHECK(events[0].start_ms == Approx(2000).margin(kFrameMs));
    CHECK(events[0].end_ms == Approx(3000).margin(kFrameMs));
    CHECK(events[0].amplitude_deg == Approx(12.0).margin(0.5));
    CHECK(head_event_segments(events)[0].value == "tilt");
    CHECK(head_event_segments(events, true)[0].value == "tilt left");

    // The same step held only 200 ms is not a tilt.
    const Track short_step = make_track(6.0, [](double t) {
        HeadPose p = rest();
        p.roll += 12.0 * bump(t, 2.0, 2.2);
        return p;
    });
    CHECK(head_movement_events(short_step).empty());
}

TEST_CASE("noise and a constant off-frontal pose are nothing", "[events]") {
    const Track noisy = make_track(20.0, [](double) { return rest(); }, 2.0);
    const auto events = head_movement_events(noisy);
    INFO(describe(events));
    CHECK(events.empty());
    // A webcam 10 degrees off: the baseline absorbs it; an explicit zero baseline does not.
    const Track off = make_track(5.0, [](double) { return HeadPose{15.0, 0.0, 0.0}; });
    CHECK(head_movement_events(off).empty());
    HeadEventOptions zero;
    zero.baseline = HeadPose{};
    const auto turned = head_movement_events(off, zero);
    REQUIRE(turned.size() == 1);
    CHECK(turned[0].kind == HeadEventKind::turn);
}

TEST_CASE("frames without a face break events", "[events]") {
    // Frames 73 to 77 (2920 to 3080 ms) have no face.
    auto gap = [](double t) { return t >= 2.9 && t < 3.1; };
    SECTION("a nod") {
        const Track track = make_track(6.0, [&](double t) -> std::optional<HeadPose> {
            if (gap(t)) return std::nullopt;
            HeadPose p = rest();
            p.pitch += 8.0 * std::sin(2 * kPi * 2.0 * (t - 2.0)) * bump(t, 2.0, 4.0);
            return p;
        });
        const auto events = head_movement_events(track);
        INFO(describe(events));
        CHECK(events.size() == 2);
        for (const auto& e : events) {
            CHECK(e.kind == HeadEventKind::nod);
            CHECK((e.end_ms <= 2920 + 1e-6 || e.start_ms >= 3120 - 1e-6));
        }
        require_well_formed(events, track);
    }
    SECTION("a tilt") {
        const Track track = make_track(6.0, [&](double t) -> std::optional<HeadPose> {
            if (gap(t)) return std::nullopt;
            HeadPose p = rest();
            p.roll -= 12.0 * bump(t, 2.0, 4.0);
            return p;
        });
        const auto events = head_movement_events(track);
        INFO(describe(events));
        REQUIRE(events.size() == 2);
        CHECK(events[0].end_ms == Approx(2920).margin(1e-6));
        CHECK(events[1].start_ms == Approx(3120).margin(1e-6));
        CHECK(events[0].direction == -1);
    }
}

TEST_CASE("degenerate inputs and bad options", "[events]") {
    CHECK(head_movement_events(Track{}).empty());
    CHECK_FALSE(head_baseline(Track{}));
    const Track faceless = make_track(2.0, [](double) { return std::optional<HeadPose>(); });
    CHECK(head_movement_events(faceless).empty());
    HeadEventOptions bad;
    bad.min_swings = 0;
    CHECK_THROWS_AS(head_movement_events(faceless, bad), Error);
    bad = {};
    bad.tilt_deg = -1;
    CHECK_THROWS_AS(head_movement_events(faceless, bad), Error);
    CHECK_THROWS_AS(head_movement_events(std::vector<double>{0, 40}, {HeadPose{}}, 40.0), Error);
    CHECK_THROWS_AS(head_movement_events(std::vector<double>{40, 0}, {HeadPose{}, HeadPose{}}, 40.0), Error);
}

TEST_CASE("blinks from an eye state sequence", "[events][blinks]") {
    // 0 open, 1 closed, 2 wide; 25 fps.
    std::vector<int> states(100, 0);
    for (int i = 10; i < 15; ++i) states[i] = 1;   // 200 ms: a blink
    for (int i = 30; i < 50; ++i) states[i] = 1;   // 800 ms: eyes closed
    states[60] = 1;                                // 40 ms: noise
    for (int i = 70; i < 73; ++i) states[i] = 1;   // next to an unknown frame: length unknown
    states[73] = -1;
    states[80] = 2;
    for (int i = 81; i < 84; ++i) states[i] = 1;   // 120 ms between wide frames: a blink
    states[84] = 2;
    for (int i = 97; i < 100; ++i) states[i] = 1;  // runs into the end: nothing
    std::vector<double> times;
    for (int i = 0; i < 100; ++i) times.push_back(i * kFrameMs);

    const auto segs = blink_events(times, states, 1);
    REQUIRE(segs.size() == 3);
    CHECK(segs[0].value == "blink");
    CHECK(segs[0].start_ms == Approx(400));
    CHECK(segs[0].end_ms == Approx(600));
    CHECK(segs[1].value == "closed");
    CHECK(segs[1].start_ms == Approx(1200));
    CHECK(segs[1].end_ms == Approx(2000));
    CHECK(segs[2].value == "blink");
    CHECK(segs[2].start_ms == Approx(81 * kFrameMs));
    CHECK(segs[2].end_ms == Approx(84 * kFrameMs));

    BlinkOptions only_blinks;
    only_blinks.closed_label.clear();
    CHECK(blink_events(times, states, 1, only_blinks).size() == 2);

    CHECK(blink_events({}, {}, 1).empty());
    CHECK_THROWS_AS(blink_events(times, std::vector<int>(3, 0), 1), Error);
    BlinkOptions bad;
    bad.min_blink_ms = 600;
    CHECK_THROWS_AS(blink_events(times, states, 1, bad), Error);
}

TEST_CASE("blinks from an openness series", "[events][blinks]") {
    std::vector<std::optional<double>> openness(75, 0.30);
    for (int i = 20; i < 24; ++i) openness[i] = 0.05;  // 160 ms closed
    openness[24] = 0.17;                               // between the thresholds: still closed
    for (int i = 40; i < 60; ++i) openness[i] = 0.04;  // 800 ms: closed
    openness[70] = std::nullopt;
    std::vector<double> times;
    for (int i = 0; i < 75; ++i) times.push_back(i * kFrameMs);

    const auto states = eye_states_from_openness(openness);
    CHECK(states[19] == 0);
    CHECK(states[22] == 1);
    CHECK(states[24] == 1);
    CHECK(states[70] == -1);
    const auto segs = blink_events_from_openness(times, openness);
    REQUIRE(segs.size() == 2);
    CHECK(segs[0].value == "blink");
    CHECK(segs[0].start_ms == Approx(800));
    CHECK(segs[0].end_ms == Approx(1000));
    CHECK(segs[1].value == "closed");

    CHECK(eye_states_from_openness(std::vector<std::optional<double>>(5)) == std::vector<int>(5, -1));
    OpennessOptions half;
    half.close_below = 0.1;
    CHECK_THROWS_AS(eye_states_from_openness(openness, half), Error);
}

TEST_CASE("head movements in the first 30 s of franck.mp4", "[events][video]") {
    AnalyzerOptions options;
    options.max_frames = 720;  // 30 s at 24 fps
    VideoAnalyzer analyzer(options);
    const Track track = analyzer.analyze(slface_test::media("franck.mp4"));
    REQUIRE(track.frames.size() == 720);
    REQUIRE(track.faces_found() > 650);

    const auto base = head_baseline(track);
    REQUIRE(base);
    const auto events = head_movement_events(track);
    std::printf("franck.mp4, first %zu frames, baseline yaw %.1f pitch %.1f roll %.1f deg, %zu events:\n%s",
                track.frames.size(), base->yaw, base->pitch, base->roll, events.size(), describe(events).c_str());
    HeadEventOptions all;
    all.resolve_overlaps = false;
    const auto candidates = head_movement_events(track, all);
    std::printf("before resolving overlaps, %zu candidates:\n%s", candidates.size(), describe(candidates).c_str());

    REQUIRE_FALSE(events.empty());
    require_well_formed(events, track);
    CHECK(events.size() <= candidates.size());
    // He turns his head: a turn (or the tilt that goes with it) is among them.
    const bool turned = std::any_of(events.begin(), events.end(), [](const HeadEvent& e) {
        return e.kind == HeadEventKind::turn || e.kind == HeadEventKind::tilt;
    });
    CHECK(turned);
    for (const auto& e : events)
        if (e.kind == HeadEventKind::turn || e.kind == HeadEventKind::tilt) CHECK(e.end_ms - e.start_ms >= 400.0);
    const auto segments = head_event_segments(events, true);
    REQUIRE(segments.size() == events.size());
    for (const auto& s : segments) CHECK_FALSE(s.value.empty());
}
