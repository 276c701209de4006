// The per-video appearance model of the face regions (slface/face/visibility.hpp).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>

#include <opencv2/imgproc.hpp>

#include "core/image.hpp"
#include "slface/face/visibility.hpp"

namespace slface {
inline namespace v1 {

const char* region_name(FaceRegion region) {
    switch (region) {
        case FaceRegion::mouth: return "mouth";
        case FaceRegion::left_eye: return "left_eye";
        case FaceRegion::right_eye: return "right_eye";
        case FaceRegion::left_brow: return "left_brow";
        case FaceRegion::right_brow: return "right_brow";
        case FaceRegion::face: return "face";
    }
    return "?";
}

std::optional<FaceRegion> parse_region(const std::string& name) {
    for (int r = 0; r < face_region_count; ++r)
        if (name == region_name(FaceRegion(r))) return FaceRegion(r);
    return std::nullopt;
}

namespace {

std::string label_of(bool mouth, bool left_eye, bool right_eye, bool left_brow, bool right_brow) {
    std::vector<std::string> parts;
    if (mouth) parts.emplace_back("mouth");
    if (left_eye && right_eye) parts.emplace_back("eyes");
    else if (left_eye) parts.emplace_back("left eye");
    else if (right_eye) parts.emplace_back("right eye");
    if (left_brow && right_brow) parts.emplace_back("brows");
    else if (left_brow) parts.emplace_back("left brow");
    else if (right_brow) parts.emplace_back("right brow");
    std::string out;
    for (const auto& p : parts) out += (out.empty() ? "" : " + ") + p;
    return out;
}

}  // namespace

std::string occlusion_label(const Visibility& v) {
    if (v[std::size_t(FaceRegion::face)].covered()) return "face";
    auto c = [&](FaceRegion r) { return v[std::size_t(r)].covered(); };
    return label_of(c(FaceRegion::mouth), c(FaceRegion::left_eye), c(FaceRegion::right_eye), c(FaceRegion::left_brow),
                    c(FaceRegion::right_brow));
}

const std::vector<std::string>& occlusion_vocabulary() {
    static const std::vector<std::string> vocabulary = [] {
        std::vector<std::string> out{"face"};
        for (int bits = 1; bits < 32; ++bits)
            out.push_back(label_of(bits & 1, bits & 2, bits & 4, bits & 8, bits & 16));
        return out;
    }();
    return vocabulary;
}

namespace {

// Where each region's patch is taken, in the face frame: origin at the region's centre, x along
// the line through the eye centres, unit = the distance between the eye centres (d).
struct RegionSpec {
    double width, height;  // in d
    double down;           // the patch centre's offset from the region's centre, along the face's vertical, in d
    cv::Size size;         // patch size, pixels
};

// Not reported: the band around the face (its outline, the neck, the hair, the background next
// to it), through which anything in front of the face must come: a hand over an eye or the
// mouth also crosses the face's outline (the wrist and forearm come from outside the face),
// while an eye that closes or a mouth that opens leaves the band as it was.
constexpr int band_region = face_region_count;

const RegionSpec& spec(FaceRegion r) {
    static const RegionSpec specs[face_region_count + 1] = {
        {1.00, 0.65, 0.00, {32, 20}},  // mouth: around the outer lip
        {0.55, 0.35, 0.00, {24, 16}},  // left eye
        {0.55, 0.35, 0.00, {24, 16}},  // right eye
        {0.65, 0.30, 0.05, {26, 12}},  // left brow, a little toward the eye
        {0.65, 0.30, 0.05, {26, 12}},  // right brow
        {2.00, 2.30, 0.55, {32, 36}},  // face: centred about the nose, from the eye midpoint
        {3.40, 3.80, 0.55, {34, 38}},  // the band around the face (band_region; the face's inside masked)
    };
    return specs[int(r)];
}

Point2 mean_of(const FaceLandmarks& lm, int first, int last) {
    double x = 0, y = 0;
    for (int i = first; i <= last; ++i) {
        x += lm.shape[std::size_t(i)].x;
        y += lm.shape[std::size_t(i)].y;
    }
    const double n = last - first + 1;
    return {float(x / n), float(y / n)};
}

// One region's appearance in one frame.
struct Descriptor {
    cv::Mat z;          // the blurred grey patch, standardised (zero mean, unit variance), CV_32F
    float sd = 0;       // its standard deviation before standardising (contrast)
    float r = 0, g = 0; // mean chromaticity R/(R+G+B), G/(R+G+B) of the patch's central half
    bool seen = false;  // false when the patch fell outside the image
    double n = 1;       // pixels the patch's statistics are over (the mask's)
};

// The dot product of two patches of the same size (CV_32F, continuous), as cv::Mat::dot gives it
// to within float rounding (8 partial sums in float, added in double), without its per-call cost.
double patch_dot(const cv::Mat& a, const cv::Mat& b) {
    const float* x = a.ptr<float>();
    const float* y = b.ptr<float>();
    const std::size_t n = a.total();
    float part[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (int k = 0; k < 8; ++k) part[k] += x[i + std::size_t(k)] * y[i + std::size_t(k)];
    double sum = 0;
    for (int k = 0; k < 8; ++k) sum += part[k];
    for (; i < n; ++i) sum += double(x[i]) * double(y[i]);
    return sum;
}

// Standardises `grey` (CV_32F) in place over the pixels where `valid` (CV_8U, or empty: all) is
// set: (value - mean) / max(2, standard deviation), 0 elsewhere, as
// cv::meanStdDev(grey, mean, sd, valid), (grey - mean) / max(2, sd) and setTo(0, valid == 0)
// make it (to within float rounding: the sums in double, one pixel after the other, then
// value * (1 / s) - mean / s in float), in two passes. Returns the standard deviation; `count`
// receives the pixels.
double standardise(cv::Mat& grey, const cv::Mat& valid, int& count) {
    float* v = grey.ptr<float>();
    const std::uint8_t* m = valid.empty() ? nullptr : valid.ptr<std::uint8_t>();
    const std::size_t n = grey.total();
    double sum = 0, squares = 0;
    count = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (m && !m[i]) continue;
        const double x = v[i];
        sum += x;
        squares += x * x;
        ++count;
    }
    const double scale = count ? 1.0 / count : 0.0;
    const double mean = sum * scale, sd = std::sqrt(std::max(squares * scale - mean * mean, 0.0));
    const double alpha = 1.0 / std::max(2.0, sd);
    const float a = float(alpha), b = float(-mean * alpha);
    for (std::size_t i = 0; i < n; ++i) v[i] = (m && !m[i]) ? 0.f : v[i] * a + b;
    return sd;
}

double distance(const Descriptor& a, const Descriptor& b) {
    // Each patch is standardised over its own pixels (zero elsewhere: the band's patches reach
    // outside the image where the face is near its border), so pixels only one has count as no
    // likeness; for two whole patches this is their normalised cross-correlation.
    const double ncc = patch_dot(a.z, b.z) / std::sqrt(a.n * b.n);
    return (1.0 - ncc) + 0.5 * std::fabs(std::log(std::max(a.sd, 1.0f) / std::max(b.sd, 1.0f))) +
           8.0 * (std::fabs(a.r - b.r) + std::fabs(a.g - b.g));
}

// distance() without its cross-correlation term, less a margin (far more than the float dot
// product's rounding can make ncc exceed 1): no distance is smaller (the term is 1 - ncc >= 0),
// so an exemplar whose bound is not below the best distance so far cannot be the nearest, and
// its correlation need not be computed.
double distance_bound(const Descriptor& a, const Descriptor& b) {
    return 0.5 * std::fabs(std::log(std::max(a.sd, 1.0f) / std::max(b.sd, 1.0f))) +
           8.0 * (std::fabs(a.r - b.r) + std::fabs(a.g - b.g)) - 1e-3;
}

struct Exemplar {
    Descriptor d;
    long last_used = 0;
};

struct Candidate {
    long frame = 0;
    int region = 0;
    Descriptor d;
};

// The last values of a series, in order and sorted: its median and its median absolute
// deviation in O(n) steps without copies (they are taken about 20 times a frame). The same
// values as sorting a copy (nth_element), to the bit.
class Window {
public:
    std::size_t size() const { return fifo_.size(); }
    bool empty() const { return fifo_.empty(); }
    void push_back(float x) {
        fifo_.push_back(x);
        sorted_.insert(std::upper_bound(sorted_.begin(), sorted_.end(), x), x);
    }
    void pop_front() {
        const float x = fifo_.front();
        fifo_.pop_front();
        auto at = std::lower_bound(sorted_.begin(), sorted_.end(), x);
        if (at == sorted_.end() || !(*at == x))  // not ordered (a NaN): found by its bits
            at = std::find_if(sorted_.begin(), sorted_.end(), [&](float v) { return std::memcmp(&v, &x, sizeof v) == 0; });
        sorted_.erase(at);
    }
    // The median (the upper one of an even count); 0 when empty.
    double median() const { return sorted_.empty() ? 0.0 : sorted_[sorted_.size() / 2]; }
    // The median (as median()) of float(|x - m|) over the values, m being median(): walks out
    // from the median both ways, the nearer value first.
    double deviation(double m) const {
        const std::size_t n = sorted_.size();
        if (n == 0) return 0.0;
        std::ptrdiff_t below = std::ptrdiff_t(n / 2) - 1;
        std::size_t above = n / 2;
        float d = 0;
        for (std::size_t rank = 0; rank <= n / 2; ++rank) {
            const float lo = below >= 0 ? float(std::fabs(sorted_[std::size_t(below)] - m)) : HUGE_VALF;
            const float hi = above < n ? float(std::fabs(sorted_[above] - m)) : HUGE_VALF;
            if (lo < hi) {
                d = lo;
                --below;
            } else {
                d = hi;
                ++above;
            }
        }
        return d;
    }

private:
    std::deque<float> fifo_;
    std::vector<float> sorted_;
};

struct RegionState {
    std::vector<Exemplar> bank;
    Window history;  // nearest-exemplar distances on frames called visible
    Window support;  // edge supports on frames called visible
    std::deque<float> recent;   // the last onset_frames z-scores
    bool covered = false;
    int seen = 0;               // frames the region was seen (fed the bank)
};

// The contour each region's points trace (dlib's 68), and whether it is closed.
struct Contour {
    int first, last;
    bool closed;
};

const Contour& contour(FaceRegion r) {
    static const Contour contours[face_region_count] = {
        {48, 59, true}, {36, 41, true}, {42, 47, true}, {17, 21, false}, {22, 26, false}, {0, 16, false}};
    return contours[int(r)];
}

float sample(const cv::Mat& grey, double x, double y) {
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= grey.cols || y0 + 1 >= grey.rows) return -1.0f;
    const double fx = x - x0, fy = y - y0;
    const float* r0 = grey.ptr<float>(y0);
    const float* r1 = grey.ptr<float>(y0 + 1);
    return float((1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]));
}

// How much the image shows the region's contour where the points put it: at each point,
// across the contour, the step (an edge) plus the point's difference from both sides (a line,
// such as a closed eye's lashes or the lips' meeting line), averaged; in grey levels, on the
// work image (eye distance work_d). A hand in front of the region leaves smooth skin there.
// Negative when the contour leaves the image.
double edge_support(const cv::Mat& grey, const FaceLandmarks& lm, FaceRegion r, double scale, cv::Point2d origin) {
    const Contour& c = contour(r);
    const int n = c.last - c.first + 1;
    auto at = [&](int k) {
        const Point2 p = lm.shape[std::size_t(c.first + ((k % n) + n) % n)];
        return cv::Point2d((p.x - origin.x) * scale, (p.y - origin.y) * scale);
    };
    double sum = 0;
    int used = 0;
    for (int k = 0; k < n; ++k) {
        const cv::Point2d p = at(k);
        const cv::Point2d a = (c.closed || k > 0) ? at(k - 1) : p, b = (c.closed || k + 1 < n) ? at(k + 1) : p;
        cv::Point2d t = b - a;
        const double len = std::hypot(t.x, t.y);
        if (len < 1e-6) continue;
        const cv::Point2d nrm(-t.y / len, t.x / len);
        const float centre = sample(grey, p.x, p.y);
        const float in1 = sample(grey, p.x - 1.5 * nrm.x, p.y - 1.5 * nrm.y), out1 = sample(grey, p.x + 1.5 * nrm.x, p.y + 1.5 * nrm.y);
        const float in3 = sample(grey, p.x - 3 * nrm.x, p.y - 3 * nrm.y), out3 = sample(grey, p.x + 3 * nrm.x, p.y + 3 * nrm.y);
        if (centre < 0 || in1 < 0 || out1 < 0 || in3 < 0 || out3 < 0) return -1.0;
        sum += std::fabs(out1 - in1) + std::fabs(centre - 0.5 * (in3 + out3));
        ++used;
    }
    return used ? sum / used : -1.0;
}

constexpr std::size_t history_size = 300;
constexpr std::size_t onset_frames = 6;  // a region turns covered only if it looked like itself within these frames
constexpr double band_threshold = 3.0;  // band z above which something has come over the face's outline
constexpr double strong_band_threshold = 12.0;  // ... so clearly that the mouth needs no weakened contour
constexpr double alone_level = 3.0;  // the mouth (its contour clearly weakened) or the face this many thresholds unlike its looks: covered, band or not
constexpr double eye_line_ratio = 1.2;  // both eye contours this much stronger than usual: closing eyes
constexpr double eye_margin = 2.0;  // the eyes and the face need this much more (no contour cue for them)
constexpr double under_brow = 0.5;  // ... but an eye under a covered brow only this share of the threshold
constexpr float doubt_level = 0.9f;   // a region less visible than this is doubtful: nothing around it is learnt
constexpr long admission_delay = 12;  // frames a candidate exemplar waits before it joins its bank
constexpr double work_d = 40.0;       // the eye distance the face is resampled to, pixels

}  // namespace

