// The LEM mouth stage: grey world, pseudo hue, LUX luminance, the lip edge image, lip masks and
// m1..m4 (see slface/ensemble_mouth.hpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "slface/ensemble/sys/mouth.hpp"

namespace slface {
inline namespace v1 {

namespace {

constexpr int min_side = 8;                  // below this there is no mouth to speak of
constexpr double small_component = 0.10;     // paper: components under 10% of the candidates go
constexpr double max_hue_fraction = 0.18;    // at most this share of the oval is lip (hue mask)
constexpr double min_hue_fraction = 0.08;    // at least this share
constexpr double edge_robust_sigmas = 2.0;   // edge mask: median + 2 robust sigmas
constexpr double tip_fraction = 0.15;        // projection ends under 15% of the median column go
constexpr double snap_window = 0.15;         // m3 snaps to an edge within 15% of the mouth height
constexpr double edge_row_fraction = 0.25;   // an edge row covers at least 25% of the band
constexpr double stem_fraction = 0.25;       // m3 / m4 rows are at least 35% of the mouth wide
constexpr double corner_band = 0.10;         // mouth components cross corner_row +- 10% of the rows
// facial_regions puts the mouth corners' line 0.45 / 1.05 of the way down the mouth region.
constexpr double corner_row_share = 0.45 / 1.05;

void require_type(const cv::Mat& m, int type, const char* what) {
    if (m.type() != type) throw Error(ErrorCode::invalid_argument, what);
}

// Linear rescale to [0, 1]; a constant image becomes all 0.
void scale_unit(cv::Mat& m) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(m, &lo, &hi);
    if (!(hi > lo)) {
        m.setTo(0.0f);
        return;
    }
    m.convertTo(m, CV_32F, 1.0 / (hi - lo), -lo / (hi - lo));
}

// Values of a CV_32FC1 image where mask != 0.
std::vector<float> values_in(const cv::Mat& img, const cv::Mat& mask) {
    std::vector<float> v;
    v.reserve(size_t(img.total()));
    for (int y = 0; y < img.rows; ++y) {
        const float* p = img.ptr<float>(y);
        const uchar* m = mask.ptr<uchar>(y);
        for (int x = 0; x < img.cols; ++x)
            if (m[x]) v.push_back(p[x]);
    }
    return v;
}

float quantile(std::vector<float> v, double q) {
    const size_t k = std::min(v.size() - 1, size_t(std::floor(q * double(v.size() - 1) + 0.5)));
    std::nth_element(v.begin(), v.begin() + long(k), v.end());
    return v[k];
}

// Otsu's threshold of values in [lo, hi] (256 bins); returns the upper edge of the last bin
// of the lower class.
float otsu(const std::vector<float>& v, float lo, float hi) {
    constexpr int bins = 256;
    std::vector<double> hist(bins, 0.0);
    const float span = hi - lo;
    for (float x : v) hist[std::clamp(int((x - lo) / span * bins), 0, bins - 1)] += 1.0;
    double total = double(v.size()), sum_all = 0.0;
    for (int i = 0; i < bins; ++i) sum_all += i * hist[i];
    double w0 = 0.0, sum0 = 0.0, best = -1.0;
    int best_i = 0;
    for (int i = 0; i < bins - 1; ++i) {
        w0 += hist[i];
        sum0 += i * hist[i];
        const double w1 = total - w0;
        if (w0 == 0.0 || w1 == 0.0) continue;
        const double m0 = sum0 / w0, m1 = (sum_all - sum0) / w1;
        const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if (between > best) {
            best = between;
            best_i = i;
        }
    }
    return lo + span * float(best_i + 1) / bins;
}

}  // namespace

cv::Mat grey_world(const cv::Mat& bgr, const cv::Mat& mask) {
    if (bgr.empty()) return {};
    require_type(bgr, CV_8UC3, "grey_world: needs an 8-bit BGR image (CV_8UC3)");
    if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != bgr.size()))
        throw Error(ErrorCode::invalid_argument, "grey_world: the mask must be CV_8UC1 of the image's size");
    if (!mask.empty() && cv::countNonZero(mask) == 0) return bgr.clone();
    const cv::Scalar means = cv::mean(bgr, mask);
    const double grey = (means[0] + means[1] + means[2]) / 3.0;
    cv::Scalar gains;
    for (int c = 0; c < 3; ++c) gains[c] = means[c] >= 1.0 ? grey / means[c] : 1.0;
    cv::Mat out;
    cv::multiply(bgr, gains, out, 1.0, CV_8UC3);
    return out;
}

