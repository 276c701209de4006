// What is seen of the face (slface/face/visibility.hpp) and what the pipeline does with it: the
// Occlusion tier's vocabulary, the VisibilityModel on real video with a real occluder pasted over
// it, covered elements' states unknown (one covered eye: the other eye's), flagged poses kept out
// of the whole-video analysis.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "../src/core/image.hpp"
#include "slface/face/face_tracker.hpp"
#include "slface/face/visibility.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

Visibility all_visible() { return Visibility{}; }

Visibility covering(std::initializer_list<FaceRegion> regions) {
    Visibility v = all_visible();
    for (FaceRegion r : regions) v[std::size_t(r)].visible = 0.1f;
    return v;
}

// The pipeline's results for `frames` (25 fps), without state models.
std::vector<FrameResult> analyse(const std::vector<cv::Mat>& frames, bool detect_occlusion = true) {
    AnalyzerOptions options;
    options.detect_occlusion = detect_occlusion;
    options.state_models = "none";
    VideoAnalyzer analyzer(options);
    std::vector<FrameResult> out;
    FrameStream stream(analyzer, [&](const FrameResult& f) { out.push_back(f); });
    for (std::size_t i = 0; i < frames.size(); ++i) stream.push(frames[i], 40.0 * double(i));
    stream.finish();
    return out;
}

}  // namespace

TEST_CASE("region names round-trip and the Occlusion vocabulary is closed", "[visibility]") {
    for (int r = 0; r < face_region_count; ++r) CHECK(parse_region(region_name(FaceRegion(r))) == FaceRegion(r));
    CHECK_FALSE(parse_region("nose"));
    const auto& vocabulary = occlusion_vocabulary();
    CHECK(vocabulary.size() == 32);
    CHECK(std::set<std::string>(vocabulary.begin(), vocabulary.end()).size() == 32);
    CHECK(occlusion_label(all_visible()).empty());
    CHECK(occlusion_label(covering({FaceRegion::mouth})) == "mouth");
    CHECK(occlusion_label(covering({FaceRegion::left_eye, FaceRegion::right_eye})) == "eyes");
    CHECK(occlusion_label(covering({FaceRegion::right_eye, FaceRegion::mouth, FaceRegion::left_brow})) ==
          "mouth + right eye + left brow");
    CHECK(occlusion_label(covering({FaceRegion::face, FaceRegion::mouth})) == "face");
    // Every combination of covered regions has its label in the vocabulary.
    for (int bits = 1; bits < 64; ++bits) {
        Visibility v = all_visible();
        for (int r = 0; r < face_region_count; ++r)
            if (bits & (1 << r)) v[std::size_t(r)].visible = 0.2f;
        CHECK(std::count(vocabulary.begin(), vocabulary.end(), occlusion_label(v)) == 1);
    }
}

TEST_CASE("a covered region's features are unmeasured and the pose is flagged", "[visibility]") {
    const MeasuredParts m = measured_parts(covering({FaceRegion::mouth, FaceRegion::right_brow}));
    CHECK_FALSE(m.mouth);
    CHECK_FALSE(m.right_brow);
    CHECK(m.left_brow);
    CHECK(m.left_eye);
    CHECK(m.right_eye);
    const MeasuredParts none = measured_parts(covering({FaceRegion::face}));
    CHECK_FALSE((none.mouth || none.left_eye || none.right_eye || none.left_brow || none.right_brow));
    CHECK(pose_confidence(all_visible()) == Approx(1.0));
    for (FaceRegion r : {FaceRegion::mouth, FaceRegion::left_eye, FaceRegion::right_eye, FaceRegion::face})
        CHECK(pose_confidence(covering({r})) < pose_trusted);
    CHECK(pose_confidence(covering({FaceRegion::left_brow})) >= pose_trusted);
}

