// Far head turns (issue 11): a rendered head turning to +-75 degrees of yaw and back, through
// FaceTracker + LandmarkDetector + PnP as the pipeline runs them. The face must stay present
// (68 points while they fit, the profile detector beyond), with the right yaw sign.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>
#include <string>

#include <slface/face/face_tracker.hpp>
#include <slface/face/landmarks.hpp>
#include <slface/headpose/head_pose.hpp>
#include <slface/pipeline/analyzer.hpp>

#include "synth.hpp"
#include "test_support.hpp"

namespace {

struct TurnFigures {
    int frames = 0, present = 0, signed_frames = 0, sign_right = 0, profile = 0;
    std::map<int, std::pair<double, int>> abs_error;  // |yaw| bin (15 degrees) -> (sum, count)
};

// One full turn, yaw = max_yaw sin(2 pi i / frames): right, back, left, back; with a small nod
// so that the pose is not a pure yaw. Light and background as `slface-synth track`.
TurnFigures measure_turn(const std::string& head_name, double max_yaw, int frames, std::uint64_t seed) {
    static const slface::LandmarkDetector landmarks;
    static const slface::PnpHeadPose pnp;
    const slface_synth::Head head = slface_synth::load_head(head_name);
    const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
    slface_synth::Rng rng(seed * 0x9E3779B97F4A7C15ull + 0x5bd1e995ull);
    rng.next();
    slface_synth::Shot shot;
    shot.light = slface_synth::random_light(rng);
    shot.background = slface_synth::random_background(rng, 640, 480);
    shot.head_frac = rng.uniform(0.33, 0.42);
    slface::FaceTracker tracker;
    TurnFigures out;
    for (int i = 0; i < frames; ++i) {
        const double yaw = max_yaw * std::sin(2 * M_PI * i / frames);
        shot.pose = {yaw, 6 * std::sin(2 * M_PI * 1.7 * i / frames), 0};
        const cv::Mat img = slface_synth::render_shot(head, cam, shot);
        ++out.frames;
        auto face = tracker.next(img);
        std::optional<slface::FaceLandmarks> lm;
        if (face && face->source != slface::TrackSource::profile) {
            lm = landmarks.detect(img, face->box);
            if (!tracker.update(*lm)) {
                lm.reset();
                face = tracker.next(img);
                if (face && face->source != slface::TrackSource::profile) {
                    lm = landmarks.detect(img, face->box);
                    tracker.update(*lm);
                }
            }
        }
        if (!face) continue;
        ++out.present;
        double measured = 0;
        if (lm) {
            measured = pnp.estimate(img, *lm, face->box).yaw;
            if (std::fabs(yaw) <= 60) {
                auto& bin = out.abs_error[int(std::fabs(yaw) / 15)];
                bin.first += std::fabs(measured - yaw);
                ++bin.second;
            }
        } else {
            ++out.profile;
            measured = face->side * 70.0;
        }
        if (std::fabs(yaw) >= 10) {
            ++out.signed_frames;
            out.sign_right += (measured > 0) == (yaw > 0);
        }
    }
    return out;
}

std::string describe(const TurnFigures& f) {
    char text[512];
    std::snprintf(text, sizeof text, "present %d/%d (%.1f%%), sign right %d/%d (%.1f%%), profile frames %d", f.present,
                  f.frames, 100.0 * f.present / f.frames, f.sign_right, f.signed_frames,
                  100.0 * f.sign_right / std::max(1, f.signed_frames), f.profile);
    std::string s = text;
    for (const auto& [bin, e] : f.abs_error) {
        std::snprintf(text, sizeof text, "; |yaw| %d-%d: MAE %.1f (%d)", bin * 15, bin * 15 + 15, e.first / e.second, e.second);
        s += text;
    }
    return s;
}

}  // namespace

TEST_CASE("a rendered turn to +-75 degrees and back keeps the face in at least 95% of the frames, with the right yaw sign",
          "[synth]") {
    const TurnFigures f = measure_turn("makehuman", 75, 150, 1);
    INFO(describe(f));
    CHECK(f.present >= 0.95 * f.frames);
    CHECK(f.sign_right >= 0.95 * f.signed_frames);
    CHECK(f.profile > 0);  // the far ends were only found by the profile detector
}

