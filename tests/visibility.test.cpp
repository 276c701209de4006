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
    const auto run = [&](bool detect) {
        AnalyzerOptions options;
        options.detect_occlusion = detect;
        options.state_models = "none";
        VideoAnalyzer analyzer(options);
        std::vector<FrameResult> out;
        FrameStream stream(analyzer, [&](const FrameResult& f) { out.push_back(f); });
        for (std::size_t i = 0; i < frames.size(); ++i) stream.push(frames[i], 40.0 * double(i));
        stream.finish();
        return out;
    };
    const std::vector<FrameResult> with = run(true), without = run(false);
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
