// The Landmark Ensemble Method (LEM, Luzardo et al. section 4.1.1), its first stages: the
// facial-element regions from the base points, Single-Scale Retinex on grey regions, and the
// pupil by means of gradients. Each stage is a plain function that can be used and tested
// alone; each gives a clear result (an empty box, an empty Mat, std::nullopt) for an empty,
// tiny or uniform input instead of failing.
#pragma once

#include <array>
#include <optional>
#include <utility>

#include <opencv2/core/mat.hpp>

#include "slface/face/landmarks.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// Where the LEM looks for each facial element, in image pixels. "Left" and "right" are the
/// sides of the image (left_eye is the signer's right eye), as in BasePoint.
struct FacialRegions {
    Box left_eye;   ///< the image-left eye and its eyebrow
    Box right_eye;  ///< the image-right eye and its eyebrow
    Box mouth;      ///< the mouth, closed or open
};

/// The eye-and-eyebrow and the mouth regions of a face, from its 8 base points only.
///
/// With d the distance between the two eyes' corner centres (the mean of the inner and the
/// outer corner of each eye, base points 1+5 and 2+6), each eye region is centred
/// horizontally on its eye's corner centre c and spans
///     x in [c.x - 0.6 d, c.x + 0.6 d],   y in [c.y - 0.75 d, c.y + 0.35 d]
/// (the brow sits about 0.3-0.45 d above the eye line, its outer end about 0.5 d to the side;
/// the margins leave room for raised brows and a head roll of about 15 degrees). The mouth
/// region is centred horizontally on the mouth corners' centre m and spans
///     x in [m.x - 0.8 d, m.x + 0.8 d],   y in [m.y - 0.45 d, m.y + 0.6 d]
/// (room for a wide smile and a fully open mouth).
///
/// Requires: nothing; any landmarks and any size are accepted.
/// Ensures: every box lies within [0, image.width] x [0, image.height] (it is clipped to the
/// image). A box that does not overlap the image, or any box when the image is empty or the
/// two eye centres are less than 1 px apart (degenerate landmarks), is the empty box
/// {0, 0, 0, 0} (width and height 0). Never throws.
SLFACE_API FacialRegions facial_regions(const FaceLandmarks& landmarks, const cv::Size& image);

/// Single-Scale Retinex (Jobson, Rahman and Woodell 1997) of a grey image:
///     R = log(I + 1) - log(G_sigma * I + 1),
/// G_sigma a Gaussian surround of standard deviation `sigma` pixels (reflected at the border),
/// then R linearly rescaled so that its minimum is 0 and its maximum 255. It removes
/// illumination that varies slowly compared with sigma (shadows, a lit side of the face) and
/// keeps the local contrast of features smaller than sigma (brow, eye, lips). For an eye
/// region of facial_regions (1.2 inter-ocular distances wide), a sigma of an eighth of its
/// width removes most of a strong sideways light (tested: a 0.2-to-1.0 brightness ramp across
/// real eye regions loses at least half, typically 80%, of its column-mean spread); a larger
/// sigma keeps more of the illumination, a smaller one more of the border effect.
///
/// Requires: `gray` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument); `sigma`
/// > 0 and finite (otherwise the same Error).
/// Ensures: the result is CV_8UC1 of the size of `gray`. An empty `gray` gives an empty Mat.
/// A uniform `gray` (or one whose retinex output is constant, e.g. 1x1) gives a uniform 128:
/// there is no contrast to stretch.
SLFACE_API cv::Mat single_scale_retinex(const cv::Mat& gray, double sigma);