cv::Mat pseudo_hue(const cv::Mat& bgr) {
    if (bgr.empty()) return {};
    require_type(bgr, CV_8UC3, "pseudo_hue: needs an 8-bit BGR image (CV_8UC3)");
    cv::Mat h(bgr.size(), CV_32F);
    for (int y = 0; y < bgr.rows; ++y) {
        const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
        float* o = h.ptr<float>(y);
        for (int x = 0; x < bgr.cols; ++x) {
            const float g = p[x][1], r = p[x][2];
            o[x] = r > g ? g / r : 1.0f;
        }
    }
    scale_unit(h);
    return h;
}

cv::Mat lux_luminance(const cv::Mat& bgr) {
    if (bgr.empty()) return {};
    require_type(bgr, CV_8UC3, "lux_luminance: needs an 8-bit BGR image (CV_8UC3)");
    // A table per channel: L = exp(0.6 ln(R+1) + 0.3 ln(G+1) + 0.1 ln(B+1)) - 1.
    float lb[256], lg[256], lr[256];
    for (int i = 0; i < 256; ++i) {
        const float l = std::log(float(i) + 1.0f);
        lb[i] = 0.1f * l;
        lg[i] = 0.3f * l;
        lr[i] = 0.6f * l;
    }
    cv::Mat lum(bgr.size(), CV_32F);
    for (int y = 0; y < bgr.rows; ++y) {
        const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
        float* o = lum.ptr<float>(y);
        for (int x = 0; x < bgr.cols; ++x) o[x] = std::exp(lb[p[x][0]] + lg[p[x][1]] + lr[p[x][2]]) - 1.0f;
    }
    scale_unit(lum);
    return lum;
}

cv::Mat lip_edge_image(const cv::Mat& hue, const cv::Mat& luminance) {
    require_type(hue, CV_32FC1, "lip_edge_image: hue must be CV_32FC1");
    require_type(luminance, CV_32FC1, "lip_edge_image: luminance must be CV_32FC1");
    if (hue.size() != luminance.size())
        throw Error(ErrorCode::invalid_argument, "lip_edge_image: hue and luminance differ in size");
    if (hue.empty() && luminance.empty()) return {};
    if (hue.rows < 3) return {};
    cv::Mat dh, dhl;
    cv::Sobel(hue, dh, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT_101);
    cv::Sobel(hue - luminance, dhl, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT_101);
    cv::Mat mid = dh.mul(luminance);
    cv::Mat mid_neg = cv::min(mid, 0.0f), low_neg = cv::min(dh, 0.0f);
    cv::Mat r = dhl - mid_neg - low_neg;
    scale_unit(r);
    return r;
}

cv::Mat oval_mask(const cv::Size& size) {
    if (size.width <= 0 || size.height <= 0) return {};
    cv::Mat m(size, CV_8UC1, cv::Scalar(0));
    const double cx = (size.width - 1) / 2.0, cy = (size.height - 1) / 2.0;
    const double ax = size.width / 2.0, ay = size.height / 2.0;
    for (int y = 0; y < size.height; ++y) {
        uchar* p = m.ptr<uchar>(y);
        const double dy = (y - cy) / ay;
        for (int x = 0; x < size.width; ++x) {
            const double dx = (x - cx) / ax;
            if (dx * dx + dy * dy <= 1.0) p[x] = 255;
        }
    }
    return m;
}

cv::Mat clean_lip_mask(const cv::Mat& raw_mask) {
    if (raw_mask.empty()) return {};
    require_type(raw_mask, CV_8UC1, "clean_lip_mask: needs an 8-bit mask (CV_8UC1)");
    cv::Mat m = raw_mask != 0;
    cv::morphologyEx(m, m, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)),
                     cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    const cv::Mat oval = oval_mask(m.size());
    m &= oval;
    // The oval's rim: oval pixels with a 4-neighbour outside it (or on the region's edge).
    cv::Mat inner;
    cv::erode(oval, inner, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)), cv::Point(-1, -1), 1,
              cv::BORDER_CONSTANT, cv::Scalar(0));
    const cv::Mat rim = oval & ~inner;
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(m, labels, stats, centroids, 8, CV_32S);
    const double candidates = cv::countNonZero(m);
    std::vector<uchar> keep(size_t(std::max(n, 1)), 0);
    std::vector<uchar> on_rim(keep.size(), 0);
    for (int y = 0; y < m.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        const uchar* r = rim.ptr<uchar>(y);
        for (int x = 0; x < m.cols; ++x)
            if (r[x] && l[x] > 0) on_rim[size_t(l[x])] = 1;
    }
    for (int i = 1; i < n; ++i) {
        const bool small = stats.at<int>(i, cv::CC_STAT_AREA) < small_component * candidates;
        keep[size_t(i)] = (on_rim[size_t(i)] || small) ? 0 : 255;
    }
    cv::Mat out(m.size(), CV_8UC1);
    for (int y = 0; y < m.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        uchar* o = out.ptr<uchar>(y);
        for (int x = 0; x < m.cols; ++x) o[x] = keep[size_t(l[x])];
    }
    return out;
}

