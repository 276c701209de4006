// The mouth stage of the Landmark Ensemble Method (Luzardo et al. 4.1.1): grey world, pseudo
// hue and LUX luminance, the lip edge image of equations 5-8, lip masks, and m1..m4.
#pragma once

#include <array>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "slface/types.hpp"

namespace slface {
inline namespace v1 {

/// m1 left mouth corner, m2 right corner, m3 upper lip (outer boundary, top), m4 lower lip
/// (outer boundary, bottom), in image coordinates (ExtendedPoint order).
struct MouthPoints {
    std::array<Point2, 4> points{};
};

/// The whole LEM mouth pipeline on the mouth region of facial_regions.
/// Requires: `image` is 8-bit BGR (CV_8UC3), otherwise slface::Error(invalid_argument).
/// Ensures: std::nullopt when the region is empty, tiny, uniform or holds no lip pixels;
/// never throws for any `region`.
SLFACE_API std::optional<MouthPoints> lem_mouth(const cv::Mat& image, const Box& region);

}  // namespace v1
}  // namespace slface