/// The centre of the pupil in a grey eye region, by the means-of-gradients transform of Timm
/// and Barth (2011), restricted as in the paper to dark radial patterns: only gradients
/// pointing away from the candidate centre (dark to light) count, and the candidate centres
/// are the darkest 10% of the region's pixels.
///
/// The region is downscaled (area interpolation) to about 50 px wide when wider, smoothed
/// lightly, and its gradients (Sobel) kept where their magnitude exceeds the mean plus 0.3
/// standard deviations, normalised to unit length. For each candidate c the objective is
///     w(c) * mean over gradient pixels x of max(0, d(x, c) . g(x))^2,
/// d(x, c) the unit vector from c to x, g the unit gradient, w(c) = 255 - smoothed intensity
/// at c (darker centres are preferred). The best candidate is returned, in the pixel
/// coordinates of `gray_eye` (x right, y down, the centre of pixel (0, 0) at (0, 0)).
///
/// Best on a region holding one eye and little else (no eyebrow, no hair): a region about
/// 1.5 eye widths wide and 0.8 eye widths high around the eye corners.
///
/// Requires: `gray_eye` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: returns std::nullopt when the region is empty or smaller than 8x8 pixels, or when
/// it has no gradient (uniform); otherwise a point inside the region,
/// 0 <= x <= cols - 1, 0 <= y <= rows - 1.
SLFACE_API std::optional<Point2> find_pupil(const cv::Mat& gray_eye);

/// The row that separates the eyebrow from the eye in a grey eye-and-eyebrow region (paper
/// 4.1.1): the brow and the eye are dark horizontal bands, the skin between them a bright one.
/// The vertical projection (the mean of each row) is smoothed with a Gaussian of standard
/// deviation max(1, rows / 40) rows; among its strict local minima the two of lowest value
/// are taken, and the result is the row of the global maximum of the projection between them.
/// Rows above the result form the brow RoI, the result and the rows below it the eye RoI.
///
/// Requires: `gray_region` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: std::nullopt when the region is empty, has fewer than 8 rows or 4 columns, or its
/// smoothed projection has fewer than two local minima (e.g. uniform); otherwise a row
/// 0 < row < rows - 1, strictly between the two minima.
SLFACE_API std::optional<int> brow_eye_separation(const cv::Mat& gray_region);

/// The 5 eyebrow points b1..b5, from the image's left to its right, in the pixel coordinates
/// of the brow region (x right, y down, the centre of pixel (0, 0) at (0, 0)).
struct BrowPoints {
    std::array<Point2, 5> points{};
};

/// The eyebrow in a grey brow RoI (the part of an eye region above brow_eye_separation), as
/// in the paper (4.1.1). On the region smoothed with a 3x3 Gaussian:
///  - seed: the column of the global maximum of the horizontal projection of the darkness
///    255 - I (the darkest column mean, itself smoothed over 3 columns), searched in the
///    central 80% of the columns (the borders hold hair and the region's edge); in that column
///    the darkest pixel;
///  - path: from the seed, one pixel per column toward the left and toward the right edge; at
///    each step, of the 3 pixels of the next column in rows y-1, y, y+1 (a 1x3 window), the one
///    of the lowest absolute intensity difference to the current pixel (ties: the same row);
///  - on each of the two paths the cumulative intensity I (of the smoothed region, as the
///    paper says, not the darkness 255 - I: with the darkness the levels fall well inside the
///    brow) from the seed to the edge, scaled to [0, 1] (divided by its total): the inner end
///    is the first path pixel where it reaches 0.35, the outer end the first where it reaches
///    0.45 (the inner end is on the side of the nose: on the right for the brow of the
///    image-left eye, `inner_on_right` true).
/// The 5 points: the outer end, the path pixel at the column half-way between the outer end
/// and the seed, the seed, the path pixel half-way between the seed and the inner end, the
/// inner end; then ordered from the image's left to its right (b1 is the outer end when
/// `inner_on_right`, the inner end otherwise). All 5 lie on the path.
///
/// Requires: `gray_brow_region` is CV_8UC1 (otherwise slface::Error,
/// ErrorCode::invalid_argument).
/// Ensures: std::nullopt when the region is empty, smaller than 10 columns or 4 rows, or has
/// no contrast (max - min < 4 grey levels, e.g. uniform); otherwise 5 points inside the region
/// with non-decreasing x.
SLFACE_API std::optional<BrowPoints> find_eyebrow(const cv::Mat& gray_brow_region, bool inner_on_right);