struct VisibilityModel::Impl {
    VisibilityOptions options;
    std::array<RegionState, face_region_count + 1> regions;  // the last: band_region
    std::deque<Candidate> candidates;
    long frame = 0;
    long last_doubt = -1000000;  // the last frame where any region looked doubtful
    double band_z = 0;       // this frame's band z (band_region)
    bool band_seen = false;

    // The face resampled so that the eye distance is work_d (cheap patches without aliasing),
    // and the transform from the frame to it.
    struct Work {
        cv::Mat bgr;
        cv::Mat grey;  // CV_32F, blurred (sigma 0.8): the patches' grey values and the contours' support
        double scale = 1;
        cv::Point2d origin;
    };

    static Work resample(const cv::Mat& image, const FaceLandmarks& lm, double d) {
        Work w;
        // The band's patch (the largest; the regions' lie inside it), rotated with the eye line,
        // and 3 work pixels for the interpolation and the blur: all the patches read.
        const Point2 le = mean_of(lm, 36, 41), re = mean_of(lm, 42, 47);
        const double a = std::atan2(re.y - le.y, re.x - le.x), c = std::fabs(std::cos(a)), sn = std::fabs(std::sin(a));
        const RegionSpec& s = spec(FaceRegion(band_region));
        const double cx = (le.x + re.x) / 2 - std::sin(a) * s.down * d, cy = (le.y + re.y) / 2 + std::cos(a) * s.down * d;
        const double pad = 3 * std::max(1.0, d / work_d);
        const double hx = 0.5 * d * (s.width * c + s.height * sn) + pad, hy = 0.5 * d * (s.width * sn + s.height * c) + pad;
        const cv::Rect r = cv::Rect(int(std::floor(cx - hx)), int(std::floor(cy - hy)), int(std::ceil(2 * hx)), int(std::ceil(2 * hy))) &
                           cv::Rect(0, 0, image.cols, image.rows);
        if (r.width < 4 || r.height < 4) return w;
        w.scale = std::min(1.0, work_d / d);
        w.origin = {double(r.x), double(r.y)};
        cv::Mat roi = image(r);
        if (roi.channels() == 1) cv::cvtColor(roi, roi, cv::COLOR_GRAY2BGR);
        // Down to half size linear interpolation (with the blur below) is enough. Below it, the
        // face is first halved with 2x2 averages (OpenCV's fast INTER_AREA path, which needs even
        // sizes: the odd last row or column, in the padding, is dropped; the scale stays exact)
        // until the rest of the way is half or more: with one INTER_AREA resize at a non-integer
        // scale the model took 3.56 ms a frame at 1920x1080, 0.74 this way (docs/RESULTS.md).
        if (w.scale < 1.0) {
            cv::Mat src = roi;
            double rest = w.scale;
            while (rest < 0.5 && src.cols >= 8 && src.rows >= 8) {
                src = detail::halve(src);
                rest *= 2.0;
            }
            if (rest < 1.0) cv::resize(src, w.bgr, cv::Size(), rest, rest, rest >= 0.5 ? cv::INTER_LINEAR : cv::INTER_AREA);
            else w.bgr = src.clone();
        } else {
            w.bgr = roi.clone();
        }
        cv::cvtColor(w.bgr, w.grey, cv::COLOR_BGR2GRAY);
        w.grey.convertTo(w.grey, CV_32F);
        cv::GaussianBlur(w.grey, w.grey, cv::Size(3, 3), 0.8);
        return w;
    }

