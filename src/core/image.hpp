// Internal: image conversions shared by the components (exported for the views library; not
// installed).
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

#include "slface/core/export.hpp"

namespace slface::detail {

/// `image` as 8-bit grey; shares the data when it already is. Throws Error(invalid_argument)
/// for an empty image or an unsupported type.
SLFACE_API cv::Mat to_gray(const cv::Mat& image);

/// `image` as 8-bit BGR; shares the data when it already is.
SLFACE_API cv::Mat to_bgr(const cv::Mat& image);

/// `pixels` in megapixels for messages: "400", "67.2" (to the nearest tenth; a size just over
/// max_image_pixels reads "64.1", never "64.0").
SLFACE_API std::string megapixels_text(std::int64_t pixels);

}  // namespace slface::detail
