// slface-synth hands: the geometry, the episodes and the drawing of the hand (see hands.hpp).
#include "hands.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace slface_synth {

namespace {

constexpr double kDeg = M_PI / 180.0;

cv::Point2d centre(const Landmarks68& p, int from, int to) {
    cv::Point2d c(0, 0);
    for (int i = from; i <= to; ++i) c += cv::Point2d(p[size_t(i)]);
    return c * (1.0 / (to - from + 1));
}

std::vector<cv::Point2f> points(const Landmarks68& p, int from, int to) {
    return std::vector<cv::Point2f>(p.begin() + from, p.begin() + to + 1);
}

/// The brow band: the brow points, then the same points moved 35% toward the eye's centre,
/// in reverse order (one closed outline).
std::vector<cv::Point2f> brow_band(const Landmarks68& p, int brow_first, int eye_first) {
    const cv::Point2d eye = centre(p, eye_first, eye_first + 5);
    std::vector<cv::Point2f> band = points(p, brow_first, brow_first + 4);
    for (int i = brow_first + 4; i >= brow_first; --i) {
        const cv::Point2d b(p[size_t(i)]);
        band.emplace_back(b + 0.35 * (eye - b));
    }
    return band;
}

double smoothstep(double s) {
    s = std::min(1.0, std::max(0.0, s));
    return s * s * (3 - 2 * s);
}

cv::Matx33d rot_x(double a) { const double c = std::cos(a), s = std::sin(a); return {1, 0, 0, 0, c, -s, 0, s, c}; }
cv::Matx33d rot_y(double a) { const double c = std::cos(a), s = std::sin(a); return {c, 0, s, 0, 1, 0, -s, 0, c}; }
cv::Matx33d rot_z(double a) { const double c = std::cos(a), s = std::sin(a); return {c, -s, 0, s, c, 0, 0, 0, 1}; }

/// The target of an episode's kind in one frame: the image point, the fingers' direction
/// (before roll and wobble) and the anchor on the hand.
struct Target {
    cv::Point2d at;
    double angle_deg = 0;
    cv::Point2d anchor;
};

/// From image-left (side 0) the fingers point to the image's right (-90), from the right +90.
double sideways(int side) { return side == 0 ? -90.0 : 90.0; }

Target kind_target(const Episode& ep, const Landmarks68& p, double len) {
    const cv::Point2d mouth = centre(p, 48, 59), leye = centre(p, 36, 41), reye = centre(p, 42, 47);
    const cv::Point2d chin(p[8]), brow_mid = 0.5 * (cv::Point2d(p[19]) + cv::Point2d(p[24]));
    const cv::Point2d up = (brow_mid - chin) * (1.0 / std::max(1e-6, cv::norm(brow_mid - chin)));
    HandKind k = ep.kind;
    if (k == HandKind::flash) k = ep.flash_eyes ? HandKind::eyes : HandKind::mouth;
    switch (k) {
    case HandKind::mouth: return {mouth, sideways(ep.side), {0, 0.45}};
    case HandKind::left_eye: return {leye, sideways(0), {0, 0.5}};
    case HandKind::right_eye: return {reye, sideways(1), {0, 0.5}};
    case HandKind::eyes: return {0.5 * (leye + reye), sideways(ep.side), {0, 0.35}};
    case HandKind::brow: {
        const cv::Point2d brow = ep.side == 0 ? centre(p, 17, 21) : centre(p, 22, 26);
        return {brow + up * (0.03 * len), sideways(ep.side), {0, 0.5}};
    }
    case HandKind::lower_face: return {0.5 * (mouth + chin), sideways(ep.side), {0, 0.05}};
    case HandKind::face: return {cv::Point2d(p[30]), 0.0, {0, 0.1}};
    default: {  // near: beside the face's outline on the episode's side, fingers up, at the nose's height
        double x = ep.side == 0 ? 1e9 : -1e9;
        for (int i = 0; i <= 26; ++i) x = ep.side == 0 ? std::min(x, double(p[size_t(i)].x)) : std::max(x, double(p[size_t(i)].x));
        const double out = 0.42 * len;
        return {{ep.side == 0 ? x - out : x + out, double(p[30].y)}, 0.0, {0, 0}};
    }
    }
}

/// Where the anchor starts (entry) or ends (exit): beyond `edge` of the image.
cv::Point2d off_screen(int edge, const cv::Point2d& target, const cv::Size& size, double len) {
    if (edge == 1) return {-0.8 * len, target.y};
    if (edge == 2) return {size.width + 0.8 * len, target.y};
    return {target.x, size.height + 0.8 * len};
}

}  // namespace

const char* region_key(int region) {
    static const char* const names[region_count] = {"mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face"};
    return region >= 0 && region < region_count ? names[region] : "?";
}