TEST_CASE("flagged poses are bridged between trusted ones, never across a lost face or a long gap", "[visibility]") {
    Track t;
    t.video.fps = 25;
    for (int i = 0; i < 200; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = 40.0 * i;
        f.smoothed = HeadPose{double(i), 0.0, 0.0};
        f.pose = f.smoothed;
        t.frames.push_back(f);
    }
    // 10..14 flagged: bridged. 50..54 flagged but 49 has no face: not bridged.
    // 100..159 flagged: 2.4 s between the trusted ends, longer than the bridge.
    for (int i = 10; i < 15; ++i) t.frames[std::size_t(i)].pose_confidence = 0.2;
    t.frames[49].smoothed.reset();
    for (int i = 50; i < 55; ++i) t.frames[std::size_t(i)].pose_confidence = 0.2;
    for (int i = 100; i < 160; ++i) {
        t.frames[std::size_t(i)].pose_confidence = 0.2;
        t.frames[std::size_t(i)].smoothed = HeadPose{90.0, 0.0, 0.0};  // what the hand made of it
    }
    const auto p = trusted_poses(t);
    REQUIRE(p.size() == 200);
    for (int i = 10; i < 15; ++i) {
        REQUIRE(p[std::size_t(i)]);
        CHECK(p[std::size_t(i)]->yaw == Approx(double(i)));  // the line between 9 and 15
    }
    CHECK_FALSE(p[49]);
    for (int i = 50; i < 55; ++i) CHECK_FALSE(p[std::size_t(i)]);
    for (int i = 100; i < 160; ++i) CHECK_FALSE(p[std::size_t(i)]);
    CHECK(p[99]->yaw == Approx(99.0));
    CHECK(p[160]->yaw == Approx(160.0));
    // The direction segments do not see the flagged 90-degree poses.
    analyze_track(t);
    for (const auto& s : t.directions[std::size_t(Angle::yaw)])
        if (s.start_ms < 160 * 40.0 && s.end_ms > 100 * 40.0) CHECK(s.start_ms >= 160 * 40.0 - 1e-6);
}

