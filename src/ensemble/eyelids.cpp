// The eyelid stage of the LEM (e3 upper lid, e4 lower lid): the edges of the dark band (iris
// and lashes, or only the lash line when the eye is closed) on the vertical profile of the
// eye's centre columns; see slface/ensemble.hpp.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr double min_contrast = 4.0;
constexpr double column_half_width = 0.15;  // profile columns: centre +- this times the eye width
constexpr double anchor_reach = 0.25;       // the dark anchor: within this (eye widths) of the eye line
constexpr double upper_reach = 0.45;        // the upper lid: at most this far above the anchor
constexpr double lower_reach = 0.40;        // the lower lid: at most this far below it
constexpr double edge_fraction = 0.5;       // the nearest edge at least this strong (of the strongest)

// Sub-pixel position of an extremum of d at i (parabola through i-1, i, i+1).
double refine(const std::vector<double>& d, int i) {
    if (i <= 0 || i + 1 >= int(d.size())) return i;
    const double a = d[size_t(i - 1)], b = d[size_t(i)], c = d[size_t(i + 1)];
    const double den = a - 2.0 * b + c;
    if (std::abs(den) < 1e-9) return i;
    return i + std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
}

// From the anchor toward `dir` (-1 up, +1 down) over rows [lo, hi], the nearest local maximum of
// s = dir-signed derivative that is at least edge_fraction of the strongest; -1 when none is > 0.
int nearest_edge(const std::vector<double>& s, int anchor, int dir, int lo, int hi) {
    double strongest = 0.0;
    for (int y = lo; y <= hi; ++y) strongest = std::max(strongest, s[size_t(y)]);
    if (!(strongest > 0.0)) return -1;
    for (int y = anchor; y >= lo && y <= hi; y += dir) {
        const double v = s[size_t(y)];
        if (v < edge_fraction * strongest) continue;
        const double prev = (y - 1 >= lo) ? s[size_t(y - 1)] : -1e30, next = (y + 1 <= hi) ? s[size_t(y + 1)] : -1e30;
        if (v >= prev && v >= next) return y;
    }
    return -1;
}

}  // namespace

std::optional<std::pair<Point2, Point2>> eyelids(const cv::Mat& gray_eye_region, Point2 pupil, Point2 left_corner,
                                                 Point2 right_corner) {
    if (gray_eye_region.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "eyelids: needs an 8-bit grey image (CV_8UC1)");
    const int cols = gray_eye_region.cols, rows = gray_eye_region.rows;
    if (gray_eye_region.empty() || cols < 12 || rows < 6) return std::nullopt;
    for (const Point2& p : {pupil, left_corner, right_corner})
        if (!(std::isfinite(p.x) && std::isfinite(p.y))) return std::nullopt;
    const double we = std::hypot(double(right_corner.x) - left_corner.x, double(right_corner.y) - left_corner.y);
    if (!(right_corner.x > left_corner.x) || we < 4.0) return std::nullopt;
    double vmin = 0, vmax = 0;
    cv::minMaxLoc(gray_eye_region, &vmin, &vmax);
    if (vmax - vmin < min_contrast) return std::nullopt;

    // The centre column: between the corners' midpoint and the pupil, inside the corners.
    const double mid_x = (double(left_corner.x) + right_corner.x) / 2.0;
    const double xc = std::clamp((mid_x + double(pupil.x)) / 2.0, double(left_corner.x), double(right_corner.x));
    const double t = (xc - left_corner.x) / (double(right_corner.x) - left_corner.x);
    const double line_y = left_corner.y + t * (double(right_corner.y) - left_corner.y);
    const int half = std::max(1, int(std::lround(column_half_width * we)));
    const int x0 = std::clamp(int(std::lround(xc)) - half, 0, cols - 1), x1 = std::clamp(int(std::lround(xc)) + half, 0, cols - 1);
    if (!(std::isfinite(line_y))) return std::nullopt;

    // The vertical profile of those columns, smoothed.
    cv::Mat band;
    gray_eye_region.colRange(x0, x1 + 1).convertTo(band, CV_64F);
    cv::Mat means;
    cv::reduce(band, means, 1, cv::REDUCE_AVG, CV_64F);
    const double sigma = std::max(0.7, we / 40.0);
    const int k = 2 * int(std::ceil(3.0 * sigma)) + 1;
    cv::GaussianBlur(means, means, cv::Size(1, k), 0.0, sigma, cv::BORDER_REPLICATE);
    std::vector<double> p(means.begin<double>(), means.end<double>());

    // The anchor: the darkest row near the eye line and the pupil.
    const double a_lo = std::min(line_y, double(pupil.y)) - anchor_reach * we;
    const double a_hi = std::max(line_y, double(pupil.y)) + anchor_reach * we;
    const int ylo = std::clamp(int(std::floor(a_lo)), 0, rows - 1), yhi = std::clamp(int(std::ceil(a_hi)), 0, rows - 1);
    int anchor = ylo;
    for (int y = ylo; y <= yhi; ++y)
        if (p[size_t(y)] < p[size_t(anchor)]) anchor = y;

    // Edge strengths: the upper lid is bright above, dark below (the profile falls going down);
    // the lower lid the reverse.
    std::vector<double> fall(size_t(rows), 0.0), rise(size_t(rows), 0.0);
    for (int y = 1; y + 1 < rows; ++y) {
        const double d = (p[size_t(y + 1)] - p[size_t(y - 1)]) / 2.0;
        fall[size_t(y)] = -d;
        rise[size_t(y)] = d;
    }
    const int up_lo = std::max(1, int(std::floor(anchor - upper_reach * we)));
    const int low_hi = std::min(rows - 2, int(std::ceil(anchor + lower_reach * we)));
    const int up = nearest_edge(fall, anchor, -1, up_lo, std::max(up_lo, anchor));
    const int low = nearest_edge(rise, anchor, +1, std::min(anchor, low_hi), low_hi);
    // Without an edge on a side (the band runs out of the region), the lid is the band's end.
    const double y_up = up >= 0 ? refine(fall, up) : double(up_lo);
    const double y_low = low >= 0 ? refine(rise, low) : double(low_hi);
    return std::make_pair(Point2{float(xc), float(std::clamp(y_up, 0.0, rows - 1.0))},
                          Point2{float(xc), float(std::clamp(std::max(y_low, y_up), 0.0, rows - 1.0))});
}

}  // namespace v1
}  // namespace slface
