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
#include <vector>

#include <slface/face/face_tracker.hpp>
#include <slface/face/landmarks.hpp>
#include <slface/headpose/head_pose.hpp>
#include <slface/headpose/profile_yaw.hpp>
#include <slface/pipeline/analyzer.hpp>
#include <slface/research/pose_training.hpp>

#include <opencv2/core.hpp>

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
    int present = 0, profile = 0, profile_sign_right = 0, frames = 0, held = 0, far = 0, far_off = 0;
    // The profile frames' yaw error: the shipped ProfileYaw, and what the fixed profile_yaw gives.
    double profile_error = 0, fixed_error = 0;
    const int count = 250;
    const auto true_yaw = [&](long i) { return 75 * std::sin(2 * M_PI * double(i) / count); };
    slface::FrameStream stream(analyzer, [&](const slface::FrameResult& f) {
        ++frames;
        if (!f.face) return;
        ++present;
        // Nothing covers this face: never held as if a hand did. Past 60 degrees the pose is the
        // profile's, or points' within 15 degrees, never a failed fit's (coming back from a
        // profile the frontal detector can fire on a face still turned 55 degrees or more); the
        // profile frames' own yaw is checked below.
        held += f.face->source == slface::TrackSource::held;
        if (std::fabs(true_yaw(f.index)) >= 60) {
            ++far;
            far_off += f.face->fitted && std::fabs(f.face->pose.yaw - true_yaw(f.index)) > 15;
        }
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
        CHECK(std::fabs(t.pose->yaw) >= 30.0);  // a far turn reads as one
        CHECK(std::fabs(t.pose->yaw) <= 92.0);  // within the model's training range
        profile_error += std::fabs(t.pose->yaw - true_yaw(f.index));
        fixed_error += std::fabs((t.pose->yaw > 0 ? 1 : -1) * slface::profile_yaw - true_yaw(f.index));
        // The render turns right in the first half, left in the second.
        profile_sign_right += (t.pose->yaw > 0) == (f.index < count / 2);
    });
    const slface_synth::Head head = slface_synth::load_head("makehuman");
    const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
    slface_synth::Shot shot;
    shot.head_frac = 0.38;
    for (int i = 0; i < count; ++i) {
        shot.pose = {true_yaw(i), 0, 0};
        stream.push(slface_synth::render_shot(head, cam, shot), i * 40.0);
    }
    stream.finish();
    INFO("held " << held << "; of " << far << " frames past 60 degrees, " << far_off << " fitted more than 15 off; profile frames' "
                 << "yaw MAE " << profile_error / std::max(1, profile) << " (the fixed " << slface::profile_yaw << ": "
                 << fixed_error / std::max(1, profile) << ")");
    CHECK(frames == count);
    CHECK(present >= 0.95 * frames);
    CHECK(profile > 0);
    CHECK(profile_sign_right == profile);
    CHECK(held == 0);
    CHECK(far_off <= far / 10);
    // The profile box's yaw (models/profile_yaw.txt) on this plain grey render with a fixed
    // light: the right side within about 5 degrees, the left side reads 33-40 at 68-75
    // (2026-12-25: MAE 16.6 over the profile frames; a fixed 70 would be 5.3 here, where nearly
    // every profile frame is at 60-75). On the photo backgrounds of scripts/occlusion.sh's turns
    // the MAE within +-60 is 4.8 (tests/eval_occlusion.test.cpp holds it to 8). A guard on
    // what it does here, not a target met:
    CHECK(profile_error / std::max(1, profile) <= 20.0);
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