    // The band's mask: the patch without the ellipse of the face's inside.
    static const cv::Mat& band_mask() {
        static const cv::Mat mask = [] {
            const RegionSpec& s = spec(FaceRegion(band_region));
            cv::Mat m(s.size, CV_8U, cv::Scalar(255));
            const double ax = 0.5 * 2.0 / s.width * s.size.width, ay = 0.5 * 2.3 / s.height * s.size.height;
            cv::ellipse(m, cv::Point(s.size.width / 2, s.size.height / 2), cv::Size(int(ax), int(ay)), 0, 0, 360, cv::Scalar(0), -1);
            return m;
        }();
        return mask;
    }

    // Whether every pixel of a patch of `size` read through `m` (patch -> work image) lies in
    // the work image, or within `slack` pixels of it: its four corners do (the map is affine).
    static bool inside_work(const Work& w, const cv::Matx23d& m, cv::Size size, double slack = 0.0) {
        for (double u : {0.0, double(size.width - 1)})
            for (double v : {0.0, double(size.height - 1)}) {
                const double x = m(0, 0) * u + m(0, 1) * v + m(0, 2), y = m(1, 0) * u + m(1, 1) * v + m(1, 2);
                if (x < -slack || y < -slack || x > w.bgr.cols - 1 + slack || y > w.bgr.rows - 1 + slack) return false;
            }
        return true;
    }

