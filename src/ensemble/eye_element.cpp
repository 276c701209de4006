// The whole LEM eye-and-eyebrow pipeline on one region (paper 4.1.1); see slface/ensemble.hpp.
#include <algorithm>
#include <cmath>

#include "slface/ensemble/sys/lem.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr int min_width = 12, min_height = 12;  // below this no stage measures anything
constexpr double sep_lo = 0.30, sep_hi = 0.62;   // separation row, of the region's height

}  // namespace

EyeElement lem_eye_element(const cv::Mat& image, const Box& region, bool image_left) {
    if (image.type() != CV_8UC3 && image.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "lem_eye_element: needs an 8-bit BGR or grey image");
    EyeElement out;
    if (image.empty()) return out;
    if (!(std::isfinite(region.x) && std::isfinite(region.y) && std::isfinite(region.width) &&
          std::isfinite(region.height)))
        return out;
    // The box's pixels, clipped to the image.
    const double fx0 = std::max(0.0, std::floor(double(region.x))), fy0 = std::max(0.0, std::floor(double(region.y)));
    const double fx1 = std::min(double(image.cols), std::ceil(double(region.x) + region.width));
    const double fy1 = std::min(double(image.rows), std::ceil(double(region.y) + region.height));
    if (!(fx1 - fx0 >= min_width) || !(fy1 - fy0 >= min_height)) return out;
    const cv::Rect r(int(fx0), int(fy0), int(fx1 - fx0), int(fy1 - fy0));

    const cv::Mat ssr = skin_filtered_retinex(image(r), r.width / 8.0);
    // The separation, kept within the rows where the region's layout puts it (the eye line is
    // at 0.68 of the height, the brow at 0.27-0.41): outside them it has found the wrong bands.
    const int lo = int(std::lround(sep_lo * ssr.rows)), hi = int(std::lround(sep_hi * ssr.rows));
    const int sep = std::clamp(brow_eye_separation(ssr).value_or((lo + hi) / 2), lo, hi);

    const auto off = [&](Point2 p, int dy) { return Point2{p.x + float(r.x), p.y + float(r.y + dy)}; };
    if (const auto brow = find_eyebrow(ssr.rowRange(0, sep), image_left)) {
        std::array<Point2, 5> b;
        for (size_t i = 0; i < 5; ++i) b[i] = off(brow->points[i], 0);
        out.brow = b;
    }
    const cv::Mat eye = ssr.rowRange(sep, ssr.rows);
    const auto pupil = find_pupil(eye);
    if (!pupil) return out;
    const auto corners = eye_corners(eye, *pupil);
    if (!corners) return out;
    const auto lids = eyelids(eye, *pupil, corners->first, corners->second);
    if (!lids) return out;
    out.eye = std::array<Point2, 4>{off(corners->first, sep), off(corners->second, sep), off(lids->first, sep),
                                    off(lids->second, sep)};
    return out;
}

}  // namespace v1
}  // namespace slface