TEST_CASE("one covered eye's frames keep the yaw and roll fitted without that eye, less the video's offset", "[visibility]") {
    // A head shaking (yaw 20 sin(i / 8), roll 5 cos(i / 8): a bridge's straight line is not the
    // head's path) and slowly bowing; the fits without the left eye read 3 degrees less yaw, 1
    // less pitch and 2 less roll than the full fit, those without the right eye 4 more yaw, 2
    // more pitch, 1 more roll, on every trusted frame.
    const auto yaw = [](double i) { return 20.0 * std::sin(i / 8.0); };
    const auto roll = [](double i) { return 5.0 * std::cos(i / 8.0); };
    const auto make = [&](int frames) {
        Track t;
        t.video.fps = 25;
        for (int i = 0; i < frames; ++i) {
            TrackFrame f;
            f.index = i;
            f.time_ms = 40.0 * i;
            f.pose = HeadPose{yaw(i), 0.1 * i, roll(i)};
            f.smoothed = f.pose;
            f.visibility = Visibility{};
            f.pose_without_eye[0] = HeadPose{f.pose->yaw - 3.0, f.pose->pitch - 1.0, f.pose->roll - 2.0};
            f.pose_without_eye[1] = HeadPose{f.pose->yaw + 4.0, f.pose->pitch + 2.0, f.pose->roll + 1.0};
            t.frames.push_back(f);
        }
        return t;
    };
    // Frames 100..119: the left eye covered, 130..139 the right one, 150..159 both, 170..179
    // the left eye and the mouth. The full fit follows the hand there (what the points placed
    // under a hand do), the fits without the covered eye still read the head.
    // As the analyzer makes them, a flagged frame has only the fits without its covered eyes.
    const auto cover = [](Track& t, int from, int to, std::initializer_list<FaceRegion> regions) {
        for (int i = from; i < to; ++i) {
            TrackFrame& f = t.frames[std::size_t(i)];
            for (FaceRegion r : regions) (*f.visibility)[std::size_t(r)].visible = 0.0f;
            for (std::size_t k = 0; k < 2; ++k)
                if (!(*f.visibility)[std::size_t(k == 0 ? FaceRegion::left_eye : FaceRegion::right_eye)].covered())
                    f.pose_without_eye[k].reset();
            f.pose_confidence = pose_confidence(*f.visibility);
            f.pose = f.smoothed = HeadPose{90.0, 45.0, 30.0};
        }
    };
    Track t = make(200);
    cover(t, 100, 120, {FaceRegion::left_eye});
    cover(t, 130, 140, {FaceRegion::right_eye});
    cover(t, 150, 160, {FaceRegion::left_eye, FaceRegion::right_eye});
    cover(t, 170, 180, {FaceRegion::left_eye, FaceRegion::mouth});
    // One eye's frames: the yaw and roll of the head itself, through the offset; the pitch
    // bridged (linear between the trusted ends, which is the head's own here).
    const auto p = trusted_poses(t);
    for (int i = 100; i < 140; ++i) {
        if (i >= 120 && i < 130) continue;
        INFO("frame " << i);
        REQUIRE(p[std::size_t(i)]);
        CHECK(p[std::size_t(i)]->yaw == Approx(yaw(i)));
        CHECK(p[std::size_t(i)]->roll == Approx(roll(i)));
        CHECK(p[std::size_t(i)]->pitch == Approx(0.1 * i));
    }
    // Both eyes, or an eye with the mouth: bridged as before (the line between the trusted ends).
    for (int i = 150; i < 180; ++i) {
        if (i >= 160 && i < 170) continue;
        INFO("frame " << i);
        REQUIRE(p[std::size_t(i)]);
        const double a = i < 160 ? 149 : 169, b = i < 160 ? 160 : 180, w = (i - a) / (b - a);
        CHECK(p[std::size_t(i)]->yaw == Approx(yaw(a) + w * (yaw(b) - yaw(a))));
    }
    // The bridged pitch is the line, not the fit's: a hand moving the reduced fit's pitch does
    // not move it.
    Track moved = t;
    for (int i = 100; i < 120; ++i) moved.frames[std::size_t(i)].pose_without_eye[0]->pitch += 20.0;
    CHECK(trusted_poses(moved)[110]->pitch == Approx(11.0));
    // Too few trusted frames with the fit to know the offset (24 < 25): bridged; 25: measured.
    Track short_track = make(36);
    cover(short_track, 8, 18, {FaceRegion::left_eye});
    const auto restore = short_track.frames[0].pose_without_eye[0];
    short_track.frames[0].pose_without_eye[0].reset();
    short_track.frames[1].pose_without_eye[0].reset();
    const auto q = trusted_poses(short_track);
    REQUIRE(q[12]);
    CHECK(q[12]->yaw == Approx(yaw(7) + 5.0 / 11.0 * (yaw(18) - yaw(7))));
    CHECK(std::abs(q[12]->yaw - yaw(12)) > 3.0);  // the line across the shake's peak
    short_track.frames[0].pose_without_eye[0] = restore;
    CHECK(trusted_poses(short_track)[12]->yaw == Approx(yaw(12)));
    // A long run (more than the bridge's 2 s) stays a gap even with one eye covered.
    Track long_run = make(300);
    cover(long_run, 100, 160, {FaceRegion::right_eye});
    CHECK_FALSE(trusted_poses(long_run)[130]);
}

