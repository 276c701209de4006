// The eyebrow stage of the Landmark Ensemble Method (paper 4.1.1): the brow/eye separation row
// from the vertical projection, and the 5 brow points from a 1x3-window path through the
// darkest brow pixel; see slface/ensemble.hpp.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr double inner_level = 0.35;  // cumulative intensity at the inner brow end (paper)
constexpr double outer_level = 0.45;  // and at the outer end
constexpr double min_contrast = 4.0;  // grey levels: below this a region is taken as uniform

// Smooths a 1-D profile with a Gaussian of standard deviation sigma (reflected at the ends).
std::vector<double> smooth_profile(const std::vector<double>& v, double sigma) {
    cv::Mat in(1, int(v.size()), CV_64F, const_cast<double*>(v.data())), out;
    const int k = 2 * int(std::ceil(3.0 * sigma)) + 1;
    cv::GaussianBlur(in, out, cv::Size(k, 1), sigma, 0.0, cv::BORDER_REFLECT_101);
    return std::vector<double>(out.begin<double>(), out.end<double>());
}

// One path from (x0, y0) to the edge in direction dir (+1 right, -1 left): one row per column.
std::vector<int> brow_path(const cv::Mat& s, int x0, int y0, int dir) {
    std::vector<int> rows{y0};
    int y = y0;
    for (int x = x0 + dir; x >= 0 && x < s.cols; x += dir) {
        const float here = s.at<float>(y, x - dir);
        int best = y;
        float best_diff = std::abs(s.at<float>(y, x) - here);
        for (int dy : {-1, 1}) {
            const int yy = y + dy;
            if (yy < 0 || yy >= s.rows) continue;
            const float d = std::abs(s.at<float>(yy, x) - here);
            if (d < best_diff) {
                best_diff = d;
                best = yy;
            }
        }
        y = best;
        rows.push_back(y);
    }
    return rows;
}

// The index along a path (from the seed) where its cumulative intensity first reaches `level`
// of the total. (Intensity as the paper says; the darkness 255 - I, also tried, reaches the
// levels well inside the brow: its ends were 0.33 / 0.28 inter-ocular distances from dlib's,
// against 0.26 / 0.21 with the intensity, on the 14 test faces.)
size_t cumulative_index(const cv::Mat& s, int x0, int dir, const std::vector<int>& rows, double level) {
    std::vector<double> cum(rows.size());
    double total = 0.0;
    for (size_t i = 0; i < rows.size(); ++i) {
        total += double(s.at<float>(rows[i], x0 + dir * int(i)));
        cum[i] = total;
    }
    if (total <= 0.0) return rows.size() - 1;
    for (size_t i = 0; i < rows.size(); ++i)
        if (cum[i] / total >= level) return i;
    return rows.size() - 1;
}

}  // namespace

std::optional<int> brow_eye_separation(const cv::Mat& gray_region) {
    if (gray_region.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "brow_eye_separation: needs an 8-bit grey image (CV_8UC1)");
    if (gray_region.empty() || gray_region.rows < 8 || gray_region.cols < 4) return std::nullopt;

    cv::Mat means;
    cv::reduce(gray_region, means, 1, cv::REDUCE_AVG, CV_64F);
    std::vector<double> p(means.begin<double>(), means.end<double>());
    p = smooth_profile(p, std::max(1.0, gray_region.rows / 40.0));

    constexpr double eps = 1e-6;  // flat stretches are no minima
    std::vector<int> minima;
    for (int i = 1; i + 1 < int(p.size()); ++i) {
        // a strict minimum, or the first row of a flat-bottomed one
        if (!(p[i] < p[i - 1] - eps)) continue;
        int j = i;
        while (j + 1 < int(p.size()) && std::abs(p[j + 1] - p[i]) <= eps) ++j;
        if (j + 1 < int(p.size()) && p[j + 1] > p[i] + eps) minima.push_back((i + j) / 2);
        i = j;
    }
    if (minima.size() < 2) return std::nullopt;
    std::sort(minima.begin(), minima.end(), [&](int a, int b) { return p[a] < p[b]; });
    const int lo = std::min(minima[0], minima[1]), hi = std::max(minima[0], minima[1]);
    int best = lo + 1;
    for (int i = lo + 1; i < hi; ++i)
        if (p[i] > p[best]) best = i;
    return best;
}

std::optional<BrowPoints> find_eyebrow(const cv::Mat& gray_brow_region, bool inner_on_right) {
    if (gray_brow_region.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "find_eyebrow: needs an 8-bit grey image (CV_8UC1)");
    if (gray_brow_region.empty() || gray_brow_region.cols < 10 || gray_brow_region.rows < 4) return std::nullopt;
    double vmin = 0, vmax = 0;
    cv::minMaxLoc(gray_brow_region, &vmin, &vmax);
    if (vmax - vmin < min_contrast) return std::nullopt;

    cv::Mat s;
    gray_brow_region.convertTo(s, CV_32F);
    cv::GaussianBlur(s, s, cv::Size(3, 3), 0.0, 0.0, cv::BORDER_REFLECT_101);

    // Seed column: the darkest column (the maximum of the darkness projection) in the central 80%.
    cv::Mat cols;
    cv::reduce(s, cols, 0, cv::REDUCE_AVG, CV_64F);
    std::vector<double> proj(cols.begin<double>(), cols.end<double>());
    for (double& v : proj) v = 255.0 - v;
    proj = smooth_profile(proj, 1.0);
    const int margin = s.cols / 10;
    int x0 = margin;
    for (int x = margin; x < s.cols - margin; ++x)
        if (proj[x] > proj[x0]) x0 = x;
    // Seed row: the darkest pixel of that column.
    int y0 = 0;
    for (int y = 1; y < s.rows; ++y)
        if (s.at<float>(y, x0) < s.at<float>(y0, x0)) y0 = y;

    const std::vector<int> left = brow_path(s, x0, y0, -1), right = brow_path(s, x0, y0, +1);
    const int inner_dir = inner_on_right ? +1 : -1;
    const std::vector<int>& inner_path = inner_on_right ? right : left;
    const std::vector<int>& outer_path = inner_on_right ? left : right;
    const int i_in = int(cumulative_index(s, x0, inner_dir, inner_path, inner_level));
    const int i_out = int(cumulative_index(s, x0, -inner_dir, outer_path, outer_level));

    // A point of a path, `i` steps from the seed.
    auto at = [&](const std::vector<int>& path, int dir, int i) {
        return Point2{float(x0 + dir * i), float(path[size_t(i)])};
    };
    std::array<Point2, 5> from_outer = {at(outer_path, -inner_dir, i_out), at(outer_path, -inner_dir, i_out / 2),
                                        Point2{float(x0), float(y0)}, at(inner_path, inner_dir, i_in / 2),
                                        at(inner_path, inner_dir, i_in)};
    BrowPoints out;
    for (int k = 0; k < 5; ++k) out.points[size_t(k)] = from_outer[size_t(inner_on_right ? k : 4 - k)];
    return out;
}

}  // namespace v1
}  // namespace slface