cv::Mat hue_lip_mask(const cv::Mat& hue) {
    if (hue.empty()) return {};
    require_type(hue, CV_32FC1, "hue_lip_mask: needs CV_32FC1");
    const cv::Mat oval = oval_mask(hue.size());
    std::vector<float> v = values_in(hue, oval);
    if (v.empty()) return cv::Mat::zeros(hue.size(), CV_8UC1);
    // Otsu between the 1st and the 99th percentile: a few dark (hair, nostril) pixels with a
    // tiny G / R would otherwise squeeze skin and lips into a handful of bins.
    const float lo = quantile(v, 0.01), hi = quantile(v, 0.99);
    if (!(hi > lo)) return cv::Mat::zeros(hue.size(), CV_8UC1);
    float t = otsu(v, lo, hi);
    t = std::min(t, quantile(v, max_hue_fraction));
    t = std::max(t, quantile(v, min_hue_fraction));
    cv::Mat raw = (hue <= t) & oval;
    return clean_lip_mask(raw);
}

cv::Mat edge_lip_mask(const cv::Mat& edges) {
    if (edges.empty()) return {};
    require_type(edges, CV_32FC1, "edge_lip_mask: needs CV_32FC1");
    const cv::Mat oval = oval_mask(edges.size());
    std::vector<float> v = values_in(edges, oval);
    if (v.empty()) return cv::Mat::zeros(edges.size(), CV_8UC1);
    const float med = quantile(v, 0.5);
    for (float& x : v) x = std::abs(x - med);
    const float mad = quantile(v, 0.5);
    if (!(mad > 0.0f)) return cv::Mat::zeros(edges.size(), CV_8UC1);
    const float t = med + float(edge_robust_sigmas * 1.4826) * mad;
    cv::Mat raw = (edges > t) & oval;
    return clean_lip_mask(raw);
}