TEST_CASE("on real video the fit without one eye, less the video's offset, follows the full fit", "[visibility][video]") {
    // franck.mp4's first 500 frames (nothing covers the face; the signer talks, nods and
    // turns): every 4th trusted frame has both fits without one eye, and the offset is their
    // median difference from the full fit, as trusted_poses takes it.
    AnalyzerOptions options;
    options.max_frames = 500;
    const Track track = VideoAnalyzer(options).analyze(slface_test::media("franck.mp4"));
    for (std::size_t k = 0; k < 2; ++k) {
        INFO((k == 0 ? "without the left eye" : "without the right eye"));
        std::vector<double> dy, dr;
        std::vector<double> yaws;
        for (const TrackFrame& f : track.frames) {
            if (!f.pose || f.pose_confidence < pose_trusted) continue;
            if (f.index % 4 == 0) CHECK(f.pose_without_eye[k]);
            REQUIRE(f.visibility);
            const auto& v = *f.visibility;
            if (v[std::size_t(FaceRegion::left_eye)].covered() || v[std::size_t(FaceRegion::right_eye)].covered()) continue;
            CHECK(bool(f.pose_without_eye[k]) == (f.index % 4 == 0));
            if (!f.pose_without_eye[k]) continue;
            dy.push_back(f.pose->yaw - f.pose_without_eye[k]->yaw);
            dr.push_back(f.pose->roll - f.pose_without_eye[k]->roll);
            yaws.push_back(f.pose->yaw);
        }
        REQUIRE(dy.size() > 100);
        const auto median = [](std::vector<double> v) {
            std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
            return v[v.size() / 2];
        };
        const double oy = median(dy), orr = median(dr);
        double ey = 0, er = 0, uy = 0;
        std::vector<double> abs_y;
        for (std::size_t i = 0; i < dy.size(); ++i) {
            ey += std::abs(dy[i] - oy);
            er += std::abs(dr[i] - orr);
            uy += std::abs(dy[i]);
            abs_y.push_back(std::abs(dy[i] - oy));
        }
        ey /= double(dy.size());
        er /= double(dy.size());
        uy /= double(dy.size());
        std::sort(abs_y.begin(), abs_y.end());
        const auto [lo, hi] = std::minmax_element(yaws.begin(), yaws.end());
        INFO("offset yaw " << oy << ", roll " << orr << "; after it, yaw MAE " << ey << " (95th percentile "
                           << abs_y[abs_y.size() * 95 / 100] << "), roll MAE " << er << "; before it yaw MAE " << uy
                           << "; the full fit's yaw spans " << *lo << " .. " << *hi);
        // Without the left and the right eye, when written: the yaw's MAE 0.58 and 0.44 degrees
        // (2.2 and 1.7 without the offset), 95th percentile 1.33 and 1.25, the roll's 0.42, 0.63.
        CHECK(ey < 1.0);
        CHECK(abs_y[abs_y.size() * 95 / 100] < 2.5);
        CHECK(er < 1.0);
        CHECK(ey < uy / 2);
        CHECK(*hi - *lo > 10.0);  // the head did turn
    }
}

TEST_CASE("with one eye covered the eye state is the other eye's; with both, unknown", "[visibility][video]") {
    AnalyzerOptions options;
    options.max_frames = 120;
    VideoAnalyzer analyzer(options);
    REQUIRE(analyzer.state_models());
    Track track = analyzer.analyze(slface_test::media("cap13_edit2.mp4"));
    const auto eye = std::size_t(FacialElement::eye);
    const auto lo = std::size_t(feat_eye_openness), ro = lo + 1;
    // Frames 60..79: the image-left eye covered; 80..99: both. The features are what the
    // pipeline makes of a covered eye: unmeasured.
    Track covered = track;
    for (std::size_t i = 60; i < 100; ++i) {
        auto& f = covered.frames[i];
        REQUIRE(f.features);
        REQUIRE(f.visibility);
        (*f.visibility)[std::size_t(FaceRegion::left_eye)].visible = 0.0f;
        (*f.visibility)[std::size_t(FaceRegion::right_eye)].visible = 1.0f;
        f.features->measured[lo] = false;
        f.features->measured[ro] = true;  // (the pipeline may have called it covered: seen here)
        if (i >= 80) {
            (*f.visibility)[std::size_t(FaceRegion::right_eye)].visible = 0.0f;
            f.features->measured[ro] = false;
        }
    }
    estimate_states(covered, *analyzer.state_models());
    // Made by hand: the right eye's openness on both sides, classified as the pipeline would.
    Track mirrored = track;
    for (std::size_t i = 60; i < 80; ++i) {
        auto& f = mirrored.frames[i];
        f.features->value[lo] = f.features->value[ro];
        f.features->measured[lo] = f.features->measured[ro] = true;
        f.visibility = Visibility{};
    }
    estimate_states(mirrored, *analyzer.state_models());
    for (std::size_t i = 60; i < 78; ++i) {  // (the median filter reaches 2 frames into 80..)
        CHECK(covered.frames[i].states[eye].state != unknown_state);
        CHECK(covered.frames[i].states[eye].state == mirrored.frames[i].states[eye].state);
    }
    for (std::size_t i = 82; i < 98; ++i) CHECK(covered.frames[i].states[eye].state == unknown_state);
}

