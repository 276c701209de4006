// Internal: image conversions shared by the components (exported for the views library; not
// installed).
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include "slface/core/export.hpp"

namespace slface::detail {

/// `image` as 8-bit grey; shares the data when it already is. Throws Error(invalid_argument)
/// for an empty image or an unsupported type.
SLFACE_API cv::Mat to_gray(const cv::Mat& image);

/// `image` as 8-bit BGR; shares the data when it already is.
SLFACE_API cv::Mat to_bgr(const cv::Mat& image);

/// `image` halved with 2x2 averages (OpenCV's fast INTER_AREA path for a factor of 2), the odd
/// last column or row left out. Throws Error(invalid_argument) under 2x2 pixels.
SLFACE_API cv::Mat halve(const cv::Mat& image);

/// `image` shrunk to `size` by averaging, as cv::resize with INTER_AREA does. Where each pixel
/// of the result would average 16x16 pixels or more (a whole face of a 1920x1080 frame shrunk
/// to the tracker's 24x24 patch), the image is first halved (halve) until it would average
/// fewer than 8x8, then shrunk to `size`. An odd last column or row is left out at each halving,
/// as from a box a pixel or two smaller; against INTER_AREA of the same pixels the result is
/// within 6 grey levels on a real photo (rounding, and each edge pixel of a halving weighted as
/// a whole), its correlation with INTER_AREA's over 0.997 (tests/tracking.test.cpp). OpenCV's
/// general INTER_AREA took 0.9-1 ms on the 470,000 pixels of such a face, about 18% of a
/// 1920x1080 frame's analysis; halving takes a hundredth of it.
SLFACE_API cv::Mat shrink_area(const cv::Mat& image, cv::Size size);

/// cv::warpAffine(src, dst, m, size, INTER_LINEAR | WARP_INVERSE_MAP, border) of a CV_32F
/// single-channel `src` (`m` maps the result's pixels to `src`'s), border BORDER_REPLICATE or
/// BORDER_CONSTANT (0), with the same values: each pixel's source position in OpenCV 4.6's
/// fixed point (1/32 pixel), its weights from the same table, summed in the same order. Made for
/// patches of a few hundred pixels, where OpenCV's per-call cost outweighs the pixels' (the
/// VisibilityModel's); tests/visibility.test.cpp checks it against cv::warpAffine.
/// `dst` is made CV_32F of `size` (at most 1024 wide).
SLFACE_API void warp_linear(const cv::Mat& src, const cv::Matx23d& m, cv::Size size, int border, cv::Mat& dst);

/// The mean colour over `rect` (within the patch) of the patch of `size` (at most 1024 wide) that
///   cv::warpAffine(bgr, patch, m, size, INTER_NEAREST | WARP_INVERSE_MAP, border)
/// would make of an 8-bit BGR `bgr` (border BORDER_REPLICATE or BORDER_CONSTANT, 0), over the
/// pixels where `mask` (CV_8U of `size`, or empty: all) is set, as cv::mean(patch(rect), mask)
/// gives it, without making the patch. With `inside` (BORDER_CONSTANT only) the pixels whose
/// source lies outside `bgr` are left out too, and `inside` receives, over the whole patch, where
/// the sources lie inside (255) and outside (0). Each source pixel is found as OpenCV 4.6 finds it
/// (imgwarp.cpp: the map in fixed point with 10 fractional bits, rounded to nearest;
/// remapNearest's borders) and the mean is the integer sums times 1 / count, as cv::mean makes
/// it: the same values (tests/visibility.test.cpp). `count` receives the pixels counted.
SLFACE_API cv::Scalar nearest_mean(const cv::Mat& bgr, const cv::Matx23d& m, cv::Size size, cv::Rect rect, int border,
                                   const cv::Mat& mask, cv::Mat* inside, int& count);

/// `pixels` in megapixels for messages: "400", "67.2" (to the nearest tenth; a size just over
/// max_image_pixels reads "64.1", never "64.0").
SLFACE_API std::string megapixels_text(std::int64_t pixels);

}  // namespace slface::detail