/// The two corners of an eye, by oriented projections, in a grey eye RoI (the part of an eye
/// region below brow_eye_separation) given the pupil in it (e.g. from find_pupil), left corner
/// first, in the pixel coordinates of the region.
///
/// The region (smoothed with a Gaussian of standard deviation max(1, cols / 60)) is split at the
/// pupil's column. In each sub-region, for each candidate pixel p, oriented projections are
/// the mean darkness 255 - I along segments of length L = 0.25 cols starting at p, at the
/// angles -30, -15, 0, 15 and 30 degrees from the horizontal, pointing toward the pupil's side
/// ("inward") and away from it ("outward"). The score is
///     max over the angles of the inward projections - mean of the outward projections,
/// high where a dark wedge (the eyelids meeting) ends in bright skin: the corner is the
/// global maximum of the score in the sub-region. Candidates are the pixels of the sub-region
/// at least 2 and at most 0.3 cols columns from the pupil's column (an eye region is 1.2
/// inter-ocular distances wide, an eye about 0.5: farther out the nose bridge's shadow ends in
/// bright skin too), within 0.12 cols of the pupil's row; segments are clipped to the region.
///
/// Requires: `gray_eye_region` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: std::nullopt when the region is empty or smaller than 12x6 pixels, has no contrast
/// (max - min < 4 grey levels), or the pupil is not inside it with at least 3 columns on each
/// side; otherwise two points inside the region, the first left of the pupil, the second right.
SLFACE_API std::optional<std::pair<Point2, Point2>> eye_corners(const cv::Mat& gray_eye_region, Point2 pupil);

/// The non-skin pixels of an eye-and-eyebrow region (BGR) that the LEM ignores: background and
/// hair at the region's border, never the brow, the lashes or the iris (which are not
/// skin-coloured either). The skin model is fitted on the region itself: the median and the
/// robust spread (1.4826 MAD, at least 2.5 levels) of Cr and Cb (YCrCb) over the pixels of the
/// central band (x in [0.15, 0.85] of the width, y from 0.15 of the height down) less its darkest
/// 30% (brow, eye). A pixel is weakly non-skin when its chroma lies beyond 2 spreads of that
/// median (elliptic distance), strongly beyond 3.5. The connected components (8-neighbours) of
/// the weakly non-skin pixels that touch the region's border and hold a strongly non-skin pixel
/// are removed (the hysteresis takes the blend of hair and skin at a hairline too), and of them
/// only the pixels outside the central band: a brow or an eye inside the band is kept whatever
/// its colour (how often it removes dlib's points: docs/LANDMARKS.md).
///
/// Requires: `bgr_region` is CV_8UC3 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: CV_8UC1 of the region's size, 255 where a pixel is removed, 0 elsewhere; all 0 for
/// a region smaller than 4x4 or of uniform colour. Every removed pixel is outside the band.
SLFACE_API cv::Mat eye_region_non_skin(const cv::Mat& bgr_region);

/// The grey image the LEM's eye stages search: the Single-Scale Retinex (single_scale_retinex,
/// standard deviation `sigma`) of the region's grey, with the pixels of eye_region_non_skin
/// neutralised. The removed pixels take the median grey of the kept ones before the retinex
/// (a dark hair fringe does not darken the brow's surround) and the median retinex value of the
/// kept ones after it, so they are neither dark nor bright and attract no search (brow seed,
/// pupil, corners, separation). A grey region (CV_8UC1) gets the retinex alone.
///
/// Requires: `region` is CV_8UC3 or CV_8UC1, `sigma` > 0 and finite (otherwise slface::Error,
/// ErrorCode::invalid_argument).
/// Ensures: CV_8UC1 of the region's size; an empty region gives an empty Mat; a uniform one a
/// uniform 128.
SLFACE_API cv::Mat skin_filtered_retinex(const cv::Mat& region, double sigma);