RegionPolygons region_polygons(const Landmarks68& p) {
    RegionPolygons r;
    r[0] = points(p, 48, 59);
    r[1] = points(p, 36, 41);
    r[2] = points(p, 42, 47);
    r[3] = brow_band(p, 17, 36);
    r[4] = brow_band(p, 22, 42);
    cv::convexHull(points(p, 0, 26), r[5]);
    return r;
}

double covered_fraction(const cv::Mat& alpha, const std::vector<cv::Point2f>& polygon) {
    CV_Assert(alpha.type() == CV_32F);
    if (polygon.size() < 3) return 0;
    const cv::Rect box = cv::boundingRect(polygon) & cv::Rect(0, 0, alpha.cols, alpha.rows);
    if (box.empty()) return 0;
    constexpr int shift = 4;  // sub-pixel vertices
    std::vector<cv::Point> fixed;
    for (const auto& q : polygon)
        fixed.emplace_back(int(std::lround((q.x - box.x) * (1 << shift))), int(std::lround((q.y - box.y) * (1 << shift))));
    cv::Mat mask = cv::Mat::zeros(box.size(), CV_8U);
    cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{fixed}, cv::Scalar(255), cv::LINE_8, shift);
    const int n = cv::countNonZero(mask);
    if (n == 0) return 0;
    cv::Mat weight;
    mask.convertTo(weight, CV_32F, 1.0 / 255);
    return cv::sum(alpha(box).mul(weight))[0] / n;
}

const char* hand_kind_name(HandKind k) {
    static const char* const names[hand_kind_count] = {"mouth", "left_eye", "right_eye", "eyes", "brow",
                                                       "lower_face", "face", "flash", "near"};
    return names[int(k)];
}

std::vector<Episode> plan_episodes(long frames, double fps, std::uint64_t seed) {
    if (!(fps > 0)) throw std::invalid_argument("plan_episodes: fps must be > 0");
    Rng rng(seed * 0x9E3779B97F4A7C15ull + 0x68616e6473ull);
    rng.next();
    std::vector<Episode> out;
    long t = long(std::ceil(2.0 * fps));
    for (int i = 0;; ++i) {
        Episode e;
        e.index = i;
        e.kind = HandKind(int((std::uint64_t(i) + seed % hand_kind_count) % hand_kind_count));
        const long n = std::max(10L, std::lround(rng.uniform(0.4, 1.6) * fps));
        long in = std::max(3L, std::lround(0.3 * double(n))), out_n = in;
        if (e.kind == HandKind::flash) in = out_n = 2;
        const long hold = e.kind == HandKind::flash ? 3 : n - in - out_n;
        e.side = rng.below(2);
        e.flash_eyes = rng.below(2) == 1;
        e.mirrored = rng.below(2) == 1;
        e.size = rng.uniform(0.8, 1.0);
        e.tint = rng.uniform(0.9, 1.1);
        e.phase = rng.uniform(0, 2 * M_PI);
        const bool up = e.kind == HandKind::face || e.kind == HandKind::near;
        const int side_edge = e.kind == HandKind::left_eye ? 1 : e.kind == HandKind::right_eye ? 2 : 1 + e.side;
        e.entry_edge = up ? 0 : side_edge;
        e.exit_edge = up || rng.below(3) ? e.entry_edge : 0;
        const long gap = long(std::ceil(rng.uniform(2.0, 2.4) * fps));
        e.first = t;
        e.hold_first = t + in;
        e.hold_last = e.hold_first + hold - 1;
        e.last = e.hold_last + out_n;
        if (e.last >= frames) break;
        out.push_back(e);
        t = e.last + 1 + gap;
    }
    return out;
}

double face_height(const Landmarks68& p) {
    const cv::Point2d brow_mid = 0.5 * (cv::Point2d(p[19]) + cv::Point2d(p[24]));
    return 1.3 * cv::norm(brow_mid - cv::Point2d(p[8]));
}

HandPlacement place_hand(const Episode& ep, long frame_index, const Landmarks68& p, const cv::Size& size, double fps) {
    HandPlacement h;
    h.length_px = ep.size * face_height(p);
    const Target target = kind_target(ep, p, h.length_px);
    const double t = double(frame_index) / fps;
    const double roll = std::atan2(-(p[45].y - p[36].y), p[45].x - p[36].x) / kDeg;  // > 0: counter-clockwise
    h.angle_deg = target.angle_deg + roll + 8 * std::sin(2 * M_PI * 0.6 * t + ep.phase);
    h.yaw_deg = 12 * std::sin(2 * M_PI * 0.4 * t + 1.3 * ep.phase);
    h.pitch_deg = 10 * std::sin(2 * M_PI * 0.5 * t + 0.7 * ep.phase);
    h.anchor = target.anchor;
    if (frame_index < ep.hold_first) {
        const double s = double(frame_index - ep.first + 1) / double(ep.hold_first - ep.first + 1);
        const cv::Point2d from = off_screen(ep.entry_edge, target.at, size, h.length_px);
        h.anchor_px = from + smoothstep(s) * (target.at - from);
    } else if (frame_index > ep.hold_last) {
        const double s = double(frame_index - ep.hold_last) / double(ep.last - ep.hold_last + 1);
        const cv::Point2d to = off_screen(ep.exit_edge, target.at, size, h.length_px);
        h.anchor_px = target.at + smoothstep(s) * (to - target.at);
    } else {
        h.anchor_px = target.at;
    }
    return h;
}