    static Descriptor describe_band(const Work& w, const cv::Matx23d& m, const RegionSpec& s, const cv::Mat& mask) {
        Descriptor out;
        cv::Mat grey;
        detail::warp_linear(w.grey, m, s.size, cv::BORDER_CONSTANT, grey);
        // The mean colour of the colour patch (nearest pixels) over `valid`, without the patch.
        const cv::Rect all(0, 0, s.size.width, s.size.height);
        cv::Mat valid;  // inside the image and the mask (read only: it may be the mask itself)
        cv::Scalar m3;
        int colour_n = 0;
        if (inside_work(w, m, s.size)) {
            valid = mask;
            m3 = detail::nearest_mean(w.bgr, m, s.size, all, cv::BORDER_CONSTANT, mask, nullptr, colour_n);
        } else {
            cv::Mat inside;
            m3 = detail::nearest_mean(w.bgr, m, s.size, all, cv::BORDER_CONSTANT, mask, &inside, colour_n);
            cv::bitwise_and(inside, mask, valid);
        }
        const int valid_n = cv::countNonZero(valid);
        if (valid_n < 0.25 * double(mask.total())) return out;
        int standardised_n = 0;
        out.sd = float(standardise(grey, valid, standardised_n));
        out.z = grey;
        out.n = std::max(1, valid_n);
        const double sum = std::max(1.0, m3[0] + m3[1] + m3[2]);
        out.r = float(m3[2] / sum);
        out.g = float(m3[1] / sum);
        out.seen = true;
        return out;
    }