std::optional<MouthPoints> mouth_points(const cv::Mat& hue_mask, const cv::Mat& edge_mask, float corner_row,
                                        Point2 origin) {
    require_type(hue_mask, CV_8UC1, "mouth_points: hue_mask must be CV_8UC1");
    require_type(edge_mask, CV_8UC1, "mouth_points: edge_mask must be CV_8UC1");
    if (hue_mask.size() != edge_mask.size())
        throw Error(ErrorCode::invalid_argument, "mouth_points: the masks differ in size");
    if (hue_mask.empty()) return std::nullopt;

    // The mouth: the components that cross the band around the corners' row...
    cv::Mat labels;
    const int n_labels = cv::connectedComponents(hue_mask != 0, labels, 8, CV_32S);
    std::vector<uchar> crosses(size_t(std::max(n_labels, 1)), 0);
    const int half_band = std::max(1, int(std::lround(corner_band * hue_mask.rows)));
    const int r0 = std::max(0, int(std::lround(corner_row)) - half_band);
    const int r1 = std::min(hue_mask.rows - 1, int(std::lround(corner_row)) + half_band);
    for (int y = r0; y <= r1; ++y) {
        const int* l = labels.ptr<int>(y);
        for (int x = 0; x < labels.cols; ++x) crosses[size_t(l[x])] = 255;
    }
    crosses[0] = 0;
    cv::Mat chosen(hue_mask.size(), CV_8UC1);
    for (int y = 0; y < labels.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        uchar* o = chosen.ptr<uchar>(y);
        for (int x = 0; x < labels.cols; ++x) o[x] = crosses[size_t(l[x])];
    }
    // ... with their holes filled (flood the background from outside).
    cv::Mat padded;
    cv::copyMakeBorder(chosen, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::Mat outside = padded.clone();
    cv::floodFill(outside, cv::Point(0, 0), cv::Scalar(128));
    const cv::Mat filled = outside != 128;
    cv::Mat mouth = filled(cv::Rect(1, 1, hue_mask.cols, hue_mask.rows)).clone();

    // Vertical projection: pixels per column.
    std::vector<int> cols(size_t(mouth.cols), 0);
    for (int y = 0; y < mouth.rows; ++y) {
        const uchar* p = mouth.ptr<uchar>(y);
        for (int x = 0; x < mouth.cols; ++x)
            if (p[x]) ++cols[size_t(x)];
    }
    std::vector<int> nonzero;
    for (int c : cols)
        if (c > 0) nonzero.push_back(c);
    if (nonzero.size() < 4) return std::nullopt;
    std::nth_element(nonzero.begin(), nonzero.begin() + long(nonzero.size() / 2), nonzero.end());
    const double tip = std::max(1.0, tip_fraction * nonzero[nonzero.size() / 2]);
    int x1 = 0, x2 = mouth.cols - 1;
    while (x1 < mouth.cols && cols[size_t(x1)] < tip) ++x1;
    while (x2 >= 0 && cols[size_t(x2)] < tip) --x2;
    if (x2 - x1 < 3) return std::nullopt;

    auto mean_row = [&](int xa, int xb) {
        double sum = 0.0;
        int n = 0;
        for (int x = xa; x <= xb; ++x)
            for (int y = 0; y < mouth.rows; ++y)
                if (mouth.at<uchar>(y, x)) {
                    sum += y;
                    ++n;
                }
        return n ? float(sum / n) : 0.0f;
    };
    const Point2 m1{float(x1), mean_row(x1, x1 + 1)};
    const Point2 m2{float(x2), mean_row(x2 - 1, x2)};

    // Central band: the middle third of the mouth.
    const int width = x2 - x1 + 1;
    const int b0 = x1 + width / 3, b1 = std::max(b0, x1 + (2 * width) / 3 - 1);
    // Horizontal projection: the top and the bottom row that cross the band, once rows
    // narrower than stem_fraction of the mouth are dropped from the ends (a chin shadow or the
    // philtrum hanging from the lips).
    int top = -1, bottom = -1;
    for (int y = 0; y < mouth.rows; ++y) {
        const cv::Mat row = mouth.row(y);
        if (cv::countNonZero(row.colRange(b0, b1 + 1)) > 0 && cv::countNonZero(row) >= stem_fraction * width) {
            if (top < 0) top = y;
            bottom = y;
        }
    }
    if (top < 0 || bottom <= top) return std::nullopt;

    float m3y = float(top);
    const int window = std::max(1, int(std::lround(snap_window * (bottom - top + 1))));
    const int band = b1 - b0 + 1;
    double sum = 0.0;
    int n = 0;
    bool found = false;
    for (int y = std::max(0, top - window); y <= std::min(mouth.rows - 1, top + window); ++y) {
        const int count = cv::countNonZero(edge_mask.row(y).colRange(b0, b1 + 1));
        if (count >= edge_row_fraction * band) found = true;
        sum += double(count) * y;
        n += count;
    }
    if (found && n > 0) m3y = float(sum / n);
    if (!(m3y < float(bottom))) m3y = float(top);
    const float cx = (m1.x + m2.x) / 2.0f;
    MouthPoints out;
    out.points[0] = {m1.x + origin.x, m1.y + origin.y};
    out.points[1] = {m2.x + origin.x, m2.y + origin.y};
    out.points[2] = {cx + origin.x, m3y + origin.y};
    out.points[3] = {cx + origin.x, float(bottom) + origin.y};
    return out;
}

std::optional<MouthPoints> lem_mouth(const cv::Mat& image, const Box& region) {
    if (image.empty()) return std::nullopt;
    require_type(image, CV_8UC3, "lem_mouth: needs an 8-bit BGR image (CV_8UC3)");
    if (!std::isfinite(region.x) || !std::isfinite(region.y) || !std::isfinite(region.width) ||
        !std::isfinite(region.height))
        return std::nullopt;
    const double x0 = std::max(0.0, std::floor(double(region.x)));
    const double y0 = std::max(0.0, std::floor(double(region.y)));
    const double x1 = std::min(double(image.cols), std::ceil(double(region.x) + double(region.width)));
    const double y1 = std::min(double(image.rows), std::ceil(double(region.y) + double(region.height)));
    if (!(x1 - x0 >= min_side) || !(y1 - y0 >= min_side)) return std::nullopt;
    const cv::Rect roi(int(x0), int(y0), int(x1 - x0), int(y1 - y0));

    cv::Mat smooth;
    cv::GaussianBlur(image(roi), smooth, cv::Size(3, 3), 0.0, 0.0, cv::BORDER_REFLECT_101);
    const cv::Mat balanced = grey_world(smooth, oval_mask(smooth.size()));
    const cv::Mat h = pseudo_hue(balanced);
    const cv::Mat l = lux_luminance(balanced);
    const cv::Mat r = lip_edge_image(h, l);
    const cv::Mat hmask = hue_lip_mask(h);
    if (cv::countNonZero(hmask) == 0) return std::nullopt;
    const cv::Mat rmask = r.empty() ? cv::Mat::zeros(h.size(), CV_8UC1) : edge_lip_mask(r);
    const float corner_row = float(double(region.y) + corner_row_share * double(region.height) - roi.y);
    return mouth_points(hmask, rmask, corner_row, {float(roi.x), float(roi.y)});
}

}  // namespace v1
}  // namespace slface
