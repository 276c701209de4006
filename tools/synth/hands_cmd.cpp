// slface-synth hands: MakeHuman's hand composited over a real video along episodes of known
// kinds, and the truth per frame (the covered fraction of each face region, against the clean
// frame's 68 points found by the library). See hands.hpp for the regions and the episodes.
#include "hands_cmd.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <slface/face/face_tracker.hpp>
#include <slface/face/landmarks.hpp>

#include "hands.hpp"

namespace fs = std::filesystem;

namespace slface_synth {

namespace {

/// The clean frame's 68 points (FaceTracker + LandmarkDetector, as the library tracks a face).
class CleanLandmarks {
public:
    std::optional<Landmarks68> find(const cv::Mat& frame) {
        for (int attempt = 0; attempt < 2; ++attempt) {
            const auto face = tracker_.next(frame);
            if (!face) return std::nullopt;
            const slface::FaceLandmarks lm = detector_.detect(frame, face->box);
            if (!tracker_.update(lm)) continue;  // the track was dropped: look again on this frame
            Landmarks68 p;
            for (size_t i = 0; i < p.size(); ++i) p[i] = cv::Point2f(lm.shape[i].x, lm.shape[i].y);
            return p;
        }
        return std::nullopt;
    }
private:
    slface::FaceTracker tracker_;
    slface::LandmarkDetector detector_;
};

const Episode* episode_at(const std::vector<Episode>& eps, long frame) {
    for (const auto& e : eps)
        if (frame >= e.first && frame <= e.last) return &e;
    return nullptr;
}

/// The hand of one frame of an episode; for `near`, pushed away from the face until it covers
/// none of it.
HandLayer hand_for_frame(const Head& hand, const Episode& ep, long i, const Landmarks68& p, const cv::Size& size, double fps,
                         const cv::Vec3f& skin) {
    HandPlacement where = place_hand(ep, i, p, size, fps);
    HandLayer layer = draw_hand(hand, where, size, skin);
    if (ep.kind != HandKind::near) return layer;
    const auto face = region_polygons(p)[5];
    for (int k = 0; k < 40 && covered_fraction(layer.alpha, face) > 0; ++k) {
        where.anchor_px.x += (ep.side == 0 ? -0.05 : 0.05) * where.length_px;
        layer = draw_hand(hand, where, size, skin);
    }
    return layer;
}

std::string truth_row(long i, const Episode* ep, const std::array<double, region_count>& cov, bool near) {
    char b[256];
    std::snprintf(b, sizeof b, "%ld,%d,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d\n", i, ep ? ep->index : -1,
                  ep ? hand_kind_name(ep->kind) : "none", cov[0], cov[1], cov[2], cov[3], cov[4], cov[5], near ? 1 : 0);
    return b;
}

void write_preview(const fs::path& dir, const std::string& stem, const Episode& ep, const cv::Mat& frame, const Landmarks68& p) {
    cv::Mat img = frame.clone();
    for (const auto& poly : region_polygons(p)) {
        std::vector<cv::Point> q;
        for (const auto& x : poly) q.emplace_back(int(std::lround(x.x)), int(std::lround(x.y)));
        cv::polylines(img, std::vector<std::vector<cv::Point>>{q}, true, cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    }
    char name[128];
    std::snprintf(name, sizeof name, "%s_ep%02d_%s.png", stem.c_str(), ep.index, hand_kind_name(ep.kind));
    fs::create_directories(dir);
    cv::imwrite((dir / name).string(), img);
}

struct Outputs {
    cv::VideoWriter hands, clean;
    fs::path hands_path, clean_path;
};

Outputs open_outputs(const HandsOptions& o, const fs::path& stem, double fps, const cv::Size& size) {
    Outputs out;
    const int fourcc = cv::VideoWriter::fourcc('F', 'F', 'V', '1');
    out.hands_path = o.out / (stem.string() + "_hands.mkv");
    out.hands.open(out.hands_path.string(), cv::CAP_FFMPEG, fourcc, fps, size);
    if (!out.hands.isOpened()) throw std::runtime_error("cannot open " + out.hands_path.string() + " for writing (FFV1)");
    if (o.clean_copy) {
        out.clean_path = o.out / (stem.string() + "_clean.mkv");
        out.clean.open(out.clean_path.string(), cv::CAP_FFMPEG, fourcc, fps, size);
        if (!out.clean.isOpened()) throw std::runtime_error("cannot open " + out.clean_path.string() + " for writing (FFV1)");
    }
    return out;
}

/// Decodes the input and the occluded output side by side: the frames without a hand must be
/// identical (FFV1 is lossless). Returns how many of them are.
long identical_clean_frames(const std::string& input, const fs::path& output, const std::vector<char>& has_hand) {
    cv::VideoCapture a(input), b(output.string());
    cv::Mat fa, fb;
    long same = 0;
    for (size_t i = 0; i < has_hand.size() && a.read(fa) && b.read(fb); ++i)
        if (!has_hand[i] && fa.size() == fb.size() && cv::norm(fa, fb, cv::NORM_INF) == 0) ++same;
    return same;
}

}  // namespace

HandsSummary make_hands(const HandsOptions& o) {
    cv::VideoCapture cap(o.video);
    if (!cap.isOpened()) throw std::runtime_error("cannot open video " + o.video);
    const double fps = cap.get(cv::CAP_PROP_FPS) > 0 ? cap.get(cv::CAP_PROP_FPS) : 25.0;
    long frames = long(cap.get(cv::CAP_PROP_FRAME_COUNT));
    if (o.frames > 0 && (frames <= 0 || o.frames < frames)) frames = o.frames;
    if (frames <= 0) throw std::runtime_error("cannot tell how many frames " + o.video + " has (give --frames N)");
    const std::vector<Episode> eps = plan_episodes(frames, fps, o.seed);
    const Head left = load_hand(), right = mirror_hand(left);
    CleanLandmarks landmarks;
    fs::create_directories(o.out);
    const fs::path stem = fs::path(o.video).stem();
    cv::Mat frame;
    if (!cap.read(frame)) throw std::runtime_error("cannot decode a frame of " + o.video);
    Outputs out = open_outputs(o, stem, fps, frame.size());
    std::string csv = "frame,episode,kind,cov_mouth,cov_left_eye,cov_right_eye,cov_left_brow,cov_right_brow,cov_face,hand_near\n";
    HandsSummary s;
    s.episodes = long(eps.size());
    std::vector<char> has_hand;
    std::optional<cv::Vec3f> skin;
    const auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < frames; ++i) {
        if (i > 0 && !cap.read(frame)) break;
        const Episode* ep = episode_at(eps, i);
        if (!ep) skin.reset();
        const auto p = landmarks.find(frame);
        std::array<double, region_count> cov{};
        bool near = false;
        cv::Mat occluded = frame.clone();
        if (ep && p) {
            if (!skin) skin = cheek_colour(frame, *p) * float(ep->tint);
            const auto rt = std::chrono::steady_clock::now();
            const HandLayer layer = hand_for_frame(ep->mirrored ? right : left, *ep, i, *p, frame.size(), fps, *skin);
            s.render_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - rt).count();
            ++s.rendered;
            composite(occluded, layer);
            const RegionPolygons regions = region_polygons(*p);
            for (int r = 0; r < region_count; ++r) cov[size_t(r)] = covered_fraction(layer.alpha, regions[size_t(r)]);
            near = cv::countNonZero(layer.alpha > 0.0f) > 0;
            if (!o.previews.empty() && i == (ep->hold_first + ep->hold_last) / 2) write_preview(o.previews, stem.string(), *ep, occluded, *p);
        }
        has_hand.push_back(near || occluded.size() != frame.size() || cv::norm(occluded, frame, cv::NORM_INF) > 0 ? 1 : 0);
        if (!p) ++s.no_face;
        out.hands.write(occluded);
        if (o.clean_copy) out.clean.write(frame);
        csv += truth_row(i, ep, cov, near);
        ++s.frames;
    }
    s.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.hands.release();
    out.clean.release();
    {
        std::ofstream t(o.out / "truth.csv", std::ios::binary);
        t << csv;
        if (!t) throw std::runtime_error("cannot write " + (o.out / "truth.csv").string());
    }
    s.hands_path = out.hands_path;
    s.clean_path = out.clean_path;
    for (char h : has_hand) s.hand_free += h ? 0 : 1;
    s.identical = identical_clean_frames(o.video, out.hands_path, has_hand);
    if (!o.clean_copy && s.identical != s.hand_free) {  // the codec was not lossless here: write the clean frames too
        HandsOptions again = o;
        again.clean_copy = true;
        return make_hands(again);
    }
    return s;
}

}  // namespace slface_synth