// Why the yaw falls short at far turns (issue 11's MAE within +-60): where the limit is.
// For every rendered head, a turn to +-80 through the tracker as above, and per 15-degree
// |yaw| bin:
//  - "pnp": PnP against the shipped mean face on the 68 points the tracker keeps;
//  - "own 3D": PnP on the same points against the head's own 3D points (each of dlib's 68
//    points triangulated from up to 21 near-frontal renders (yaw -20..20, pitch -10..10, those
//    where the frontal detector finds the face), where the
//    points are right), so that the 3D model is exact: what is left is the points' error;
//  - "refit": on the profile detector's frames, the 68 points placed on the profile box made
//    0.8 times as large and moved 0.1 of its width toward the nose (the best of 105 box
//    variants on the CyberHeads), then PnP; against "fixed", the fixed profile_yaw.
// Hidden: `test_far_turn "far-turn diagnostics*"`.
namespace {

// dlib's 68 points of `head` in its own head frame (x right, y up, z toward the camera; cm),
// as a "slface mean face 3D v1" file for PnpHeadPose.
std::string own_mean_face(const std::string& head_name, const slface_synth::Head& head) {
    static const slface::FaceDetector detector;
    static const slface::LandmarkDetector landmarks;
    const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
    std::vector<cv::Matx33d> a(68, cv::Matx33d::zeros());
    std::vector<cv::Vec3d> b(68, cv::Vec3d(0, 0, 0));
    for (double yaw : {-20., -12., -6., 0., 6., 12., 20.})
        for (double pitch : {-10., 0., 10.}) {
            slface_synth::Shot shot;
            shot.pose = {yaw, pitch, 0};
            shot.head_frac = 0.45;
            const cv::Mat img = slface_synth::render_shot(head, cam, shot);
            const auto faces = detector.detect(img);
            if (faces.empty()) continue;
            const slface::FaceLandmarks lm = landmarks.detect(img, faces.front().box);
            cv::Vec3d t;
            const double dist = head.height * cam.f / (shot.head_frac * cam.height);
            // camera = diag(1, -1, -1) (R X) + t (synth.hpp); each point's ray is a constraint
            const cv::Matx33d m = cv::Matx33d(1, 0, 0, 0, -1, 0, 0, 0, -1) * slface_synth::place_head(cam, shot.pose, cam.cx, cam.cy, dist, t);
            for (int k = 0; k < 68; ++k) {
                const cv::Vec3d d = cv::normalize(cv::Vec3d((lm.shape[k].x - cam.cx) / cam.f, (lm.shape[k].y - cam.cy) / cam.f, 1));
                const cv::Matx33d pm = (cv::Matx33d::eye() - d * d.t()) * m;
                a[k] += pm.t() * pm;
                b[k] -= pm.t() * ((cv::Matx33d::eye() - d * d.t()) * t);
            }
        }
    const std::string path = (slface_test::scratch_dir("far_turn") / (head_name + "_own_3d.txt")).string();
    std::ofstream out(path);
    out << "# slface mean face 3D v1\n";
    for (int k = 0; k < 68; ++k) {
        const cv::Vec3d x = a[k].inv(cv::DECOMP_SVD) * b[k];
        out << k << " " << 100 * x[0] << " " << 100 * x[1] << " " << 100 * x[2] << "\n";
    }
    return path;
}

struct Bins {
    std::map<int, std::pair<double, int>> e;
    void add(double truth, double measured) {
        auto& bin = e[int(std::fabs(truth) / 15)];
        bin.first += std::fabs(measured - truth);
        ++bin.second;
    }
    std::string str() const {
        std::string s;
        char text[64];
        for (const auto& [bin, v] : e) {
            std::snprintf(text, sizeof text, " %d-%d: %.1f (%d)", bin * 15, bin * 15 + 15, v.first / v.second, v.second);
            s += text;
        }
        return s;
    }
};

slface::Box profile_refit_box(const slface::Box& p, int side) {
    slface::Box b = p;
    b.width = 0.8f * p.width;
    b.height = 0.8f * p.height;
    b.x = p.x + 0.1f * p.width + float(side) * 0.1f * p.width;
    b.y = p.y + 0.1f * p.height;
    return b;
}

}  // namespace