HandLayer draw_hand(const Head& hand, const HandPlacement& where, const cv::Size& frame_size, const cv::Vec3f& skin_bgr) {
    const Camera cam = make_camera(frame_size.width, frame_size.height);
    Light light;
    light.dir = cv::Vec3d(0.2, 0.5, 1.0);
    light.ambient = 0.5;
    light.diffuse = 0.55;
    const double frontal_shade = light.ambient + light.diffuse * cv::normalize(light.dir)[2];
    Head tinted = hand;
    const cv::Vec3f albedo = skin_bgr * float(1.0 / (255.0 * frontal_shade));
    for (auto& c : tinted.mesh.col) c = albedo;
    // Hand frame -> W: fingers at angle_deg from up (counter-clockwise), palm toward the camera.
    const cv::Matx33d r_w = rot_z(where.angle_deg * kDeg) * rot_y(where.yaw_deg * kDeg) * rot_x(where.pitch_deg * kDeg);
    const double dist = hand.height * cam.f / std::max(1.0, where.length_px);
    const cv::Vec3d a_w = r_w * cv::Vec3d(where.anchor.x * hand.height, where.anchor.y * hand.height, 0);
    const cv::Vec3d ray((where.anchor_px.x - cam.cx) / cam.f, (where.anchor_px.y - cam.cy) / cam.f, 1.0);
    const cv::Vec3d t_cam = ray * dist - cv::Vec3d(a_w[0], -a_w[1], -a_w[2]);
    cv::Mat canvas = cv::Mat::zeros(frame_size, CV_8UC3);
    HandLayer layer;
    render(tinted, r_w, t_cam, cam, light, canvas, 2, &layer.alpha);
    canvas.convertTo(layer.colour, CV_32FC3);
    cv::GaussianBlur(layer.colour, layer.colour, cv::Size(3, 3), 0.6);
    cv::GaussianBlur(layer.alpha, layer.alpha, cv::Size(3, 3), 0.6);
    return layer;
}

void composite(cv::Mat& frame, const HandLayer& layer) {
    CV_Assert(frame.type() == CV_8UC3 && frame.size() == layer.alpha.size());
    for (int y = 0; y < frame.rows; ++y) {
        cv::Vec3b* f = frame.ptr<cv::Vec3b>(y);
        const float* a = layer.alpha.ptr<float>(y);
        const cv::Vec3f* c = layer.colour.ptr<cv::Vec3f>(y);
        for (int x = 0; x < frame.cols; ++x) {
            if (a[x] <= 0) continue;
            for (int k = 0; k < 3; ++k) f[x][k] = cv::saturate_cast<uchar>(f[x][k] * (1 - a[x]) + c[x][k]);
        }
    }
}

cv::Vec3f cheek_colour(const cv::Mat& frame, const Landmarks68& p) {
    const cv::Point2d cheeks[2] = {(cv::Point2d(p[1]) + cv::Point2d(p[2]) + cv::Point2d(p[31]) + cv::Point2d(p[41])) * 0.25,
                                   (cv::Point2d(p[15]) + cv::Point2d(p[14]) + cv::Point2d(p[35]) + cv::Point2d(p[46])) * 0.25};
    const int r = std::max(2, int(0.05 * face_height(p)));
    std::vector<uchar> ch[3];
    for (const auto& c : cheeks) {
        const cv::Rect box = cv::Rect(int(c.x) - r, int(c.y) - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, frame.cols, frame.rows);
        for (int y = box.y; y < box.y + box.height; ++y)
            for (int x = box.x; x < box.x + box.width; ++x)
                for (int k = 0; k < 3; ++k) ch[k].push_back(frame.at<cv::Vec3b>(y, x)[k]);
    }
    cv::Vec3f out(150, 160, 200);  // a skin tone when the cheeks are outside the frame
    for (int k = 0; k < 3; ++k) {
        if (ch[k].empty()) continue;
        std::nth_element(ch[k].begin(), ch[k].begin() + long(ch[k].size() / 2), ch[k].end());
        out[k] = float(ch[k][ch[k].size() / 2]);
    }
    return out;
}

Head mirror_hand(const Head& hand) {
    Head m = hand;
    for (auto& q : m.mesh.pos) q[0] = -q[0];
    for (auto& t : m.mesh.tri) std::swap(t[1], t[2]);
    m.mesh.compute_normals();
    m.identity = "right hand";
    return m;
}

}  // namespace slface_synth
