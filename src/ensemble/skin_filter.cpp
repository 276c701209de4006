// The skin filter of the LEM's eye-and-eyebrow stage (paper 4.1.1, "non-skin pixels are
// eliminated with a simple skin color filter model"); see slface/ensemble.hpp.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr int min_side = 4;              // smaller regions are left alone
constexpr double max_distance = 3.5;     // robust chroma distance beyond which a pixel is not skin
constexpr double weak_distance = 2.0;    // a removed component grows into pixels beyond this
constexpr double min_spread = 2.5;       // floor of the chroma spread (grey levels of Cr, Cb)
constexpr double dark_excluded = 0.30;   // the darkest 30% do not enter the skin fit (brow, eye)
constexpr double band_x = 0.15;          // protected band: x in [0.15, 0.85] of the width
constexpr double band_top = 0.15;        // and y from 0.15 of the height down

double median_of(std::vector<float> v) {
    if (v.empty()) return 0.0;
    const size_t k = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + long(k), v.end());
    return double(v[k]);
}

bool in_band(int x, int y, int cols, int rows) {
    return x >= int(std::floor(band_x * cols)) && x < int(std::ceil((1.0 - band_x) * cols)) &&
           y >= int(std::floor(band_top * rows));
}

}  // namespace

cv::Mat eye_region_non_skin(const cv::Mat& bgr_region) {
    if (bgr_region.type() != CV_8UC3)
        throw Error(ErrorCode::invalid_argument, "eye_region_non_skin: needs an 8-bit BGR image (CV_8UC3)");
    cv::Mat removed(bgr_region.size(), CV_8UC1, cv::Scalar(0));
    if (bgr_region.cols < min_side || bgr_region.rows < min_side) return removed;
    const int cols = bgr_region.cols, rows = bgr_region.rows;

    cv::Mat ycc;
    cv::cvtColor(bgr_region, ycc, cv::COLOR_BGR2YCrCb);
    // The skin model: median and MAD of Cr and Cb over the protected band's pixels, less its
    // darkest ones (the brow, the lashes and the iris are dark and not skin-coloured).
    std::vector<float> luma;
    for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x)
            if (in_band(x, y, cols, rows)) luma.push_back(float(ycc.at<cv::Vec3b>(y, x)[0]));
    if (luma.size() < 8) return removed;
    std::vector<float> sorted = luma;
    const size_t k = std::min(sorted.size() - 1, size_t(dark_excluded * double(sorted.size())));
    std::nth_element(sorted.begin(), sorted.begin() + long(k), sorted.end());
    const float dark_limit = sorted[k];
    std::vector<float> cr, cb;
    for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x) {
            if (!in_band(x, y, cols, rows)) continue;
            const cv::Vec3b p = ycc.at<cv::Vec3b>(y, x);
            if (float(p[0]) < dark_limit) continue;
            cr.push_back(float(p[1]));
            cb.push_back(float(p[2]));
        }
    if (cr.size() < 8) return removed;
    const double mcr = median_of(cr), mcb = median_of(cb);
    std::vector<float> dcr(cr.size()), dcb(cb.size());
    for (size_t i = 0; i < cr.size(); ++i) {
        dcr[i] = std::abs(cr[i] - float(mcr));
        dcb[i] = std::abs(cb[i] - float(mcb));
    }
    const double scr = std::max(min_spread, 1.4826 * median_of(dcr)), scb = std::max(min_spread, 1.4826 * median_of(dcb));

    // Hysteresis: the weakly non-skin pixels (the blend of hair and skin at a hairline) belong
    // to a component only when it also holds a strongly non-skin one.
    cv::Mat weak(bgr_region.size(), CV_8UC1, cv::Scalar(0)), strong(bgr_region.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x) {
            const cv::Vec3b p = ycc.at<cv::Vec3b>(y, x);
            const double a = (p[1] - mcr) / scr, b = (p[2] - mcb) / scb, d2 = a * a + b * b;
            if (d2 > weak_distance * weak_distance) weak.at<uchar>(y, x) = 255;
            if (d2 > max_distance * max_distance) strong.at<uchar>(y, x) = 255;
        }

    // Only the non-skin components that touch the region's border and hold a strongly non-skin
    // pixel, and of them only the pixels outside the band.
    cv::Mat labels;
    const int n = cv::connectedComponents(weak, labels, 8, CV_32S);
    std::vector<char> has_strong(size_t(std::max(n, 1)), 0);
    for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x)
            if (strong.at<uchar>(y, x)) has_strong[size_t(labels.at<int>(y, x))] = 1;
    std::vector<char> at_border(size_t(std::max(n, 1)), 0);
    for (int x = 0; x < cols; ++x) {
        at_border[size_t(labels.at<int>(0, x))] = 1;
        at_border[size_t(labels.at<int>(rows - 1, x))] = 1;
    }
    for (int y = 0; y < rows; ++y) {
        at_border[size_t(labels.at<int>(y, 0))] = 1;
        at_border[size_t(labels.at<int>(y, cols - 1))] = 1;
    }
    at_border[0] = 0;  // label 0 is skin
    for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x)
            if (at_border[size_t(labels.at<int>(y, x))] && has_strong[size_t(labels.at<int>(y, x))] &&
                !in_band(x, y, cols, rows))
                removed.at<uchar>(y, x) = 255;
    return removed;
}

cv::Mat skin_filtered_retinex(const cv::Mat& region, double sigma) {
    if (region.type() != CV_8UC3 && region.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "skin_filtered_retinex: needs an 8-bit BGR or grey image");
    if (!(sigma > 0.0) || !std::isfinite(sigma))
        throw Error(ErrorCode::invalid_argument, "skin_filtered_retinex: sigma must be positive and finite");
    if (region.empty()) return cv::Mat();
    if (region.type() == CV_8UC1) return single_scale_retinex(region, sigma);

    cv::Mat gray;
    cv::cvtColor(region, gray, cv::COLOR_BGR2GRAY);
    const cv::Mat removed = eye_region_non_skin(region);
    if (cv::countNonZero(removed) == 0 || cv::countNonZero(removed) == removed.rows * removed.cols)
        return single_scale_retinex(gray, sigma);
    const cv::Mat kept = removed == 0;
    // Before the retinex, the removed pixels take the kept pixels' median grey (a dark hair
    // fringe would otherwise darken the surround of the brow); after it, the kept pixels'
    // median retinex value: neither dark nor bright, they attract no search.
    std::vector<float> values;
    for (int y = 0; y < gray.rows; ++y)
        for (int x = 0; x < gray.cols; ++x)
            if (kept.at<uchar>(y, x)) values.push_back(float(gray.at<uchar>(y, x)));
    gray.setTo(cv::Scalar(std::lround(median_of(values))), removed);
    cv::Mat out = single_scale_retinex(gray, sigma);
    values.clear();
    for (int y = 0; y < out.rows; ++y)
        for (int x = 0; x < out.cols; ++x)
            if (kept.at<uchar>(y, x)) values.push_back(float(out.at<uchar>(y, x)));
    out.setTo(cv::Scalar(std::lround(median_of(values))), removed);
    return out;
}

}  // namespace v1
}  // namespace slface