TEST_CASE("the VisibilityModel on real video: quiet on the clean signer, covered under a real occluder", "[visibility][video]") {
    // cap13_edit2.mp4's first 400 frames; from frame 200 to 239 a piece of a real photo (the
    // astronaut's, python3-skimage) rises from below the frame and stays over the mouth and
    // chin, as a hand coming up from the body would.
    cv::VideoCapture video(slface_test::media("cap13_edit2.mp4"));
    REQUIRE(video.isOpened());
    const cv::Mat photo = cv::imread(slface_test::astronaut());
    REQUIRE_FALSE(photo.empty());
    FaceTracker tracker;
    LandmarkDetector detector;
    VisibilityModel model;
    int clean = 0, held = 0, held_covered = 0, eyes_called = 0;
    std::array<int, face_region_count> clean_covered{};
    cv::Mat frame;
    for (int i = 0; i < 400 && video.read(frame); ++i) {
        const auto face = tracker.next(frame);
        if (!face) continue;
        FaceLandmarks lm = detector.detect(frame, face->box);
        tracker.update(lm);
        const bool occluded = i >= 200 && i < 240;
        if (occluded) {
            // The occluder's top edge climbs from the frame's bottom to the nose in 5 frames.
            const Point2 nose = lm.shape[33], chin = lm.shape[8];
            const int w = int(2.2 * (lm.shape[16].x - lm.shape[0].x) / 2);
            const double t = std::min(1.0, (i - 200) / 5.0);
            const int top = int(frame.rows - t * (frame.rows - nose.y - 4));
            const cv::Rect r = cv::Rect(int(chin.x) - w / 2, top, w, frame.rows - top) & cv::Rect(0, 0, frame.cols, frame.rows);
            if (r.area() > 0) {
                cv::Mat piece;
                cv::resize(photo(cv::Rect(180, 300, 140, 200)), piece, r.size());
                piece.copyTo(frame(r));
            }
            lm = detector.detect(frame, face->box);  // the points the predictor places on the occluded frame
        }
        const Visibility v = model.observe(frame, lm);
        if (i < 60) continue;  // the model's warm-up and some margin
        const bool mouth = v[std::size_t(FaceRegion::mouth)].covered();
        if (occluded && i >= 205) {
            ++held;
            held_covered += mouth ? 1 : 0;
            eyes_called += v[std::size_t(FaceRegion::left_eye)].covered() || v[std::size_t(FaceRegion::right_eye)].covered();
        } else if (!occluded && (i < 190 || i >= 260)) {
            ++clean;
            for (int r = 0; r < face_region_count; ++r) clean_covered[std::size_t(r)] += v[std::size_t(r)].covered() ? 1 : 0;
        }
    }
    INFO("clean frames " << clean << "; occluded " << held << ", mouth covered " << held_covered << ", an eye covered "
                          << eyes_called);
    REQUIRE(clean > 250);
    REQUIRE(held == 35);
    for (int r = 0; r < face_region_count; ++r) {
        INFO(region_name(FaceRegion(r)) << " called covered in " << clean_covered[std::size_t(r)] << " clean frames");
        // The target is 2%; this clip's eyes reach 3.3% (docs/RESULTS.md has the figures).
        CHECK(clean_covered[std::size_t(r)] <= clean / 25);
    }
    CHECK(held_covered >= held * 9 / 10);     // the mouth under the photo: covered
    CHECK(eyes_called <= held / 10);          // the eyes stay visible
}