    static Descriptor describe(const Work& w, Point2 centre, double d, double angle, const RegionSpec& s,
                               const cv::Mat& mask = cv::Mat()) {
        Descriptor out;
        if (w.bgr.empty()) return out;
        const double c = std::cos(angle), sn = std::sin(angle);
        const double sx = s.width * d * w.scale / s.size.width, sy = s.height * d * w.scale / s.size.height;
        const double cx = (centre.x - w.origin.x) * w.scale - sn * s.down * d * w.scale;
        const double cy = (centre.y - w.origin.y) * w.scale + c * s.down * d * w.scale;
        // patch (u, v) -> work image: centre + (u - W/2 + 0.5) sx ux + (v - H/2 + 0.5) sy uy
        const double u0 = -s.size.width / 2.0 + 0.5, v0 = -s.size.height / 2.0 + 0.5;
        cv::Matx23d m(c * sx, -sn * sy, cx + c * sx * u0 - sn * sy * v0,  //
                      sn * sx, c * sy, cy + sn * sx * u0 + c * sy * v0);
        if (!mask.empty()) return describe_band(w, m, s, mask);
        // Seen only when the patch lies in the resampled face (within a pixel).
        if (!inside_work(w, m, s.size, 1.0)) return out;
        cv::Mat grey;
        detail::warp_linear(w.grey, m, s.size, cv::BORDER_REPLICATE, grey);
        int standardised_n = 0;
        out.sd = float(standardise(grey, cv::Mat(), standardised_n));
        out.z = grey;
        out.n = double(out.z.total());
        const cv::Rect inner(s.size.width / 4, s.size.height / 4, s.size.width / 2, s.size.height / 2);
        int colour_n = 0;  // the mean colour of the colour patch's (nearest pixels) central half
        const cv::Scalar m3 = detail::nearest_mean(w.bgr, m, s.size, inner, cv::BORDER_REPLICATE, cv::Mat(), nullptr, colour_n);
        const double sum = std::max(1.0, m3[0] + m3[1] + m3[2]);
        out.r = float(m3[2] / sum);
        out.g = float(m3[1] / sum);
        out.seen = true;
        return out;
    }

