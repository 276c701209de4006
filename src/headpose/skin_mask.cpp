#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/headpose/pose_features.hpp"

namespace slface {
inline namespace v1 {

namespace {

cv::Rect clip(const Box& box, const cv::Size& size) {
    return cv::Rect(int(std::floor(box.x)), int(std::floor(box.y)), int(std::ceil(box.width)), int(std::ceil(box.height))) &
           cv::Rect(0, 0, size.width, size.height);
}

// Where a face is skin: under each eye down to the nose's base, and the nose bridge.
std::vector<cv::Rect> sample_regions(const FaceLandmarks& lm) {
    const auto& s = lm.shape;
    auto rect = [](float x0, float y0, float x1, float y1) {
        return cv::Rect(cv::Point(int(std::min(x0, x1)), int(std::min(y0, y1))), cv::Point(int(std::max(x0, x1)), int(std::max(y0, y1))));
    };
    const float eye_l_bottom = std::max(s[40].y, s[41].y), eye_r_bottom = std::max(s[46].y, s[47].y);
    const float nose_base = s[33].y;
    const float pad_l = 0.15f * (eye_l_bottom - s[37].y), pad_r = 0.15f * (eye_r_bottom - s[43].y);
    const float bridge = 0.25f * std::abs(s[31].x - s[35].x);
    return {rect(s[36].x, eye_l_bottom + pad_l, s[39].x, nose_base),
            rect(s[42].x, eye_r_bottom + pad_r, s[45].x, nose_base),
            rect(s[27].x - bridge, s[27].y, s[27].x + bridge, s[29].y)};
}

struct Gaussian2 {
    double mx = 0, my = 0, ixx = 0, ixy = 0, iyy = 0;  // mean and inverse covariance
    bool fit(const std::vector<cv::Vec2d>& pts, const Gaussian2* previous, double clip_distance) {
        double sx = 0, sy = 0, n = 0;
        std::vector<cv::Vec2d> kept;
        for (const auto& p : pts)
            if (!previous || previous->distance(p) <= clip_distance) kept.push_back(p);
        if (kept.size() < 30) return false;
        for (const auto& p : kept) {
            sx += p[0];
            sy += p[1];
            n += 1;
        }
        mx = sx / n;
        my = sy / n;
        double cxx = 0, cxy = 0, cyy = 0;
        for (const auto& p : kept) {
            cxx += (p[0] - mx) * (p[0] - mx);
            cxy += (p[0] - mx) * (p[1] - my);
            cyy += (p[1] - my) * (p[1] - my);
        }
        // A floor on the spread: a perfectly even patch must not make every other pixel non-skin.
        cxx = cxx / n + 4.0;
        cyy = cyy / n + 4.0;
        cxy /= n;
        const double det = cxx * cyy - cxy * cxy;
        if (det <= 1e-9) return false;
        ixx = cyy / det;
        iyy = cxx / det;
        ixy = -cxy / det;
        return true;
    }
    double distance(const cv::Vec2d& p) const {
        const double dx = p[0] - mx, dy = p[1] - my;
        return std::sqrt(std::max(0.0, dx * dx * ixx + 2 * dx * dy * ixy + dy * dy * iyy));
    }
};

}  // namespace

cv::Mat skin_mask(const cv::Mat& image, const Box& box, const FaceLandmarks& lm, const SkinOptions& options) {
    if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
        throw Error(ErrorCode::invalid_argument, "skin_mask: image must be 8-bit grey or BGR");
    const cv::Rect r = clip(box, image.size());
    if (r.width <= 0 || r.height <= 0) return cv::Mat(0, 0, CV_8UC1);
    const bool colour = image.channels() == 3;
    // Only the box and the sampled patches are converted (this runs on every video frame).
    const std::vector<cv::Rect> patches = sample_regions(lm);
    cv::Rect area = r;
    for (const cv::Rect& p : patches) area |= p;
    area &= cv::Rect(0, 0, image.cols, image.rows);
    cv::Mat ycc_area;
    if (colour) cv::cvtColor(image(area), ycc_area, cv::COLOR_BGR2YCrCb);
    // ycc.at(y, x) in image coordinates, for the pixels within `area`.
    struct Shifted {
        const cv::Mat& m;
        cv::Point o;
        const cv::Vec3b& at(int y, int x) const { return m.at<cv::Vec3b>(y - o.y, x - o.x); }
    } ycc{ycc_area, area.tl()};

    // Sample the face's own skin.
    std::vector<cv::Vec2d> samples;
    for (cv::Rect s : patches) {
        s &= area;
        for (int y = s.y; y < s.y + s.height; ++y)
            for (int x = s.x; x < s.x + s.width; ++x) {
                if (colour) {
                    const cv::Vec3b p = ycc.at(y, x);
                    if (p[0] >= options.min_luma) samples.emplace_back(p[1], p[2]);
                } else {
                    const int v = image.at<uchar>(y, x);
                    if (v >= options.min_luma) samples.emplace_back(v, 0.0);
                }
            }
    }
    Gaussian2 g, refined;
    bool adapted = g.fit(samples, nullptr, 0.0);
    if (adapted && refined.fit(samples, &g, 2.5)) g = refined;
    if (!colour && adapted) {  // one dimension: ignore the second coordinate
        g.iyy = 0;
        g.ixy = 0;
    }

    cv::Mat mask(r.size(), CV_8UC1);
    for (int y = 0; y < r.height; ++y) {
        uchar* out = mask.ptr<uchar>(y);
        for (int x = 0; x < r.width; ++x) {
            bool skin;
            if (colour) {
                const cv::Vec3b p = ycc.at(r.y + y, r.x + x);
                if (p[0] < options.min_luma) skin = false;
                else if (adapted) skin = g.distance({double(p[1]), double(p[2])}) <= options.max_distance;
                else skin = p[1] >= 133 && p[1] <= 173 && p[2] >= 77 && p[2] <= 127;
            } else {
                const int v = image.at<uchar>(r.y + y, r.x + x);
                skin = v >= options.min_luma && (!adapted || g.distance({double(v), 0.0}) <= options.max_distance);
            }
            out[x] = skin ? 255 : 0;
        }
    }
    return mask;
}

SkinFractions non_skin_fractions(const cv::Mat& mask) {
    SkinFractions f;
    if (mask.empty()) return f;
    const int w = mask.cols, h = mask.rows;
    auto fraction = [&](const cv::Rect& part) {
        if (part.area() == 0) return 0.0;
        return 1.0 - double(cv::countNonZero(mask(part))) / double(part.area());
    };
    f.left = fraction({0, 0, w / 2, h});
    f.right = fraction({w / 2, 0, w - w / 2, h});
    f.top = fraction({0, 0, w, h / 2});
    f.bottom = fraction({0, h / 2, w, h - h / 2});
    return f;
}

PoseInputs pose_inputs(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box, const SkinOptions& options) {
    PoseInputs in;
    in.landmarks = landmarks;
    in.box = box;
    in.image_width = image.cols;
    in.image_height = image.rows;
    in.skin = non_skin_fractions(skin_mask(image, box, landmarks, options));
    return in;
}

}  // namespace v1
}  // namespace slface