TEST_CASE("the VisibilityModel through a whole clean video with a long laugh stays quiet", "[visibility][video]") {
    // All of franck.mp4 (4800 frames, 3 min 12 s): talking, blinking, nodding, and a 20 s laugh
    // (frames 3612-4108) with the head bowed and turned; nothing covers the face. The band
    // around the face must learn the head's own slow changes (the shoulders, the hair and the
    // background shift behind a moving head), or it stops telling a hand from a head that
    // moved, and every new look of the mouth or the eyes is taken for a hand (the band learnt
    // only its first frames' looks before: 745 of these 4740 frames had a region called covered;
    // 161 now).
    cv::VideoCapture video(slface_test::media("franck.mp4"));
    REQUIRE(video.isOpened());
    FaceTracker tracker;
    LandmarkDetector detector;
    VisibilityModel model;
    cv::Mat frame;
    int frames = 0, any_covered = 0;
    std::array<int, face_region_count> covered{};
    for (int i = 0; video.read(frame); ++i) {
        const auto face = tracker.next(frame);
        if (!face) continue;
        const FaceLandmarks lm = detector.detect(frame, face->box);
        const Visibility v = model.observe(frame, lm);
        tracker.update(lm, v);
        if (i < 60) continue;  // the model's warm-up and some margin
        ++frames;
        bool any = false;
        for (int r = 0; r < face_region_count; ++r) {
            covered[std::size_t(r)] += v[std::size_t(r)].covered() ? 1 : 0;
            any = any || v[std::size_t(r)].covered();
        }
        any_covered += any ? 1 : 0;
    }
    INFO("frames " << frames << ", with a region called covered " << any_covered << "; mouth " << covered[0] << ", eyes "
                   << covered[1] << " / " << covered[2] << ", brows " << covered[3] << " / " << covered[4] << ", face "
                   << covered[5]);
    REQUIRE(frames > 4500);
    CHECK(any_covered <= frames / 20);
}