// The figures for docs/RESULTS.md: every head, +-75 and +-60, 250 frames (hidden: run it with
// `test_far_turn "[.figures]"`).
TEST_CASE("far-turn figures for every rendered head", "[.figures]") {
    for (const std::string head : {"makehuman", "cyber1", "cyber2", "cyber3"})
        for (const double max_yaw : {75.0, 60.0}) {
            const TurnFigures f = measure_turn(head, max_yaw, 250, 1);
            std::printf("%s +-%g: %s\n", head.c_str(), max_yaw, describe(f).c_str());
            std::fflush(stdout);
        }
}

TEST_CASE("the pipeline reports a far turn's profile frames as present, with the turn's sign and nothing fitted", "[synth]") {
    slface::VideoAnalyzer analyzer;
    int present = 0, profile = 0, profile_sign_right = 0, frames = 0;
    slface::FrameStream stream(analyzer, [&](const slface::FrameResult& f) {
        ++frames;
        if (!f.face) return;
        ++present;
        const slface::TrackFrame t = slface::track_frame(f);
        if (f.face->source != slface::TrackSource::profile) {
            CHECK(f.face->fitted);
            CHECK(t.shape.has_value());
            return;
        }
        ++profile;
        CHECK_FALSE(f.face->fitted);
        CHECK_FALSE(t.shape.has_value());
        CHECK_FALSE(t.features.has_value());
        CHECK_FALSE(t.visibility.has_value());
        CHECK(t.pose_confidence == Approx(0.3));
        REQUIRE(t.pose);
        CHECK(std::fabs(t.pose->yaw) == Approx(slface::profile_yaw));
        // The render turns right in the first half, left in the second.
        profile_sign_right += (t.pose->yaw > 0) == (f.index < 60);
    });
    const slface_synth::Head head = slface_synth::load_head("makehuman");
    const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
    slface_synth::Shot shot;
    shot.head_frac = 0.38;
    for (int i = 0; i < 120; ++i) {
        shot.pose = {75 * std::sin(2 * M_PI * i / 120), 0, 0};
        stream.push(slface_synth::render_shot(head, cam, shot), i * 40.0);
    }
    stream.finish();
    CHECK(frames == 120);
    CHECK(present >= 0.95 * frames);
    CHECK(profile > 0);
    CHECK(profile_sign_right == profile);
}

// The same figures through the whole pipeline (VideoAnalyzer::run: tracker, points, visibility,
// PnP) on the videos of `slface-synth track --motion farturn`: every DIR/<head>_farturn.mp4
// with its DIR/truth.csv, for DIR in $SLFACE_FARTURN_DIRS (colon-separated). The pose is the
// unsmoothed one; profile frames count with their approximate yaw. Hidden, like the above.
TEST_CASE("far-turn figures of the pipeline on slface-synth farturn videos", "[.figures]") {
    const char* dirs = std::getenv("SLFACE_FARTURN_DIRS");
    if (!dirs) return;
    std::stringstream list(dirs);
    for (std::string dir; std::getline(list, dir, ':');) {
        std::map<long, double> truth;
        std::ifstream csv(dir + "/truth.csv");
        std::string line;
        std::getline(csv, line);
        while (std::getline(csv, line)) truth[std::stol(line)] = std::stod(line.substr(line.find(',') + 1));
        std::string video;
        for (const auto& e : std::filesystem::directory_iterator(dir))
            if (e.path().extension() == ".mp4") video = e.path().string();
        REQUIRE(!video.empty());
        TurnFigures f;
        slface::VideoAnalyzer analyzer;
        analyzer.run(video, [&](const slface::FrameResult& r) {
            const double yaw = truth.at(long(r.index));
            ++f.frames;
            if (!r.face) return;
            ++f.present;
            f.profile += !r.face->fitted;
            const double measured = r.face->pose.yaw;
            if (std::getenv("SLFACE_FARTURN_VERBOSE"))
                std::printf("%ld truth %.1f source %d yaw %.1f\n", long(r.index), yaw, int(r.face->source), measured);
            if (r.face->fitted && std::fabs(yaw) <= 60) {
                auto& bin = f.abs_error[int(std::fabs(yaw) / 15)];
                bin.first += std::fabs(measured - yaw);
                ++bin.second;
            }
            if (std::fabs(yaw) >= 10) {
                ++f.signed_frames;
                f.sign_right += (measured > 0) == (yaw > 0);
            }
        });
        std::printf("%s: %s\n", video.c_str(), describe(f).c_str());
        std::fflush(stdout);
    }
}
