// The mouth stage of the Landmark Ensemble Method (Luzardo et al. 4.1.1): grey world, pseudo
// hue and LUX luminance, the lip edge image of equations 5-8, lip masks, and m1..m4.
//
// Each stage is a plain function that can be used and tested alone. Images are BGR (OpenCV's
// order); the float images are single-channel CV_32F. Pixel coordinates inside a region have
// x right, y down, the centre of pixel (0, 0) at (0, 0). Masks are CV_8UC1 with 0 or 255.
#pragma once

#include <array>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// m1 left mouth corner, m2 right corner, m3 upper lip (outer boundary, top), m4 lower lip
/// (outer boundary, bottom), in image coordinates (ExtendedPoint order).
struct MouthPoints {
    std::array<Point2, 4> points{};
};

/// Grey-world colour normalisation (Finlayson, Schiele and Crowley 1998, the "grey world"
/// step): each channel is multiplied by m / m_c, m_c the channel's mean over the image and m
/// the mean of the three channel means, so that the three channels have the same mean. The
/// means are taken over the pixels where `mask` is non-zero, or over the whole image when
/// `mask` is empty (lem_mouth passes oval_mask, so that a background in the region's corners
/// does not tint the face). A channel whose mean is below 1 grey level is left as it is.
///
/// Requires: `bgr` is CV_8UC3; `mask` is empty or CV_8UC1 of the size of `bgr` (otherwise
/// slface::Error, ErrorCode::invalid_argument).
/// Ensures: a CV_8UC3 image of the size of `bgr` (values saturated to 0..255); an empty
/// `bgr` gives an empty Mat; an all-0 mask gives a copy of `bgr`. A grey input (B = G = R) is
/// returned unchanged.
SLFACE_API cv::Mat grey_world(const cv::Mat& bgr, const cv::Mat& mask = cv::Mat());

/// The pseudo hue of equation 4: H = G / R where R > G, otherwise 1; then linearly scaled so
/// that its minimum is 0 and its maximum 1. Lips (redder than skin) have a lower H than the
/// skin around them; teeth, and any pixel with R <= G, have the largest value.
///
/// Requires: `bgr` is CV_8UC3 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: CV_32FC1 of the size of `bgr`, values in [0, 1]; an empty `bgr` gives an empty
/// Mat; where H is constant (a grey or a uniform image) the result is all 0.
SLFACE_API cv::Mat pseudo_hue(const cv::Mat& bgr);

/// The luminance of the LUX colour space (Lievin and Luthon 2004), equation 3:
/// L = (R + 1)^0.6 (G + 1)^0.3 (B + 1)^0.1 - 1, then linearly scaled to [0, 1] (minimum 0,
/// maximum 1).
///
/// Requires: `bgr` is CV_8UC3 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: CV_32FC1 of the size of `bgr`, values in [0, 1]; an empty `bgr` gives an empty
/// Mat; a uniform image gives all 0.
SLFACE_API cv::Mat lux_luminance(const cv::Mat& bgr);

/// The lip edge image of equations 5-8 (after Stillittano et al. 2013), from H and L of the
/// same region (pseudo_hue and lux_luminance):
///     R_top = d/dy (H - L),   R_mid = (d/dy H) L,   R_low = d/dy H,
///     R = R_top - R*_mid - R*_low,
/// R* being R with its values > 0 set to 0, then R linearly scaled to [0, 1]. d/dy is the
/// 3x3 Sobel derivative divided by 8 (a central difference smoothed across 3 columns),
/// reflected at the border. Going down the image, R is large where H falls (-R*_low and
/// -R*_mid, the latter more on bright pixels: skin to the upper lip) and where L falls more
/// than H (R_top: the upper lip to a dark open mouth); it is small where H rises (the lower
/// lip to the chin), so R marks the upper lip's outer edge best.
///
/// Requires: `hue` and `luminance` are CV_32FC1 of the same size (otherwise slface::Error,
/// ErrorCode::invalid_argument).
/// Ensures: CV_32FC1 of that size in [0, 1]; empty inputs, or fewer than 3 rows, give an
/// empty Mat; a constant R (e.g. uniform inputs) gives all 0.
SLFACE_API cv::Mat lip_edge_image(const cv::Mat& hue, const cv::Mat& luminance);

/// The oval the paper uses to rule out lip candidates: the ellipse inscribed in a region of
/// `size`, centred on it, with its axes along the region's edges (semi-axes width / 2 and
/// height / 2). CV_8UC1, 255 inside the ellipse, 0 outside; empty for an empty size.
SLFACE_API cv::Mat oval_mask(const cv::Size& size);