TEST_CASE("the model's patch sampling gives OpenCV's warpAffine values without its per-call cost", "[visibility]") {
    // detail::warp_linear and detail::nearest_mean stand in for cv::warpAffine (and cv::mean of
    // its result) in the VisibilityModel, which makes 14 such small patches a frame: on a real
    // photo, with the patch sizes, scales and rotations of the model, inside the image, across
    // its borders and outside it, they must give the very same values.
    const cv::Mat bgr = cv::imread(slface_test::grace_hopper());
    REQUIRE(!bgr.empty());
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(grey, CV_32F);
    cv::GaussianBlur(grey, grey, cv::Size(3, 3), 0.8);
    const cv::Mat white(bgr.size(), CV_8U, cv::Scalar(255));
    int cases = 0, partly_outside = 0;
    for (const cv::Size size : {cv::Size(24, 16), cv::Size(26, 12), cv::Size(32, 36), cv::Size(34, 38)}) {
        cv::Mat ellipse(size, CV_8U, cv::Scalar(255));
        cv::ellipse(ellipse, cv::Point(size.width / 2, size.height / 2), cv::Size(size.width / 3, size.height / 3), 0, 0, 360,
                    cv::Scalar(0), -1);
        const cv::Rect inner(size.width / 4, size.height / 4, size.width / 2, size.height / 2);
        for (const double angle : {-0.61, -0.07, 0.0, 0.13, 0.9})
            for (const double step : {0.37, 0.713, 1.0, 2.91})
                for (const cv::Point2d centre : {cv::Point2d(bgr.cols / 2.0 + 0.3, bgr.rows / 2.0 - 0.2), cv::Point2d(3.6, 7.1),
                                                 cv::Point2d(bgr.cols - 2.2, bgr.rows / 3.0), cv::Point2d(-30.0, 40.5)}) {
                    INFO(size.width << "x" << size.height << " angle " << angle << " step " << step << " centre " << centre);
                    const double c = std::cos(angle) * step, s = std::sin(angle) * step;
                    const double u0 = -size.width / 2.0 + 0.5, v0 = -size.height / 2.0 + 0.5;
                    const cv::Matx23d m(c, -s, centre.x + c * u0 - s * v0, s, c, centre.y + s * u0 + c * v0);
                    for (const int border : {cv::BORDER_REPLICATE, cv::BORDER_CONSTANT}) {
                        cv::Mat theirs, mine;
                        cv::warpAffine(grey, theirs, cv::Mat(m), size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, border);
                        detail::warp_linear(grey, m, size, border, mine);
                        REQUIRE(mine.size() == size);
                        REQUIRE(mine.type() == CV_32F);
                        CHECK(cv::norm(mine, theirs, cv::NORM_INF) == 0.0);
                        cv::Mat patch;
                        cv::warpAffine(bgr, patch, cv::Mat(m), size, cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, border);
                        int n = 0;
                        const cv::Scalar centre_mean = detail::nearest_mean(bgr, m, size, inner, border, cv::Mat(), nullptr, n);
                        CHECK(centre_mean == cv::mean(patch(inner)));
                        CHECK(n == inner.area());
                        const cv::Scalar masked = detail::nearest_mean(bgr, m, size, {{0, 0}, size}, border, ellipse, nullptr, n);
                        CHECK(masked == cv::mean(patch, ellipse));
                        CHECK(n == cv::countNonZero(ellipse));
                        ++cases;
                    }
                    // Pixels from outside the image left out, and where they are.
                    cv::Mat patch, inside_theirs, inside_mine, valid;
                    cv::warpAffine(bgr, patch, cv::Mat(m), size, cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
                    cv::warpAffine(white, inside_theirs, cv::Mat(m), size, cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                                   cv::BORDER_CONSTANT);
                    cv::bitwise_and(inside_theirs, ellipse, valid);
                    int n = 0;
                    const cv::Scalar in = detail::nearest_mean(bgr, m, size, {{0, 0}, size}, cv::BORDER_CONSTANT, ellipse, &inside_mine, n);
                    CHECK(cv::norm(inside_mine, inside_theirs, cv::NORM_INF) == 0.0);
                    CHECK(n == cv::countNonZero(valid));
                    if (n > 0) CHECK(in == cv::mean(patch, valid));
                    if (cv::countNonZero(inside_theirs) < size.area()) ++partly_outside;
                }
    }
    CHECK(cases == 4 * 5 * 4 * 4 * 2);
    CHECK(partly_outside >= 100);  // the borders were exercised
}

TEST_CASE("without the occlusion model every region counts as seen, with it the occluder is found", "[visibility][video]") {
    // AnalyzerOptions::detect_occlusion: the same frames (cap13_edit2.mp4's first 260, a piece of
    // a real photo over the mouth and chin from frame 200 to 239) through two analyzers.
    cv::VideoCapture video(slface_test::media("cap13_edit2.mp4"));
    REQUIRE(video.isOpened());
    const cv::Mat photo = cv::imread(slface_test::astronaut());
    REQUIRE_FALSE(photo.empty());
    std::vector<cv::Mat> frames;
    cv::Mat frame;
    while (int(frames.size()) < 260 && video.read(frame)) {
        const int i = int(frames.size());
        if (i >= 200 && i < 240) {
            // Over the lower face of cap13_edit2 (its signer sits still): 90x80 px from the mouth down.
            const cv::Rect r = cv::Rect(frame.cols / 2 - 50, frame.rows / 2 + 5, 100, frame.rows / 2 - 5) & cv::Rect({}, frame.size());
            cv::Mat piece;
            cv::resize(photo(cv::Rect(180, 300, 140, 200)), piece, r.size());
            piece.copyTo(frame(r));
        }
        frames.push_back(frame.clone());
    }
    REQUIRE(frames.size() == 260);
    const std::vector<FrameResult> with = analyse(frames, true), without = analyse(frames, false);
    REQUIRE(with.size() == 260);
    REQUIRE(without.size() == 260);
    int covered_with = 0, covered_without = 0, mouth_measured_without = 0, faces_without = 0;
    for (std::size_t i = 0; i < 260; ++i) {
        if (with[i].face && with[i].face->visibility) covered_with += occlusion_label(*with[i].face->visibility).empty() ? 0 : 1;
        if (!without[i].face) continue;
        ++faces_without;
        REQUIRE(without[i].face->visibility);
        for (const RegionVisibility& r : *without[i].face->visibility) covered_without += r.visible == 1.0f ? 0 : 1;
        if (i >= 205 && i < 240 && measured_parts(*without[i].face->visibility).mouth) ++mouth_measured_without;
        CHECK(without[i].face->pose_confidence == 1.0);
    }
    INFO("frames with something covered: " << covered_with << " with the model; " << faces_without << " faces without it");
    CHECK(covered_with >= 25);  // the occluder, found
    CHECK(faces_without == 260);
    CHECK(covered_without == 0);
    CHECK(mouth_measured_without == 35);  // a mouth state is classified under the occluder
}

// A cut to another person (cap13_edit2.mp4's signer for 6 s, then franck.mp4's, scaled to the
// same size): the tracker finds the new face on the whole frame and starts it as a new one
// (FaceTracker::started_new_face), and the pipeline's visibility model learns its looks afresh
// instead of taking the last person's for this one's (Megamind.avi's cuts between its two
// characters had 108 of its 270 frames called covered; 18 with the reset: docs/RESULTS.md).
TEST_CASE("after a cut to another person nothing is called covered for being unlike the last person") {
    cv::VideoCapture first(slface_test::media("cap13_edit2.mp4")), second(slface_test::media("franck.mp4"));
    std::vector<cv::Mat> frames;
    cv::Mat frame;
    while (frames.size() < 150 && first.read(frame)) frames.push_back(frame.clone());
    REQUIRE(frames.size() == 150);
    const cv::Size size = frames.front().size();
    while (frames.size() < 300 && second.read(frame)) {
        cv::Mat scaled;
        cv::resize(frame, scaled, size, 0, 0, cv::INTER_AREA);
        frames.push_back(scaled);
    }
    REQUIRE(frames.size() == 300);
    const std::vector<FrameResult> out = analyse(frames);
    REQUIRE(out.size() == 300);
    int faces = 0, labelled = 0, detected_at_cut = 0;
    for (std::size_t i = 150; i < 300; ++i) {
        if (!out[i].face) continue;
        ++faces;
        if (i == 150 && out[i].face->source == TrackSource::detected) ++detected_at_cut;
        if (out[i].face->visibility && !occlusion_label(*out[i].face->visibility).empty()) ++labelled;
    }
    INFO(faces << " faces after the cut, " << labelled << " with an occlusion label");
    CHECK(detected_at_cut == 1);  // the cut's frame: found by the detector, not held
    CHECK(faces == 150);
    CHECK(labelled <= 10);  // 6 (franck's own looks at the edge); all 150 without the reset
}