    // The region's nearest exemplar distance, marking the exemplar used.
    double nearest(RegionState& st, const Descriptor& d) const {
        double best = 1e9;
        Exemplar* used = nullptr;
        for (auto& e : st.bank) {
            if (distance_bound(d, e.d) >= best) continue;  // cannot be nearer: the same choice, sooner
            const double x = distance(d, e.d);
            if (x < best) {
                best = x;
                used = &e;
            }
        }
        if (used) used->last_used = frame;
        return best;
    }

    void add(RegionState& st, Descriptor d) {
        if (int(st.bank.size()) < std::max(1, options.bank_size)) {
            st.bank.push_back({std::move(d), frame});
            return;
        }
        auto oldest = std::min_element(st.bank.begin(), st.bank.end(),
                                       [](const Exemplar& a, const Exemplar& b) { return a.last_used < b.last_used; });
        *oldest = {std::move(d), frame};
    }

    // z-score of a distance against the region's history on visible frames.
    double score(const RegionState& st, double dmin) {
        const double m = st.history.median();
        const double s = std::max({1.4826 * st.history.deviation(m), 0.25 * m, 0.03});
        return (dmin - m) / s;
    }

    // The probability that a region is visible, from how unlike the signer's own look of it
    // the patch is (z, in robust spreads), whether something crossed the face's outline (the
    // band) and how much of its contour the image shows where the points put it (ratio to the
    // region's usual support). The shape predictor snaps eye points onto finger edges, so a
    // weak eye contour is no cue; only a strong one (a closing eye) is. `brow_covered`: an
    // eye's own brow was called covered on this frame.
    // `score` raised to `term` only where `term` says covered (> 0): a term that counts only
    // where it holds, adding no doubt where it does not (the calm-band terms below).
    static double where_it_holds(double score, double term) { return term > 0 ? std::max(score, term) : score; }

    double covered_score(int r, double z, double ratio, bool brow_covered) const {
        const double intrusion = band_seen ? band_z - band_threshold : 10.0;
        // Fingers across the eyes keep the eye points on them and leave the eye patches only
        // somewhat unlike the signer's eyes (cap13 s1's eyes episode: z 4-5.4, against the 8
        // needed), but they cover the brows above: under a covered brow an eye needs less.
        if (r == int(FaceRegion::left_eye) || r == int(FaceRegion::right_eye))
            return std::min(z - (brow_covered ? under_brow * options.threshold : options.threshold + eye_margin), intrusion);
        if (r == int(FaceRegion::face)) {
            // Far beyond any look of the signer's own face (a hand over all of it that leaves the
            // band calm: cap13 s5's face episode at check interval 7, face z 27-31, band z 2-2.5)
            // it is covered without the band too (still only with a part of it: observe()).
            const double score = std::min(z - options.threshold - eye_margin, intrusion);
            return where_it_holds(score, z - alone_level * options.threshold);
        }
        const double weak = (0.55 - ratio) / 0.08;
        // The mouth's and a brow's look change much with their own movement (speech, mouthings,
        // raised brows: looks the bank may not have yet), so unlike its looks with something
        // across the outline is not enough: the contour must also be weaker than usual, for a
        // brow clearly (0.8), for the mouth at all (1.0: a hand over the lips weakens their
        // contour, a mouth opened wide strengthens it), unless the band says loudly that
        // something came over the outline (a textured occluder, a photo or a sleeve, shows edges
        // where the lip points are). Without the mouth's gate a look the bank lacked locked the
        // mouth "covered" on larger faces (clean franck.mp4 at 720x576: 356 of its 4800 frames;
        // docs/OCCLUSION.md).
        if (r == int(FaceRegion::mouth)) {
            const double contour = std::max((1.0 - ratio) / 0.08, band_z - strong_band_threshold);
            // A hand brought up from below can leave the band calm (its z on cap13 s1's last
            // mouth episode 1.9-4.7, depending on the path the tracker took before): a mouth far
            // beyond any look of its own whose contour is clearly weakened is covered all the same.
            // Only where it holds: as a soft term it made the mouth doubtful (visible < 0.9) on
            // clean frames of unusual mouths, which then kept new looks from being learnt.
            const double score = std::max(weak, std::min({z - options.threshold, intrusion, contour}));
            return where_it_holds(score, std::min(z - alone_level * options.threshold, (0.8 - ratio) / 0.08));
        }
        return std::max(weak, std::min({z - options.threshold, intrusion, (0.8 - ratio) / 0.08}));
    }