/// The eyelids of an eye, e3 on the upper lid and e4 on the lower (first and second), in a grey
/// eye RoI (below brow_eye_separation) given its pupil and corners (find_pupil, eye_corners), in
/// the pixel coordinates of the region. Both lie on the centre column xc, half-way between the
/// corners' midpoint and the pupil (clamped between the corners); w_e is the corner distance.
///
/// The profile: the row means of the columns xc +- 0.15 w_e, smoothed with a Gaussian of
/// standard deviation max(0.7, w_e / 40) rows. Its anchor is the darkest row within 0.25 w_e of
/// the corner line's and the pupil's rows: the iris when the eye is open, the lash line when it
/// is closed. From the anchor upward the upper lid is the nearest local maximum of the profile's
/// fall (bright above, dark below) that reaches half of the strongest fall within 0.45 w_e; from
/// the anchor downward the lower lid the same for the rise (dark above, bright below) within
/// 0.4 w_e; both refined to sub-pixel by a parabola. So an open eye's lids are the edges of the
/// iris band, a closed eye's the two sides of the lash line: h_e / w_e (eq. 15) is small.
///
/// Requires: `gray_eye_region` is CV_8UC1 (otherwise slface::Error, ErrorCode::invalid_argument).
/// Ensures: std::nullopt when the region is empty or smaller than 12x6 pixels, has no contrast
/// (max - min < 4 grey levels), a point is not finite, or the right corner is not right of the
/// left one by at least 4 px; otherwise two points inside the region, the upper first, with
/// upper.y <= lower.y.
SLFACE_API std::optional<std::pair<Point2, Point2>> eyelids(const cv::Mat& gray_eye_region, Point2 pupil,
                                                            Point2 left_corner, Point2 right_corner);

/// The LEM points of one eye-and-eyebrow region, in image coordinates (x right, y down).
/// Either part is std::nullopt when its stage could not measure it (region empty, tiny or
/// uniform, no pupil, no separation...).
struct EyeElement {
    /// b1..b5, from the image's left to its right (ExtendedPoint order).
    std::optional<std::array<Point2, 5>> brow;
    /// e1 left corner, e2 right corner, e3 upper eyelid, e4 lower eyelid (ExtendedPoint order).
    std::optional<std::array<Point2, 4>> eye;
};

/// The whole LEM eye-and-eyebrow pipeline on one region of facial_regions: skin_filtered_retinex
/// (sigma = an eighth of the region's width), brow_eye_separation (kept within rows [0.30, 0.62]
/// of the region's height, where the region's layout puts it; its middle when there is none),
/// find_eyebrow above the separation, find_pupil, eye_corners and eyelids below it. `image_left`
/// is true for the image-left eye (FacialRegions::left_eye: the brow's inner end is on its right).
/// Requires: `image` is 8-bit BGR (CV_8UC3) or grey (CV_8UC1; the skin filter is then skipped),
/// otherwise slface::Error(invalid_argument). Never throws for any `region` (an empty or
/// out-of-image box, or one whose part inside the image is smaller than 12x12 pixels, gives an
/// EyeElement with both parts std::nullopt; a uniform image too).
/// Ensures: the points are in image coordinates, on the pixels of the box (widened to whole
/// pixels, clipped to the image); `eye` is set only when pupil, corners and lids were all found.
/// Measured (tests/ensemble.test.cpp, against dlib on 14 real faces): e1 0.10, e2 0.12, e3 0.06,
/// e4 0.07 inter-ocular distances mean error; on cap13_edit2.mp4 h_e / w_e is about 0.17 with
/// the eyes closed and 0.29 open.
SLFACE_API EyeElement lem_eye_element(const cv::Mat& image, const Box& region, bool image_left);

}  // namespace v1
}  // namespace slface
