// The eye-corner stage of the Landmark Ensemble Method (paper 4.1.1): oriented projections in
// the two sub-regions split at the pupil; see slface/ensemble.hpp.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double angles_deg[] = {-30.0, -15.0, 0.0, 15.0, 30.0};
constexpr double segment_fraction = 0.25;  // segment length, of the region's width
constexpr double row_band = 0.12;          // candidate rows: pupil row +- this times the width
constexpr double column_reach = 0.30;      // candidate columns: at most this times the width from the pupil
constexpr double min_contrast = 4.0;

// Mean of `dark` along the segment from (x, y) of length len at angle a (radians, 0 = toward
// +x when dir is +1, toward -x when dir is -1), clipped to the image; -1 when it is empty.
double projection(const cv::Mat& dark, int x, int y, int dir, double a, double len) {
    const double dx = dir * std::cos(a), dy = std::sin(a);
    double sum = 0.0;
    int n = 0;
    for (int t = 1; t <= int(len); ++t) {
        const int px = int(std::lround(x + t * dx)), py = int(std::lround(y + t * dy));
        if (px < 0 || py < 0 || px >= dark.cols || py >= dark.rows) break;
        sum += dark.at<float>(py, px);
        ++n;
    }
    return n ? sum / n : -1.0;
}

// The corner in columns [x_begin, x_end) with the pupil's side in direction `inward`.
Point2 corner(const cv::Mat& dark, int x_begin, int x_end, int y_begin, int y_end, int inward, double len) {
    double best = -1e30;
    Point2 at{float(x_begin), float(y_begin)};
    for (int y = y_begin; y < y_end; ++y)
        for (int x = x_begin; x < x_end; ++x) {
            double in = -1.0, out = 0.0;
            int n_out = 0;
            for (double deg : angles_deg) {
                const double a = deg * pi / 180.0;
                in = std::max(in, projection(dark, x, y, inward, a, len));
                const double o = projection(dark, x, y, -inward, a, len);
                if (o >= 0.0) {
                    out += o;
                    ++n_out;
                }
            }
            // At the region's edge there is nothing outward: compare with the pixel itself.
            out = n_out ? out / n_out : double(dark.at<float>(y, x));
            if (in < 0.0) continue;
            const double score = in - out;
            if (score > best) {
                best = score;
                at = Point2{float(x), float(y)};
            }
        }
    return at;
}

}  // namespace

std::optional<std::pair<Point2, Point2>> eye_corners(const cv::Mat& gray_eye_region, Point2 pupil) {
    if (gray_eye_region.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "eye_corners: needs an 8-bit grey image (CV_8UC1)");
    if (gray_eye_region.empty() || gray_eye_region.cols < 12 || gray_eye_region.rows < 6) return std::nullopt;
    if (!(std::isfinite(pupil.x) && std::isfinite(pupil.y))) return std::nullopt;
    const int px = int(std::lround(pupil.x)), py = int(std::lround(pupil.y));
    if (px < 3 || px > gray_eye_region.cols - 4 || py < 0 || py >= gray_eye_region.rows) return std::nullopt;
    double vmin = 0, vmax = 0;
    cv::minMaxLoc(gray_eye_region, &vmin, &vmax);
    if (vmax - vmin < min_contrast) return std::nullopt;

    cv::Mat dark;
    gray_eye_region.convertTo(dark, CV_32F);
    const double sigma = std::max(1.0, gray_eye_region.cols / 60.0);
    cv::GaussianBlur(dark, dark, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
    dark = 255.0 - dark;

    const int cols = gray_eye_region.cols, rows = gray_eye_region.rows;
    const double len = std::max(3.0, segment_fraction * cols);
    const int band = std::max(1, int(std::lround(row_band * cols)));
    const int y_begin = std::max(0, py - band), y_end = std::min(rows, py + band + 1);
    // An eye region of facial_regions is 1.2 inter-ocular distances wide and an eye about 0.5:
    // a corner is within 0.3 widths of the pupil; beyond, the nose bridge's shadow or the
    // temple's edge would also end in bright skin.
    const int reach = std::max(3, int(std::lround(column_reach * cols)));
    const Point2 left = corner(dark, std::max(0, px - reach), px - 1, y_begin, y_end, +1, len);
    const Point2 right = corner(dark, px + 2, std::min(cols, px + reach + 1), y_begin, y_end, -1, len);
    return std::make_pair(left, right);
}

}  // namespace v1
}  // namespace slface