/// Post-processing of a raw lip mask (paper 4.1.1), in this order: morphological closing with
/// a 3x3 disk (OpenCV's 3x3 ellipse: a cross); pixels outside oval_mask(size) set to 0; then,
/// of the 8-connected components, those smaller than 10% of the remaining candidate pixels and
/// those touching the border of the candidate area are removed. The paper's "image border" is
/// read as the oval's rim (oval pixels with a 4-neighbour outside it): after the oval cut, the
/// region's own edge is touched only at four points, while hair, nostrils and the background
/// in the region's corners reach the rim (why: docs/LANDMARKS.md).
///
/// Requires: `raw_mask` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument);
/// any non-zero value counts as a candidate.
/// Ensures: CV_8UC1 of that size with values 0 or 255, a subset of the closed mask inside the
/// oval; an empty input gives an empty Mat, one with no candidate an all-0 mask.
SLFACE_API cv::Mat clean_lip_mask(const cv::Mat& raw_mask);

/// The lip mask from the pseudo hue: pixels whose H is at or below a threshold t, then
/// clean_lip_mask. t is Otsu's threshold (256 bins) of H over the pixels inside oval_mask,
/// lowered, when needed, so that at most 35% of those pixels are lip candidates (Otsu alone
/// puts the shadowed half of a face or a red-lit background with the lips), and raised so that
/// at least 3% are (a tiny mouth). Lips and the dark cavity of an open mouth, both redder
/// than skin, fall below t; the teeth and the skin above it.
///
/// Requires: `hue` is CV_32FC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: CV_8UC1 0/255 of the size of `hue`; empty for an empty `hue`; all 0 where H is
/// constant inside the oval (nothing to separate).
SLFACE_API cv::Mat hue_lip_mask(const cv::Mat& hue);

/// The lip-boundary mask from the edge image R (lip_edge_image): pixels where R exceeds its
/// median over the oval by more than 2 robust standard deviations (1.4826 times the median
/// absolute deviation), then clean_lip_mask. These are the outer boundary of the upper lip,
/// the upper lip's lower edge over an open mouth, and the parts of the lips where H falls.
///
/// Requires: `edges` is CV_32FC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: CV_8UC1 0/255 of the size of `edges`; empty for an empty `edges`; all 0 when R is
/// constant inside the oval.
SLFACE_API cv::Mat edge_lip_mask(const cv::Mat& edges);

/// m1..m4 from the two lip masks of one mouth region, in the region's pixel coordinates
/// shifted by `origin` (pass the region's top-left corner to get image coordinates).
/// `corner_row` is where the mouth corners are expected (for facial_regions, 0.45 / 1.05 of
/// the region's height).
///
///  - The mouth: the 8-connected components of `hue_mask` that have a pixel within 10% of the
///    region's height of `corner_row` (the lips reach the corners' line; a nose shadow or a
///    chin shadow does not), with their holes filled (the teeth and cavity of an open mouth).
///  - m1 and m2 (vertical projection, the count of mouth pixels per column): its first and
///    last column after the columns holding less than 15% of the median non-empty column are
///    dropped from the ends (stray tips); each at the mean row of the mouth pixels of the 2
///    outermost kept columns.
///  - m3 and m4 (horizontal projection, the mouth pixels per row): the top and the bottom row
///    that has a pixel in the central band (the middle third of the columns between m1 and
///    m2), ignoring rows narrower than 25% of the mouth width at the ends (a philtrum or chin
///    shadow hanging from the lips). m3 is then moved to the outer edge of the upper lip seen
///    in `edge_mask` (R is large where H and L fall, skin to lip): when the band has a row of
///    `edge_mask` covering at least 25% of its width within 15% of the mouth height of the top
///    row, m3 is at the centroid row of the band's edge pixels in that window. m4 stays at the
///    bottom row: R leaves the lower lip's outer edge dark (H rises there). Both at the column
///    half-way between m1 and m2.
///
/// Requires: both masks are CV_8UC1 of the same size (otherwise slface::Error,
/// ErrorCode::invalid_argument); `edge_mask` may be all 0.
/// Ensures: std::nullopt when `hue_mask` is empty or holds no mouth (fewer than 4 columns
/// wide, or a single row high); otherwise m1.x < m2.x, m3.y < m4.y, each inside the region
/// (plus `origin`).
SLFACE_API std::optional<MouthPoints> mouth_points(const cv::Mat& hue_mask, const cv::Mat& edge_mask,
                                                   float corner_row, Point2 origin);

/// The whole LEM mouth pipeline on the mouth region of facial_regions: the region (rounded out
/// to whole pixels and clipped to the image) is smoothed with a 3x3 Gaussian, normalised by
/// grey_world (means over oval_mask), turned into pseudo_hue and lux_luminance and
/// lip_edge_image; then hue_lip_mask, edge_lip_mask, and mouth_points with the region's corner as origin and corner_row at 0.45 / 1.05
/// of `region`'s height (where facial_regions puts the corners).
/// Requires: `image` is 8-bit BGR (CV_8UC3), otherwise slface::Error(invalid_argument).
/// Ensures: std::nullopt when the region is empty, tiny (under 8x8 pixels once clipped),
/// uniform or holds no lip pixels; never throws for any `region`.
SLFACE_API std::optional<MouthPoints> lem_mouth(const cv::Mat& image, const Box& region);

}  // namespace v1
}  // namespace slface