TEST_CASE("far-turn diagnostics: the points, not the 3D model, limit the yaw", "[.figures]") {
    static const slface::LandmarkDetector landmarks;
    static const slface::PnpHeadPose pnp;
    for (const std::string head_name : {"makehuman", "cyber1", "cyber2", "cyber3"}) {
        const slface_synth::Head head = slface_synth::load_head(head_name);
        const slface::PnpHeadPose own(own_mean_face(head_name, head));
        const slface_synth::Camera cam = slface_synth::make_camera(640, 480);
        slface_synth::Rng rng(7);
        slface_synth::Shot shot;
        shot.light = slface_synth::random_light(rng);
        shot.background = slface_synth::random_background(rng, 640, 480);
        shot.head_frac = 0.38;
        slface::FaceTracker tracker;
        Bins mean_face, own_face, refit, fixed;
        for (int i = 0; i < 250; ++i) {
            const double yaw = 80 * std::sin(2 * M_PI * i / 250);
            shot.pose = {yaw, 6 * std::sin(2 * M_PI * 1.7 * i / 250), 0};
            const cv::Mat img = slface_synth::render_shot(head, cam, shot);
            auto face = tracker.next(img);
            if (!face) continue;
            if (face->source == slface::TrackSource::profile) {
                const slface::Box b = profile_refit_box(face->box, face->side);
                refit.add(yaw, pnp.estimate(img, landmarks.detect(img, b), b).yaw);
                fixed.add(yaw, face->side * slface::profile_yaw);
                continue;
            }
            const slface::FaceLandmarks lm = landmarks.detect(img, face->box);
            if (!tracker.update(lm)) continue;  // refit by the tracker next frame
            mean_face.add(yaw, pnp.estimate(img, lm, face->box).yaw);
            own_face.add(yaw, own.estimate(img, lm, face->box).yaw);
        }
        std::printf("%s: pnp%s\n  own 3D%s\n  profile frames: refit%s\n  fixed %g%s\n", head_name.c_str(),
                    mean_face.str().c_str(), own_face.str().c_str(), refit.str().c_str(), slface::profile_yaw,
                    fixed.str().c_str());
        std::fflush(stdout);
    }
}

// ProfileYaw, the approximate yaw of a profile box (models/profile_yaw.txt), on renders made here
// (another seed and image size than its training grid; the same four heads, so this is not a
// figure for an unseen head: docs/RESULTS.md has the leave-one-head-out one).
namespace {

struct ProfileShot {
    double yaw;
    cv::Mat image;
    std::optional<slface::ProfileDetection> box;
};

std::vector<ProfileShot> profile_shots(const std::string& head_name, const std::vector<double>& yaws, std::uint64_t seed) {
    static const slface::ProfileDetector profiles;
    const slface_synth::Head head = slface_synth::load_head(head_name);
    const slface_synth::Camera cam = slface_synth::make_camera(800, 600);
    slface_synth::Rng rng(seed);
    std::vector<ProfileShot> out;
    for (const double yaw : yaws) {
        slface_synth::Shot shot;
        shot.light = slface_synth::random_light(rng);
        shot.background = slface_synth::random_background(rng, 800, 600);
        shot.head_frac = rng.uniform(0.3, 0.42);
        shot.pose = {yaw, rng.uniform(-8, 8), rng.uniform(-5, 5)};
        ProfileShot p{yaw, slface_synth::render_shot(head, cam, shot), std::nullopt};
        p.box = slface::profile_box_as_tracked(profiles, p.image, yaw < 0 ? -1 : 1);
        out.push_back(std::move(p));
    }
    return out;
}

}  // namespace

TEST_CASE("the profile box's yaw follows the turn on renders and is mirror-symmetric", "[synth]") {
    const slface::ProfileYaw model;  // the shipped one
    const std::vector<double> yaws = {45, 50, 55, 60, 65, 70, 75, 80, -45, -50, -55, -60, -65, -70, -75, -80};
    double error = 0, fixed = 0;
    int found = 0;
    for (const auto& shot : profile_shots("makehuman", yaws, 21)) {
        if (!shot.box) continue;
        ++found;
        const double yaw = model.estimate(shot.image, shot.box->box, shot.box->side);
        INFO("true " << shot.yaw << ", estimated " << yaw);
        CHECK((yaw > 0) == (shot.yaw > 0));
        error += std::fabs(yaw - shot.yaw);
        fixed += std::fabs(shot.box->side * slface::profile_yaw - shot.yaw);
        // The mirror image with the mirrored box and the other side: the same patch up to the
        // box's rounding to whole pixels (which moves the estimate by up to about 3 degrees),
        // the opposite angle.
        cv::Mat mirror;
        cv::flip(shot.image, mirror, 1);
        slface::Box b = shot.box->box;
        b.x = float(mirror.cols) - b.x - b.width;
        CHECK(model.estimate(mirror, b, -shot.box->side) == Approx(-yaw).margin(4.0));
    }
    INFO(found << " of " << yaws.size() << " renders with a profile box; MAE " << error / std::max(1, found)
               << " (the fixed " << slface::profile_yaw << ": " << fixed / std::max(1, found) << ")");
    REQUIRE(found >= 10);
    CHECK(error / found <= 8.0);
    CHECK(error < 0.7 * fixed);
}

