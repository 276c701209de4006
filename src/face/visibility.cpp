// The per-video appearance model of the face regions (slface/face/visibility.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>

#include <opencv2/imgproc.hpp>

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

const RegionSpec& spec(FaceRegion r) {
    static const RegionSpec specs[face_region_count] = {
        {1.00, 0.65, 0.00, {32, 20}},  // mouth: around the outer lip
        {0.55, 0.35, 0.00, {24, 16}},  // left eye
        {0.55, 0.35, 0.00, {24, 16}},  // right eye
        {0.65, 0.30, 0.05, {26, 12}},  // left brow, a little toward the eye
        {0.65, 0.30, 0.05, {26, 12}},  // right brow
        {2.00, 2.30, 0.55, {32, 36}},  // face: centred about the nose, from the eye midpoint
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
};

double distance(const Descriptor& a, const Descriptor& b) {
    const double ncc = a.z.dot(b.z) / double(a.z.total());
    return (1.0 - ncc) + 0.5 * std::fabs(std::log(std::max(a.sd, 1.0f) / std::max(b.sd, 1.0f))) +
           8.0 * (std::fabs(a.r - b.r) + std::fabs(a.g - b.g));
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

struct RegionState {
    std::vector<Exemplar> bank;
    std::deque<float> history;  // nearest-exemplar distances on frames called visible
    std::deque<float> support;  // edge supports on frames called visible
    int seen = 0;               // frames the region was seen (fed the bank)
};

double median_of(std::vector<float> v) {
    if (v.empty()) return 0.0;
    auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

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
constexpr long admission_delay = 12;  // frames a candidate exemplar waits before it joins its bank
constexpr double work_d = 40.0;       // the eye distance the face is resampled to, pixels

}  // namespace

struct VisibilityModel::Impl {
    VisibilityOptions options;
    std::array<RegionState, face_region_count> regions;
    std::deque<Candidate> candidates;
    long frame = 0;
    long last_doubt = -1000000;  // the last frame where any region looked doubtful

    // The face resampled so that the eye distance is work_d (cheap patches without aliasing),
    // and the transform from the frame to it.
    struct Work {
        cv::Mat bgr;
        double scale = 1;
        cv::Point2d origin;
    };

    static Work resample(const cv::Mat& image, const FaceLandmarks& lm, double d) {
        Work w;
        const Box b = lm.shape_bounds();
        const double margin = 1.4 * d;
        const cv::Rect r = cv::Rect(int(std::floor(b.x - margin)), int(std::floor(b.y - margin)),
                                    int(std::ceil(b.width + 2 * margin)), int(std::ceil(b.height + 2 * margin))) &
                           cv::Rect(0, 0, image.cols, image.rows);
        if (r.width < 4 || r.height < 4) return w;
        w.scale = std::min(1.0, work_d / d);
        w.origin = {double(r.x), double(r.y)};
        cv::Mat roi = image(r);
        if (roi.channels() == 1) cv::cvtColor(roi, roi, cv::COLOR_GRAY2BGR);
        if (w.scale < 1.0)
            cv::resize(roi, w.bgr, cv::Size(), w.scale, w.scale, cv::INTER_AREA);
        else
            w.bgr = roi.clone();
        return w;
    }

    static Descriptor describe(const Work& w, Point2 centre, double d, double angle, const RegionSpec& s) {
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
        // Seen only when the patch's corners are inside the resampled face.
        for (double u : {0.0, double(s.size.width - 1)})
            for (double v : {0.0, double(s.size.height - 1)}) {
                const double x = m(0, 0) * u + m(0, 1) * v + m(0, 2), y = m(1, 0) * u + m(1, 1) * v + m(1, 2);
                if (x < -1 || y < -1 || x > w.bgr.cols || y > w.bgr.rows) return out;
            }
        cv::Mat patch;
        cv::warpAffine(w.bgr, patch, m, s.size, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
        cv::Mat f, grey;
        patch.convertTo(f, CV_32FC3);
        cv::cvtColor(f, grey, cv::COLOR_BGR2GRAY);
        cv::GaussianBlur(grey, grey, cv::Size(3, 3), 0.8);
        cv::Scalar mean, sd;
        cv::meanStdDev(grey, mean, sd);
        out.sd = float(sd[0]);
        out.z = (grey - mean[0]) / std::max(2.0, sd[0]);
        const cv::Rect inner(s.size.width / 4, s.size.height / 4, s.size.width / 2, s.size.height / 2);
        const cv::Scalar m3 = cv::mean(f(inner));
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
    static double score(const RegionState& st, double dmin) {
        const std::vector<float> h(st.history.begin(), st.history.end());
        const double m = median_of(h);
        std::vector<float> dev;
        dev.reserve(h.size());
        for (float x : h) dev.push_back(float(std::fabs(x - m)));
        const double s = std::max({1.4826 * median_of(dev), 0.25 * m, 0.03});
        return (dmin - m) / s;
    }

    // The probability that a region is visible, from how unlike the signer's own look of it
    // the patch is (z, robust spreads) and how much of its contour the image shows where the
    // points put it (ratio to the region's usual support). Weak contour support alone is
    // enough; an unusual look needs weakened support too (a mouth opening looks unusual but
    // keeps its contour).
    double covered_score(double z, double ratio) const {
        const double weak = (0.6 - ratio) / 0.08;
        const double unusual = std::min(z - options.threshold, (0.8 - ratio) / 0.08);
        return std::max(weak, unusual);
    }

    RegionVisibility judge(int r, const Descriptor& d, double ratio, double& z_out) {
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
        const float visible = float(1.0 / (1.0 + std::exp(covered_score(z, ratio))));
        if (visible >= 0.5f) {
            st.history.push_back(float(dmin));
            if (st.history.size() > history_size) st.history.pop_front();
            ++st.seen;
            // A new look of the region (farther than usual from every exemplar, but clearly
            // visible) waits to join the bank until no region has looked doubtful around it.
            if (z > 0.0 && z < 0.5 * options.threshold) candidates.push_back({frame, r, d});
        }
        return {visible};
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
        cv::Mat grey;
        if (!w.bgr.empty()) {
            cv::cvtColor(w.bgr, grey, cv::COLOR_BGR2GRAY);
            grey.convertTo(grey, CV_32F);
            cv::GaussianBlur(grey, grey, cv::Size(3, 3), 0.8);
        }
        static const bool debug = std::getenv("SLFACE_VIS_DEBUG") != nullptr;
        bool doubtful = false;
        for (int r = 0; r < face_region_count; ++r) {
            RegionState& st = regions[std::size_t(r)];
            const double support = grey.empty() ? -1.0 : edge_support(grey, lm, FaceRegion(r), w.scale, w.origin);
            const double usual = st.support.size() < 5 ? 0.0 : median_of({st.support.begin(), st.support.end()});
            const double ratio = support < 0 ? 0.0 : usual > 0 ? support / usual : 1.0;
            double z = 0;
            out[std::size_t(r)] = judge(r, describe(w, centres[r], d, angle, spec(FaceRegion(r))), ratio, z);
            if (out[std::size_t(r)].visible >= 0.5f && support >= 0) {
                st.support.push_back(float(support));
                if (st.support.size() > history_size) st.support.pop_front();
            }
            if (debug)
                std::fprintf(stderr, "VIS %ld %d z=%.2f sup=%.2f ratio=%.2f v=%.2f\n", frame, r, z, support, ratio,
                             out[std::size_t(r)].visible);
            doubtful = doubtful || out[std::size_t(r)].visible < 0.9f;
        }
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
