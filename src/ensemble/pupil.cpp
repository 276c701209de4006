// The pupil by means of gradients (Timm and Barth 2011) on the darkest 10% of pixels, see
// slface/ensemble.hpp.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr int min_side = 8;             // below this there is no eye to speak of
constexpr int work_width = 50;          // regions wider than this are downscaled to it
constexpr double dark_fraction = 0.10;  // candidate centres: the darkest 10% (paper 4.1.1)
constexpr double gradient_threshold = 0.3;  // keep gradients above mean + 0.3 std (magnitude)

struct Gradient {
    float x, y, gx, gy;  // position and unit gradient
};

}  // namespace

std::optional<Point2> find_pupil(const cv::Mat& gray_eye) {
    if (gray_eye.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "find_pupil: needs an 8-bit grey image (CV_8UC1)");
    if (gray_eye.empty() || gray_eye.cols < min_side || gray_eye.rows < min_side) return std::nullopt;

    // Work on a copy about 50 px wide.
    double scale = 1.0;  // input pixels per work pixel
    cv::Mat work;
    if (gray_eye.cols > work_width) {
        scale = double(gray_eye.cols) / work_width;
        const int h = std::max(min_side, int(std::lround(gray_eye.rows / scale)));
        cv::resize(gray_eye, work, cv::Size(work_width, h), 0, 0, cv::INTER_AREA);
    } else {
        work = gray_eye.clone();
    }
    const double scale_y = double(gray_eye.rows) / work.rows;
    cv::Mat smooth;
    work.convertTo(smooth, CV_32F);
    cv::GaussianBlur(smooth, smooth, cv::Size(3, 3), 0.8, 0.8, cv::BORDER_REFLECT_101);

    // Unit gradients where the gradient is strong.
    cv::Mat gx, gy, mag;
    cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 1.0, 0.0, cv::BORDER_REFLECT_101);
    cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 1.0, 0.0, cv::BORDER_REFLECT_101);
    cv::magnitude(gx, gy, mag);
    cv::Scalar mean, stddev;
    cv::meanStdDev(mag, mean, stddev);
    const double threshold = std::max(1e-3, mean[0] + gradient_threshold * stddev[0]);
    std::vector<Gradient> gradients;
    for (int y = 0; y < mag.rows; ++y)
        for (int x = 0; x < mag.cols; ++x) {
            const float m = mag.at<float>(y, x);
            if (m > threshold) gradients.push_back({float(x), float(y), gx.at<float>(y, x) / m, gy.at<float>(y, x) / m});
        }
    if (gradients.empty()) return std::nullopt;  // uniform (or nearly)

    // Candidate centres: the darkest 10% of the smoothed pixels.
    std::vector<float> values(smooth.begin<float>(), smooth.end<float>());
    const size_t k = std::min(values.size() - 1, size_t(std::floor(dark_fraction * double(values.size()))));
    std::nth_element(values.begin(), values.begin() + long(k), values.end());
    const float dark_limit = values[k];

    double best = -1.0;
    int best_x = -1, best_y = -1;
    for (int cy = 0; cy < smooth.rows; ++cy)
        for (int cx = 0; cx < smooth.cols; ++cx) {
            const float v = smooth.at<float>(cy, cx);
            if (v > dark_limit) continue;
            double sum = 0.0;
            for (const Gradient& g : gradients) {
                const float dx = g.x - float(cx), dy = g.y - float(cy);
                const float n2 = dx * dx + dy * dy;
                if (n2 == 0.0f) continue;
                const float dot = (dx * g.gx + dy * g.gy) / std::sqrt(n2);
                if (dot > 0.0f) sum += double(dot) * dot;
            }
            const double score = (255.0 - v) * sum / double(gradients.size());
            if (score > best) {
                best = score;
                best_x = cx;
                best_y = cy;
            }
        }
    if (best_x < 0 || !(best > 0.0)) return std::nullopt;

    // Back to input pixel coordinates (pixel centres at integers).
    auto back = [](int i, double s, int n) {
        return float(std::clamp((i + 0.5) * s - 0.5, 0.0, double(n - 1)));
    };
    return Point2{back(best_x, scale, gray_eye.cols), back(best_y, scale_y, gray_eye.rows)};
}

}  // namespace v1
}  // namespace slface