TEST_CASE("a profile yaw model trains, saves, loads, and refuses bad files with a reason naming them", "[synth]") {
    const auto dir = slface_test::scratch_dir("profile_yaw_model");
    std::vector<std::vector<float>> x;
    std::vector<double> y;
    std::vector<ProfileShot> kept;
    for (auto& shot : profile_shots("makehuman", {30, 40, 50, 60, 70, 80, -35, -45, -55, -65, -75, -85}, 5))
        if (shot.box) {
            x.push_back(slface::ProfileYaw::features(shot.image, shot.box->box, shot.box->side));
            y.push_back(std::fabs(shot.yaw));
            kept.push_back(std::move(shot));
        }
    REQUIRE(x.size() >= 6);
    CHECK(x.front().size() == 900);
    const slface::ProfileYaw trained = slface::ProfileYaw::train(x, y, 10.0);
    // Ridge regression with a small penalty on few samples nearly interpolates them.
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(trained.abs_yaw(x[i]) == Approx(y[i]).margin(3.0));
    CHECK(trained.min_abs_yaw() == Approx(*std::min_element(y.begin(), y.end())));
    const std::string path = (dir / "py.txt").string();
    std::filesystem::remove(path);
    trained.save(path, {"made by a test"});
    CHECK_THROWS_AS(trained.save(path, {}), slface::Error);  // an existing file is kept
    const slface::ProfileYaw loaded(path);
    for (const auto& shot : kept)
        CHECK(loaded.estimate(shot.image, shot.box->box, shot.box->side) ==
              Approx(trained.estimate(shot.image, shot.box->box, shot.box->side)).margin(1e-4));
    CHECK(loaded.lambda() == 10.0);

    std::ifstream in(path);
    std::stringstream whole;
    whole << in.rdbuf();
    const std::string text = whole.str();
    const auto bad = [&](const std::string& name, const std::string& content, const std::string& reason) {
        const std::string p = (dir / name).string();
        std::ofstream(p) << content;
        INFO(name);
        try {
            slface::ProfileYaw m(p);
            FAIL("loaded");
        } catch (const slface::Error& e) {
            CHECK(e.code() == slface::ErrorCode::model);
            CHECK(std::string(e.what()).find(p) != std::string::npos);
            CHECK(std::string(e.what()).find(reason) != std::string::npos);
        }
    };
    bad("empty.txt", "", "not a");
    bad("truncated.txt", text.substr(0, text.size() / 2), "a value is missing");
    std::string nan = text;
    nan.replace(nan.find("weights 900\n") + 12, 1, "nan ");
    bad("nan.txt", nan, "weights");
    bad("short.txt", std::string(text).replace(text.find("mean 900"), 8, "mean 899"), "expected 900 values");
    std::string other = text;
    other.replace(other.find("patch 1 48"), 10, "patch 1 64");
    bad("patch.txt", other, "another patch");
    bad("twice.txt", std::string(text).insert(text.find("bias "), "bias 1\n"), "'bias' given twice");
    std::string no_lambda = text;
    no_lambda.erase(no_lambda.find("lambda "), no_lambda.find('\n', no_lambda.find("lambda ")) - no_lambda.find("lambda ") + 1);
    bad("no_lambda.txt", no_lambda, "needs patch, range, lambda");
    bad("magic.txt", "# slface profile yaw v10\n" + text.substr(text.find('\n') + 1), "not a");
    CHECK_THROWS_AS(slface::ProfileYaw((dir / "missing.txt").string()), slface::Error);
    CHECK_THROWS_AS(slface::ProfileYaw::train(x, {1.0}, 10.0), slface::Error);
    CHECK_THROWS_AS(slface::ProfileYaw::train(x, y, 0.0), slface::Error);
}
