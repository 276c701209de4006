// Single-Scale Retinex (Jobson, Rahman and Woodell 1997), see slface/ensemble.hpp.
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

cv::Mat single_scale_retinex(const cv::Mat& gray, double sigma) {
    if (gray.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "single_scale_retinex: needs an 8-bit grey image (CV_8UC1)");
    if (!(sigma > 0.0) || !std::isfinite(sigma))
        throw Error(ErrorCode::invalid_argument, "single_scale_retinex: sigma must be positive and finite");
    if (gray.empty()) return cv::Mat();

    cv::Mat image;
    gray.convertTo(image, CV_32F);
    cv::Mat surround;
    cv::GaussianBlur(image, surround, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT_101);
    cv::Mat log_image, log_surround;
    cv::log(image + 1.0f, log_image);
    cv::log(surround + 1.0f, log_surround);
    const cv::Mat r = log_image - log_surround;

    double lo = 0, hi = 0;
    cv::minMaxLoc(r, &lo, &hi);
    cv::Mat out;
    if (!(hi - lo > 1e-6)) {  // no contrast (uniform, or a single pixel)
        out = cv::Mat(gray.size(), CV_8UC1, cv::Scalar(128));
        return out;
    }
    r.convertTo(out, CV_8UC1, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
    return out;
}

}  // namespace v1
}  // namespace slface
