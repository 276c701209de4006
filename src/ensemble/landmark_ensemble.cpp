// The Landmark Ensemble: per group of the 22 points, LEM or dlib (see landmark_ensemble.hpp).
#include "slface/ensemble/landmark_ensemble.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"
#include "slface/ensemble/sys/mouth.hpp"

namespace slface {
inline namespace v1 {

const char* landmark_method_name(LandmarkMethod method) {
    switch (method) {
    case LandmarkMethod::lem: return "lem";
    case LandmarkMethod::dlib: return "dlib";
    case LandmarkMethod::ensemble: return "ensemble";
    }
    return "?";
}

LandmarkMethod parse_landmark_method(const std::string& name) {
    if (name == "lem") return LandmarkMethod::lem;
    if (name == "dlib") return LandmarkMethod::dlib;
    if (name == "ensemble") return LandmarkMethod::ensemble;
    throw Error(ErrorCode::invalid_argument,
                "unknown landmark method '" + name + "' (choose lem, dlib or ensemble)");
}

const char* landmark_group_name(LandmarkGroup group) {
    switch (group) {
    case LandmarkGroup::brows: return "brows";
    case LandmarkGroup::eye_corners: return "eye corners";
    case LandmarkGroup::eyelids: return "eyelids";
    case LandmarkGroup::mouth_corners: return "mouth corners";
    case LandmarkGroup::lips: return "lips";
    }
    return "?";
}

LandmarkGroup landmark_group_of(int point) {
    if (point < 0 || point >= ext_point_count)
        throw Error(ErrorCode::invalid_argument, "extended point index " + std::to_string(point) + " out of 0..21");
    if (point < ext_left_eye) return LandmarkGroup::brows;
    if (point < ext_mouth) {
        const int k = (point - ext_left_eye) % 4;  // e1, e2, e3, e4 of either eye
        return k < 2 ? LandmarkGroup::eye_corners : LandmarkGroup::eyelids;
    }
    return point - ext_mouth < 2 ? LandmarkGroup::mouth_corners : LandmarkGroup::lips;
}

EnsembleTable default_ensemble_table() {
    // From `slface eval-landmarks` (docs/LANDMARKS.md); see the header.
    EnsembleTable t;
    t.best = {LandmarkMethod::dlib, LandmarkMethod::dlib, LandmarkMethod::dlib, LandmarkMethod::dlib,
              LandmarkMethod::dlib};
    return t;
}

namespace {

bool finite(const Point2& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

}  // namespace

LandmarkEnsemble::LandmarkEnsemble(const LandmarkEnsembleOptions& options) : options_(options) {}

EnsembleLandmarks LandmarkEnsemble::locate(const cv::Mat& image, const FaceLandmarks& landmarks) const {
    if (!image.empty() && image.type() != CV_8UC1 && image.type() != CV_8UC3)
        throw Error(ErrorCode::invalid_argument, "LandmarkEnsemble: the image must be 8-bit grey or BGR");

    FaceLandmarks lm = landmarks;
    lm.derive_from_shape();

    std::array<LandmarkMethod, landmark_group_count> want{};
    for (int g = 0; g < landmark_group_count; ++g) {
        switch (options_.method) {
        case LandmarkMethod::lem: want[std::size_t(g)] = LandmarkMethod::lem; break;
        case LandmarkMethod::dlib: want[std::size_t(g)] = LandmarkMethod::dlib; break;
        case LandmarkMethod::ensemble:
            want[std::size_t(g)] = options_.table.best[std::size_t(g)] == LandmarkMethod::lem ? LandmarkMethod::lem
                                                                                              : LandmarkMethod::dlib;
            break;
        }
    }
    auto asks_lem = [&](LandmarkGroup g) { return want[std::size_t(g)] == LandmarkMethod::lem; };

    EnsembleLandmarks out;
    out.points = lm.extended;
    out.source.fill(PointSource::dlib);

    auto take = [&](int point, const Point2& p) {
        if (!finite(p) || !asks_lem(landmark_group_of(point))) return;
        out.points[std::size_t(point)] = p;
        out.source[std::size_t(point)] = PointSource::lem;
    };

    const bool eye_wanted = asks_lem(LandmarkGroup::brows) || asks_lem(LandmarkGroup::eye_corners) ||
                            asks_lem(LandmarkGroup::eyelids);
    const bool mouth_wanted = asks_lem(LandmarkGroup::mouth_corners) || asks_lem(LandmarkGroup::lips);
    if (!image.empty() && (eye_wanted || mouth_wanted)) {
        const FacialRegions regions = facial_regions(lm, image.size());
        if (eye_wanted) {
            const std::pair<const Box*, bool> sides[2] = {{&regions.left_eye, true}, {&regions.right_eye, false}};
            for (const auto& [region, image_left] : sides) {
                const EyeElement e = lem_eye_element(image, *region, image_left);
                const int brow0 = image_left ? ext_left_brow : ext_right_brow;
                const int eye0 = image_left ? ext_left_eye : ext_right_eye;
                // Each part is taken whole or not at all, so a brow is never half LEM, half dlib.
                if (e.brow && std::all_of(e.brow->begin(), e.brow->end(), finite))
                    for (int i = 0; i < 5; ++i) take(brow0 + i, (*e.brow)[std::size_t(i)]);
                if (e.eye && std::all_of(e.eye->begin(), e.eye->end(), finite))
                    for (int i = 0; i < 4; ++i) take(eye0 + i, (*e.eye)[std::size_t(i)]);
            }
        }
        if (mouth_wanted && image.type() == CV_8UC3) {
            const auto m = lem_mouth(image, regions.mouth);
            if (m && std::all_of(m->points.begin(), m->points.end(), finite))
                for (int i = 0; i < 4; ++i) take(ext_mouth + i, m->points[std::size_t(i)]);
        }
    }

    for (int g = 0; g < landmark_group_count; ++g) out.groups[std::size_t(g)].requested = want[std::size_t(g)];
    for (int i = 0; i < ext_point_count; ++i) {
        auto& o = out.groups[std::size_t(landmark_group_of(i))];
        ++o.points;
        if (out.source[std::size_t(i)] == PointSource::lem) ++o.from_lem;
    }
    for (auto& o : out.groups) o.measured = o.requested == LandmarkMethod::dlib || o.from_lem == o.points;
    return out;
}

void draw_landmarks(cv::Mat& bgr, const std::array<Point2, ext_point_count>& points, const LandmarkDrawing& drawing) {
    if (bgr.empty()) return;
    if (bgr.type() != CV_8UC3) throw Error(ErrorCode::invalid_argument, "draw_landmarks: the image must be 8-bit BGR");
    const int radius = drawing.radius > 0 ? drawing.radius : std::max(1, std::max(bgr.cols, bgr.rows) / 250);
    // BGR colours: orange, yellow, green, cyan, magenta.
    const cv::Scalar colours[5] = {{0, 140, 255}, {0, 230, 255}, {60, 220, 60}, {255, 220, 0}, {230, 60, 230}};
    auto colour_of = [&](int i) {
        if (i < ext_right_brow) return colours[0];
        if (i < ext_left_eye) return colours[1];
        if (i < ext_right_eye) return colours[2];
        if (i < ext_mouth) return colours[3];
        return colours[4];
    };
    // Fixed-point drawing (shift 4) so sub-pixel positions are honoured on small images.
    constexpr int shift = 4;
    auto px = [&](int i) {
        const Point2& p = points[std::size_t(i)];
        return cv::Point(int(std::lround(double(p.x) * (1 << shift))), int(std::lround(double(p.y) * (1 << shift))));
    };
    auto ok = [&](int i) { return drawing.shown[std::size_t(i)] && finite(points[std::size_t(i)]); };
    auto line = [&](int a, int b) {
        if (ok(a) && ok(b)) cv::line(bgr, px(a), px(b), colour_of(a), 1, cv::LINE_AA, shift);
    };
    if (drawing.lines) {
        for (int b0 : {int(ext_left_brow), int(ext_right_brow)})
            for (int i = 0; i < 4; ++i) line(b0 + i, b0 + i + 1);
        // Eyes and mouth: left corner - upper - right corner - lower - left corner.
        for (int e0 : {int(ext_left_eye), int(ext_right_eye), int(ext_mouth)}) {
            line(e0 + 0, e0 + 2);
            line(e0 + 2, e0 + 1);
            line(e0 + 1, e0 + 3);
            line(e0 + 3, e0 + 0);
        }
    }
    for (int i = 0; i < ext_point_count; ++i) {
        if (!ok(i)) continue;
        cv::circle(bgr, px(i), (radius + 1) << shift, cv::Scalar(30, 30, 30), cv::FILLED, cv::LINE_AA, shift);
        cv::circle(bgr, px(i), radius << shift, colour_of(i), cv::FILLED, cv::LINE_AA, shift);
    }
}

}  // namespace v1
}  // namespace slface
