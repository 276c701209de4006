// Geometric features of eyebrows, eyes and mouth (Luzardo et al. eqs 9-20) and the per-video
// baseline. The contracts are in slface/features.hpp.
#include <algorithm>
#include <cmath>

#include "slface/features/features.hpp"

namespace slface {
inline namespace v1 {

namespace {

struct P {
    double x = 0.0, y = 0.0;
};
P operator-(P a, P b) { return {a.x - b.x, a.y - b.y}; }
P mid(P a, P b) { return {(a.x + b.x) / 2.0, (a.y + b.y) / 2.0}; }
double dist(P a, P b) { return std::hypot(a.x - b.x, a.y - b.y); }

constexpr double tiny = 1e-6;

// Indices into the 22 points, per side, read from the midline outwards.
struct SideIndex {
    int brow_inner, brow_outer, brow_first, eye_inner, eye_outer, eye_upper, eye_lower;
};
constexpr SideIndex side_index[2] = {
    {ext_left_brow + 4, ext_left_brow + 0, ext_left_brow, ext_left_eye + 1, ext_left_eye + 0, ext_left_eye + 2, ext_left_eye + 3},
    {ext_right_brow + 0, ext_right_brow + 4, ext_right_brow, ext_right_eye + 0, ext_right_eye + 1, ext_right_eye + 2,
     ext_right_eye + 3},
};

}  // namespace

const char* element_name(FacialElement element) {
    switch (element) {
        case FacialElement::eyebrow: return "eyebrow";
        case FacialElement::eye: return "eye";
        case FacialElement::vertical_mouth: return "v_mouth";
        case FacialElement::horizontal_mouth: return "h_mouth";
    }
    return "unknown";
}

std::optional<FacialElement> parse_element(const std::string& name) {
    if (name == "eyebrow") return FacialElement::eyebrow;
    if (name == "eye") return FacialElement::eye;
    if (name == "v_mouth" || name == "vertical_mouth") return FacialElement::vertical_mouth;
    if (name == "h_mouth" || name == "horizontal_mouth") return FacialElement::horizontal_mouth;
    return std::nullopt;
}

const char* feature_name(int feature) {
    static const char* names[facial_feature_count] = {"B0",  "B1_0", "B2_0", "B3_0", "B4_0", "B5_0", "B1_1", "B2_1", "B3_1",
                                                       "B4_1", "B5_1", "E_0",  "E_1",  "Mw",   "M1",   "M2",   "M3",   "M4",   "Mi"};
    return feature >= 0 && feature < facial_feature_count ? names[feature] : "?";
}

bool FacialFeatures::element_measured(FacialElement element) const {
    for (int f : element_feature_indices(element))
        if (!measured[std::size_t(f)]) return false;
    return true;
}

FacialFeatures compute_facial_features(const std::array<Point2, ext_point_count>& points, const MeasuredParts& parts) {
    FacialFeatures out;
    auto set = [&](int f, double v) {
        if (std::isfinite(v)) {
            out.value[std::size_t(f)] = v;
            out.measured[std::size_t(f)] = true;
        }
    };
    std::array<P, ext_point_count> raw;
    for (int i = 0; i < ext_point_count; ++i) raw[std::size_t(i)] = {double(points[std::size_t(i)].x), double(points[std::size_t(i)].y)};
    for (const P& p : raw)
        if (!std::isfinite(p.x) || !std::isfinite(p.y)) return out;
    const bool brow_ok[2] = {parts.left_brow, parts.right_brow};
    const bool eye_ok[2] = {parts.left_eye, parts.right_eye};

    // Face slope: from the mouth corners (the paper), else the eye centres.
    const P m1 = raw[ext_mouth + 0], m2 = raw[ext_mouth + 1];
    const P eye_centre[2] = {mid(raw[ext_left_eye + 0], raw[ext_left_eye + 1]), mid(raw[ext_right_eye + 0], raw[ext_right_eye + 1])};
    std::optional<double> angle;
    if (parts.mouth && dist(m1, m2) > tiny) angle = std::atan2(m2.y - m1.y, m2.x - m1.x);
    else if (eye_ok[0] && eye_ok[1] && dist(eye_centre[0], eye_centre[1]) > tiny)
        angle = std::atan2(eye_centre[1].y - eye_centre[0].y, eye_centre[1].x - eye_centre[0].x);

    // Points in the face frame (level), turned about the mouth-corner centre.
    std::array<P, ext_point_count> q = raw;
    if (angle) {
        const double c = std::cos(-*angle), s = std::sin(-*angle);
        const P o = mid(m1, m2);
        for (std::size_t i = 0; i < q.size(); ++i) {
            const P d = raw[i] - o;
            q[i] = {c * d.x - s * d.y, s * d.x + c * d.y};
        }
    }

    std::optional<double> scale;
    if (eye_ok[0] && eye_ok[1]) {
        const double s = dist(eye_centre[0], eye_centre[1]);
        if (s > tiny) scale = s;
    }

    // Eyebrows.
    if (scale && brow_ok[0] && brow_ok[1])
        set(feat_brow_distance, dist(raw[std::size_t(side_index[0].brow_inner)], raw[std::size_t(side_index[1].brow_inner)]) / *scale);
    for (int side = 0; side < 2; ++side) {
        const SideIndex& ix = side_index[side];
        const int off = side * feat_side1_offset;
        if (!brow_ok[side]) continue;
        const P bi = q[std::size_t(ix.brow_inner)], bo = q[std::size_t(ix.brow_outer)];
        if (scale && eye_ok[side]) {
            set(feat_brow_inner_eye + off, dist(raw[std::size_t(ix.brow_inner)], raw[std::size_t(ix.eye_inner)]) / *scale);
            set(feat_brow_outer_eye + off, dist(raw[std::size_t(ix.brow_outer)], raw[std::size_t(ix.eye_outer)]) / *scale);
        }
        if (!angle) continue;
        const double run = std::abs(bo.x - bi.x);
        if (run > tiny) set(feat_brow_slope + off, (bi.y - bo.y) / run);
        double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
        P brow_mean{};
        for (int i = 0; i < 5; ++i) {
            const P p = q[std::size_t(ix.brow_first + i)];
            x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
            brow_mean.x += p.x / 5.0, brow_mean.y += p.y / 5.0;
        }
        if (scale) set(feat_brow_area + off, (x1 - x0) * (y1 - y0) / (*scale * *scale));
        if (scale && eye_ok[side]) {
            // Eq. 14 in the face frame, where rho = 0: the brow centre's height above the
            // line of the face slope through the eye-corner centre. Signed (> 0: brow above).
            const P e = mid(q[std::size_t(ix.eye_inner)], q[std::size_t(ix.eye_outer)]);
            set(feat_brow_height + off, (e.y - brow_mean.y) / *scale);
        }
    }

    // Eyes.
    for (int side = 0; side < 2; ++side) {
        if (!eye_ok[side]) continue;
        const SideIndex& ix = side_index[side];
        const double w = dist(raw[std::size_t(ix.eye_inner)], raw[std::size_t(ix.eye_outer)]);
        const double h = dist(raw[std::size_t(ix.eye_upper)], raw[std::size_t(ix.eye_lower)]);
        if (w > tiny) set(feat_eye_openness + side, h / w);
    }

    // Mouth.
    if (parts.mouth) {
        const P centre = mid(raw[ext_mouth + 0], raw[ext_mouth + 1]);
        const double w = dist(raw[ext_mouth + 0], raw[ext_mouth + 1]);
        const double h1 = dist(raw[ext_mouth + 2], centre), h2 = dist(raw[ext_mouth + 3], centre);
        if (scale) set(feat_mouth_width, w / *scale);
        if (w > tiny) {
            set(feat_mouth_upper, h1 / w);
            set(feat_mouth_lower, h2 / w);
        }
        if (h1 + h2 > tiny) set(feat_mouth_aspect, w / (h1 + h2));
        if (h2 > tiny) set(feat_mouth_lip_ratio, h1 / h2);
    }
    return out;
}

FacialFeatures compute_facial_features(const FaceLandmarks& landmarks, const MeasuredParts& parts) {
    FacialFeatures out = compute_facial_features(landmarks.extended, parts);
    if (!parts.mouth) return out;
    const auto& s = landmarks.shape;
    const auto& e = landmarks.extended;
    const P m1{e[ext_mouth].x, e[ext_mouth].y}, m2{e[ext_mouth + 1].x, e[ext_mouth + 1].y};
    const double w = dist(m1, m2);
    if (!(w > 1e-9)) return out;
    // The face's vertical: perpendicular to the mouth-corner line.
    const double ux = (m2.x - m1.x) / w, uy = (m2.y - m1.y) / w;
    const double nx = -uy, ny = ux;
    double upper = 0.0, lower = 0.0;
    for (int i : {61, 62, 63}) upper += (s[std::size_t(i)].x * nx + s[std::size_t(i)].y * ny) / 3.0;
    for (int i : {65, 66, 67}) lower += (s[std::size_t(i)].x * nx + s[std::size_t(i)].y * ny) / 3.0;
    const double gap = std::max(0.0, lower - upper) / w;
    if (std::isfinite(gap)) {
        out.value[feat_mouth_inner_gap] = gap;
        out.measured[feat_mouth_inner_gap] = true;
    }
    return out;
}

const std::vector<int>& element_feature_indices(FacialElement element) {
    static const std::vector<int> brow = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    static const std::vector<int> eye = {feat_eye_openness, feat_eye_openness + 1};
    static const std::vector<int> vmouth = {feat_mouth_upper, feat_mouth_lower, feat_mouth_aspect, feat_mouth_inner_gap};
    static const std::vector<int> hmouth = {feat_mouth_width, feat_mouth_aspect, feat_mouth_lip_ratio, feat_mouth_upper,
                                            feat_mouth_lower};
    static const std::vector<int> none;
    switch (element) {
        case FacialElement::eyebrow: return brow;
        case FacialElement::eye: return eye;
        case FacialElement::vertical_mouth: return vmouth;
        case FacialElement::horizontal_mouth: return hmouth;
    }
    return none;
}

int default_pca_components(FacialElement element) {
    switch (element) {
        case FacialElement::eyebrow: return 4;
        case FacialElement::eye: return 2;
        case FacialElement::vertical_mouth: return 1;
        case FacialElement::horizontal_mouth: return 3;
    }
    return 1;
}

std::optional<std::vector<double>> element_features(const FacialFeatures& features, FacialElement element) {
    const auto& idx = element_feature_indices(element);
    if (idx.empty()) return std::nullopt;
    std::vector<double> v;
    v.reserve(idx.size());
    for (int f : idx) {
        if (!features.measured[std::size_t(f)]) return std::nullopt;
        v.push_back(features.value[std::size_t(f)]);
    }
    return v;
}

bool baseline_scaled(int feature) {
    switch (feature) {
        case feat_brow_inner_eye:
        case feat_brow_outer_eye:
        case feat_brow_height:
        case feat_brow_inner_eye + feat_side1_offset:
        case feat_brow_outer_eye + feat_side1_offset:
        case feat_brow_height + feat_side1_offset:
        case feat_mouth_width: return true;
        default: return false;
    }
}

FeatureBaseline::FeatureBaseline() {
    divisor_.fill(1.0);
    defined_.fill(true);
}

bool baseline_scaled(int feature, const BaselineOptions& options) {
    return baseline_scaled(feature) ||
           (options.scale_eyes && (feature == feat_eye_openness || feature == feat_eye_openness + 1)) ||
           (options.scale_mouth &&
            (feature == feat_mouth_upper || feature == feat_mouth_lower || feature == feat_mouth_aspect));
}

FeatureBaseline FeatureBaseline::compute(const std::vector<FacialFeatures>& frames, const BaselineOptions& options) {
    return compute(frames.size(), [&frames](std::size_t i) { return &frames[i]; }, options);
}

FeatureBaseline FeatureBaseline::compute(std::size_t n, const std::function<const FacialFeatures*(std::size_t)>& frame,
                                         const BaselineOptions& options) {
    if (options.frames < 0 || (options.method == BaselineMethod::first_frames_mean && options.frames < 1))
        throw Error(ErrorCode::invalid_argument, "baseline: frames must be >= 1 for the first-frames mean and >= 0 for the median");
    FeatureBaseline b;
    if (options.method == BaselineMethod::none) return b;
    for (int f = 0; f < facial_feature_count; ++f) {
        if (!baseline_scaled(f, options)) continue;
        std::vector<double> values;
        // first_frames_mean: the first `frames` frames where f is measured; median: f where
        // measured in the leading `frames` frames with features (0: all).
        const auto leading = std::size_t(options.frames);
        std::size_t seen = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (options.method == BaselineMethod::first_frames_mean ? values.size() >= leading
                                                                    : leading > 0 && seen >= leading)
                break;
            const FacialFeatures* fr = frame(i);
            if (!fr) continue;
            ++seen;
            if (fr->measured[std::size_t(f)]) values.push_back(fr->value[std::size_t(f)]);
        }
        double ref = 0.0;
        if (!values.empty()) {
            if (options.method == BaselineMethod::first_frames_mean) {
                for (double v : values) ref += v / double(values.size());
            } else {
                const std::size_t m = values.size() / 2;
                std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(m), values.end());
                ref = values[m];
                if (values.size() % 2 == 0) ref = (*std::max_element(values.begin(), values.begin() + std::ptrdiff_t(m)) + ref) / 2.0;
            }
        }
        const bool ok = !values.empty() && std::isfinite(ref) && std::abs(ref) >= 1e-9;
        b.defined_[std::size_t(f)] = ok;
        b.divisor_[std::size_t(f)] = ok ? ref : 1.0;
    }
    return b;
}

FacialFeatures FeatureBaseline::apply(const FacialFeatures& frame) const {
    FacialFeatures out = frame;
    for (std::size_t f = 0; f < out.value.size(); ++f) {
        if (!defined_[f]) {
            out.measured[f] = false;
            out.value[f] = 0.0;
        } else if (out.measured[f]) {
            out.value[f] /= divisor_[f];
        }
    }
    return out;
}

bool FeatureBaseline::defined(int feature) const {
    return feature >= 0 && feature < facial_feature_count && defined_[std::size_t(feature)];
}
double FeatureBaseline::divisor(int feature) const {
    return feature >= 0 && feature < facial_feature_count ? divisor_[std::size_t(feature)] : 1.0;
}

}  // namespace v1
}  // namespace slface