    RegionVisibility judge(int r, const Descriptor& d, double ratio, bool brow_covered, double& z_out) {
        RegionState& st = regions[std::size_t(r)];
        z_out = 0;
        if (!d.seen) return {0.0f};
        if (st.bank.empty()) {
            add(st, d);
            ++st.seen;
            return {1.0f};
        }
        const double dmin = nearest(st, d);
        const bool warm = st.seen >= options.warmup_frames;
        if (!warm) {
            st.history.push_back(float(dmin));
            add(st, d);
            ++st.seen;
            return {1.0f};
        }
        const double z = score(st, dmin);
        z_out = z;
        const float visible = float(1.0 / (1.0 + std::exp(covered_score(r, z, ratio, brow_covered))));
        if (visible >= 0.5f) {
            remember(st, dmin);
            // A new look of the region (farther than usual from every exemplar, but clearly
            // visible: its contour intact, and either near its usual looks or seen while nothing
            // crossed the face's outline) waits to join the bank until no region has looked
            // doubtful around it.
            if (z > 0.0 && (z < 0.5 * options.threshold || visible >= doubt_level)) candidates.push_back({frame, r, d});
        }
        return {visible};
    }

    // What is reported of the eyes when both show their contour much more strongly than usual:
    // closing eyes (the lid and lash line; a blink closes both), not a hand, which leaves skin,
    // or finger edges the points snap to, rarely over both eyes at once. Only the report: the
    // model learns as if the eyes were doubtful (a blink is no look to learn), so this veto
    // changes no other region's call.
    static void veto_closing_eyes(Visibility& out, double left_ratio, double right_ratio) {
        const double veto = (std::min(left_ratio, right_ratio) - eye_line_ratio) / 0.08;
        const float visible = float(1.0 / (1.0 + std::exp(-veto)));
        for (FaceRegion r : {FaceRegion::left_eye, FaceRegion::right_eye})
            out[std::size_t(r)].visible = std::max(out[std::size_t(r)].visible, visible);
    }

    static void remember(RegionState& st, double dmin) {
        st.history.push_back(float(dmin));
        if (st.history.size() > history_size) st.history.pop_front();
        ++st.seen;
    }

    // The band is judged before the face's regions (their intrusion gate) and learns after
    // them: from the frames where every region of the face looked like itself, whatever the
    // band looked like. A hand over the face leaves the band unlearnt (the region it covers is
    // doubtful), while the band's slow changes (the head moving against the shoulders and the
    // background, the light) are learnt, so the gate stays calibrated over a whole video.
    struct BandLook {
        Descriptor d;
        double dmin = 0;
        bool scored = false;  // warm and seen: band_z is this frame's
    };

    BandLook judge_band(Descriptor d) {
        BandLook look;
        RegionState& st = regions[std::size_t(band_region)];
        band_z = 0;
        band_seen = d.seen;
        if (!d.seen) return look;
        if (st.bank.empty() || st.seen < options.warmup_frames) {
            if (!st.bank.empty()) st.history.push_back(float(nearest(st, d)));
            add(st, std::move(d));
            ++st.seen;
            return look;
        }
        look.dmin = nearest(st, d);
        band_z = score(st, look.dmin);
        look.d = std::move(d);
        look.scored = true;
        return look;
    }

    void learn_band(BandLook look, bool face_doubtful) {
        if (!look.scored || face_doubtful) return;
        remember(regions[std::size_t(band_region)], look.dmin);
        if (band_z > 0.0) candidates.push_back({frame, band_region, std::move(look.d)});
    }

    void admit() {
        while (!candidates.empty() && candidates.front().frame + admission_delay <= frame) {
            Candidate c = std::move(candidates.front());
            candidates.pop_front();
            if (last_doubt < c.frame - admission_delay) add(regions[std::size_t(c.region)], std::move(c.d));
        }
    }

    Visibility observe(const cv::Mat& image, const FaceLandmarks& lm) {
        ++frame;
        Visibility out{};
        const Point2 le = mean_of(lm, 36, 41), re = mean_of(lm, 42, 47);
        const double d = std::hypot(re.x - le.x, re.y - le.y);
        if (!(d >= 4.0) || image.empty()) {
            for (auto& v : out) v.visible = 0.0f;
            return out;
        }
        const double angle = std::atan2(re.y - le.y, re.x - le.x);
        const Work w = resample(image, lm, d);
        const Point2 mid{(le.x + re.x) / 2, (le.y + re.y) / 2};
        const Point2 centres[face_region_count] = {mean_of(lm, 48, 59), le, re, mean_of(lm, 17, 21), mean_of(lm, 22, 26), mid};
        const cv::Mat& grey = w.grey;
        bool doubtful = false;
        std::array<double, face_region_count> ratios{};
        std::array<bool, face_region_count> judged{};  // the patch was in the image
        BandLook band = judge_band(describe(w, centres[5], d, angle, spec(FaceRegion(band_region)), band_mask()));
        // The brows before the eyes (an eye under a covered brow needs less: covered_score).
        constexpr FaceRegion order[] = {FaceRegion::mouth, FaceRegion::left_brow, FaceRegion::right_brow,
                                        FaceRegion::left_eye, FaceRegion::right_eye, FaceRegion::face};
        for (FaceRegion region : order) {
            const int r = int(region);
            RegionState& st = regions[std::size_t(r)];
            const double support = grey.empty() ? -1.0 : edge_support(grey, lm, FaceRegion(r), w.scale, w.origin);
            const double usual = st.support.size() < 5 ? 0.0 : st.support.median();
            const double ratio = support < 0 ? 0.0 : usual > 0 ? support / usual : 1.0;
            double z = 0;
            // An eye's own brow (the same side of the image), covered where it was in the image.
            const auto brow = std::size_t(region == FaceRegion::left_eye ? FaceRegion::left_brow : FaceRegion::right_brow);
            const Descriptor look = describe(w, centres[r], d, angle, spec(region));
            judged[std::size_t(r)] = look.seen;
            const RegionVisibility v = judge(r, look, ratio, judged[brow] && out[brow].covered(), z);
            out[std::size_t(r)] = v;
            ratios[std::size_t(r)] = ratio;
            if (v.visible >= 0.5f && support >= 0) {
                st.support.push_back(float(support));
                if (st.support.size() > history_size) st.support.pop_front();
            }
            doubtful = doubtful || v.visible < doubt_level;
        }
        veto_closing_eyes(out, ratios[std::size_t(FaceRegion::left_eye)], ratios[std::size_t(FaceRegion::right_eye)]);
        // The whole face is covered only when a part of it is too: a hand over most of the
        // face hides the mouth or an eye, while a head turn or a bow changes the face's look and
        // the band's without hiding any part.
        auto& face = out[std::size_t(FaceRegion::face)];
        face.visible = std::max(face.visible, std::min({out[std::size_t(FaceRegion::mouth)].visible,
                                                        out[std::size_t(FaceRegion::left_eye)].visible,
                                                        out[std::size_t(FaceRegion::right_eye)].visible}));
        learn_band(std::move(band), doubtful);
        if (doubtful) last_doubt = frame;
        admit();
        return out;
    }
};

VisibilityModel::VisibilityModel(const VisibilityOptions& options) : impl_(std::make_unique<Impl>()) {
    impl_->options = options;
}
VisibilityModel::~VisibilityModel() = default;
VisibilityModel::VisibilityModel(const VisibilityModel& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
VisibilityModel& VisibilityModel::operator=(const VisibilityModel& o) {
    if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
    return *this;
}
VisibilityModel::VisibilityModel(VisibilityModel&&) noexcept = default;
VisibilityModel& VisibilityModel::operator=(VisibilityModel&&) noexcept = default;

Visibility VisibilityModel::observe(const cv::Mat& image, const FaceLandmarks& landmarks) { return impl_->observe(image, landmarks); }

void VisibilityModel::reset() {
    const VisibilityOptions o = impl_->options;
    impl_ = std::make_unique<Impl>();
    impl_->options = o;
}

}  // namespace v1
}  // namespace slface
