// The software rasteriser: perspective camera, z-buffer, per-vertex colour or texture,
// Gouraud-interpolated Lambert shading (one directional light + ambient), supersampling AA.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "synth.hpp"

namespace slface_synth {

namespace {
constexpr double kDeg = M_PI / 180.0;

cv::Matx33d rot_x(double a) { const double c = std::cos(a), s = std::sin(a); return {1, 0, 0, 0, c, -s, 0, s, c}; }
cv::Matx33d rot_y(double a) { const double c = std::cos(a), s = std::sin(a); return {c, 0, s, 0, 1, 0, -s, 0, c}; }
cv::Matx33d rot_z(double a) { const double c = std::cos(a), s = std::sin(a); return {c, -s, 0, s, c, 0, 0, 0, 1}; }

cv::Vec3f sample(const cv::Mat& tex, float u, float v) {
    u = u - std::floor(u);
    v = std::min(1.f, std::max(0.f, v));
    const float x = u * float(tex.cols - 1), y = v * float(tex.rows - 1);
    const int x0 = int(x), y0 = int(y);
    const int x1 = std::min(x0 + 1, tex.cols - 1), y1 = std::min(y0 + 1, tex.rows - 1);
    const float fx = x - float(x0), fy = y - float(y0);
    const cv::Vec3f* r0 = tex.ptr<cv::Vec3f>(y0);
    const cv::Vec3f* r1 = tex.ptr<cv::Vec3f>(y1);
    return (r0[x0] * (1 - fx) + r0[x1] * fx) * (1 - fy) + (r1[x0] * (1 - fx) + r1[x1] * fx) * fy;
}
/// Per vertex: screen x, y and 1/z; whether it faces the camera; its shading lit from the
/// front and from the back.
void project_vertices(const Mesh& m, const cv::Matx33d& r_w, const cv::Vec3d& t_cam, double f, double cx, double cy,
                      const Light& light, std::vector<cv::Vec3f>& sv, std::vector<float>& facing,
                      std::vector<float>& lit_front, std::vector<float>& lit_back) {
    const cv::Vec3d L = cv::normalize(light.dir);
    const size_t nv = m.pos.size();
    sv.resize(nv);
    facing.resize(nv);
    lit_front.resize(nv);
    lit_back.resize(nv);
    for (size_t i = 0; i < nv; ++i) {
        const cv::Vec3d pw = r_w * cv::Vec3d(m.pos[i][0], m.pos[i][1], m.pos[i][2]);
        const cv::Vec3d pc(pw[0] + t_cam[0], -pw[1] + t_cam[1], -pw[2] + t_cam[2]);
        const double iz = pc[2] > 1e-6 ? 1.0 / pc[2] : 0.0;
        sv[i] = cv::Vec3f(float(f * pc[0] * iz + cx), float(f * pc[1] * iz + cy), float(iz));
        const cv::Vec3d nw = r_w * cv::Vec3d(m.nrm[i][0], m.nrm[i][1], m.nrm[i][2]);
        const cv::Vec3d to_cam_w(-pc[0], pc[1], pc[2]);
        facing[i] = float(nw.dot(to_cam_w));
        const double nl = nw.dot(L);
        lit_front[i] = float(light.ambient + light.diffuse * std::max(0.0, nl));
        lit_back[i] = float(light.ambient + light.diffuse * std::max(0.0, -nl));
    }
}
}  // namespace

cv::Matx33d rotation_w(const Pose& p) {
    return rot_y(p.yaw * kDeg) * rot_x(-p.pitch * kDeg) * rot_z(p.roll * kDeg);
}

cv::Matx33d place_head(const Camera& cam, const Pose& pose, double u, double v, double dist,
                       cv::Vec3d& t_cam) {
    const cv::Vec3d d = cv::normalize(cv::Vec3d((u - cam.cx) / cam.f, (v - cam.cy) / cam.f, 1.0));
    t_cam = d * dist;
    const cv::Vec3d to_cam_w(-d[0], d[1], d[2]);  // c = diag(1,-1,-1) applied to -d
    const double a = std::atan2(to_cam_w[0], to_cam_w[2]);
    const double b = std::asin(std::max(-1.0, std::min(1.0, to_cam_w[1])));
    return rot_y(a) * rot_x(-b) * rotation_w(pose);
}

void render(const Head& head, const cv::Matx33d& r_w, const cv::Vec3d& t_cam, const Camera& cam,
            const Light& light, cv::Mat& canvas, int ss, cv::Mat* coverage) {
    CV_Assert(canvas.type() == CV_8UC3 && canvas.cols == cam.width && canvas.rows == cam.height);
    ss = std::max(1, ss);
    const int W = cam.width * ss, H = cam.height * ss;
    cv::Mat img;
    if (ss == 1) img = canvas;
    else cv::resize(canvas, img, cv::Size(W, H), 0, 0, cv::INTER_LINEAR);
    cv::Mat zbuf(H, W, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
    cv::Mat drawn;
    if (coverage) drawn = cv::Mat::zeros(H, W, CV_32F);
    const double f = cam.f * ss;
    const double cx = (cam.cx + 0.5) * ss - 0.5, cy = (cam.cy + 0.5) * ss - 0.5;
    const Mesh& m = head.mesh;
    std::vector<cv::Vec3f> sv;           // screen x, y, 1/z
    std::vector<float> facing, lit_front, lit_back;
    project_vertices(m, r_w, t_cam, f, cx, cy, light, sv, facing, lit_front, lit_back);

    for (size_t t = 0; t < m.tri.size(); ++t) {
        const cv::Vec3i& tr = m.tri[t];
        const cv::Vec3f &a = sv[tr[0]], &b = sv[tr[1]], &c = sv[tr[2]];
        if (a[2] <= 0 || b[2] <= 0 || c[2] <= 0) continue;
        const float area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if (std::fabs(area) < 1e-9f) continue;
        const int x0 = std::max(0, int(std::floor(std::min({a[0], b[0], c[0]}))));
        const int x1 = std::min(W - 1, int(std::ceil(std::max({a[0], b[0], c[0]}))));
        const int y0 = std::max(0, int(std::floor(std::min({a[1], b[1], c[1]}))));
        const int y1 = std::min(H - 1, int(std::ceil(std::max({a[1], b[1], c[1]}))));
        if (x0 > x1 || y0 > y1) continue;
        const bool back = facing[tr[0]] + facing[tr[1]] + facing[tr[2]] < 0;
        const std::vector<float>& lit = back ? lit_back : lit_front;
        const float l0 = lit[tr[0]], l1 = lit[tr[1]], l2 = lit[tr[2]];
        const cv::Mat& tex = m.tex[size_t(m.tri_mat[t])];
        const bool textured = !tex.empty();
        const size_t mi = size_t(m.tri_mat[t]);
        const cv::Vec3f key = mi < m.tex_key.size() ? m.tex_key[mi] : cv::Vec3f(-1, -1, -1);
        const bool keyed = key[0] >= 0;
        const cv::Vec2f &u0 = m.uv[tr[0]], &u1 = m.uv[tr[1]], &u2 = m.uv[tr[2]];
        const cv::Vec3f &c0 = m.col[tr[0]], &c1 = m.col[tr[1]], &c2 = m.col[tr[2]];
        const float inv = 1.0f / area;
        for (int y = y0; y <= y1; ++y) {
            float* zr = zbuf.ptr<float>(y);
            cv::Vec3b* ir = img.ptr<cv::Vec3b>(y);
            for (int x = x0; x <= x1; ++x) {
                const float px = float(x), py = float(y);
                const float w0 = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) * inv;
                const float w1 = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) * inv;
                const float w2 = 1.0f - w0 - w1;
                if (w0 < 0 || w1 < 0 || w2 < 0) continue;
                const float iz = w0 * a[2] + w1 * b[2] + w2 * c[2];
                const float z = 1.0f / iz;
                if (z >= zr[x]) continue;
                const float p0 = w0 * a[2] * z, p1 = w1 * b[2] * z, p2 = w2 * c[2] * z;  // perspective-correct
                const float shade = p0 * l0 + p1 * l1 + p2 * l2;
                cv::Vec3f albedo;
                if (textured) {
                    const cv::Vec2f uv = u0 * p0 + u1 * p1 + u2 * p2;
                    albedo = sample(tex, uv[0], uv[1]);
                    if (keyed && std::fabs(albedo[0] - key[0]) + std::fabs(albedo[1] - key[1]) +
                                     std::fabs(albedo[2] - key[2]) < 0.05f)
                        continue;
                } else {
                    albedo = c0 * p0 + c1 * p1 + c2 * p2;
                }
                zr[x] = z;
                if (coverage) drawn.at<float>(y, x) = 1.0f;
                for (int k = 0; k < 3; ++k)
                    ir[x][k] = cv::saturate_cast<uchar>(albedo[k] * shade * 255.0f);
            }
        }
    }
    if (ss != 1) cv::resize(img, canvas, canvas.size(), 0, 0, cv::INTER_AREA);
    if (coverage) {
        if (ss == 1) *coverage = drawn;
        else cv::resize(drawn, *coverage, canvas.size(), 0, 0, cv::INTER_AREA);
    }
}

Camera make_camera(int width, int height) {
    Camera c;
    c.width = width;
    c.height = height;
    c.f = std::max(width, height);
    c.cx = (width - 1) / 2.0;
    c.cy = (height - 1) / 2.0;
    return c;
}

cv::Mat render_shot(const Head& head, const Camera& cam, const Shot& shot) {
    cv::Mat canvas;
    if (shot.background.empty()) canvas = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(128, 128, 128));
    else canvas = shot.background.clone();
    const double dist = head.height * cam.f / (shot.head_frac * cam.height);
    cv::Vec3d t;
    const cv::Matx33d r = place_head(cam, shot.pose, cam.cx + shot.du * cam.width, cam.cy + shot.dv * cam.height, dist, t);
    render(head, r, t, cam, shot.light, canvas, 2);
    return canvas;
}

std::uint64_t Rng::next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
double Rng::uniform(double a, double b) { return a + (b - a) * double(next() >> 11) * (1.0 / 9007199254740992.0); }
int Rng::below(int n) { return int(next() % std::uint64_t(std::max(1, n))); }

std::vector<std::string> background_paths() {
    // Real photos without faces (not astronaut.png, camera.png; chelsea.png is a cat's face:
    // left out too, so that the only face in a frame is the rendered head).
    static const char* dir = "/usr/lib/python3/dist-packages/skimage/data/";
    static const char* names[] = {"coffee.png", "rocket.jpg", "motorcycle_left.png", "motorcycle_right.png",
                                  "brick.png", "grass.png", "gravel.png", "hubble_deep_field.jpg"};
    std::vector<std::string> out;
    for (const char* n : names)
        if (std::filesystem::exists(std::string(dir) + n)) out.push_back(std::string(dir) + n);
    if (out.empty())
        throw std::runtime_error(std::string("no background photos in ") + dir + " (apt-get install python3-skimage)");
    return out;
}

cv::Mat random_background(Rng& rng, int width, int height) {
    static std::map<std::string, cv::Mat> cache;
    const std::vector<std::string> paths = background_paths();
    const std::string& path = paths[size_t(rng.below(int(paths.size())))];
    cv::Mat& photo = cache[path];
    if (photo.empty()) {
        photo = cv::imread(path, cv::IMREAD_COLOR);
        if (photo.empty()) throw std::runtime_error("cannot read background " + path);
    }
    const double aspect = double(width) / height;
    int cw = photo.cols, ch = int(cw / aspect);
    if (ch > photo.rows) { ch = photo.rows; cw = int(ch * aspect); }
    const double s = rng.uniform(0.5, 1.0);
    cw = std::max(8, int(cw * s));
    ch = std::max(8, int(ch * s));
    const int x = rng.below(photo.cols - cw + 1), y = rng.below(photo.rows - ch + 1);
    cv::Mat out;
    cv::resize(photo(cv::Rect(x, y, cw, ch)), out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
    if (rng.below(2)) cv::flip(out, out, 1);
    return out;
}

Light random_light(Rng& rng) {
    Light l;
    const double az = rng.uniform(-60, 60) * kDeg, el = rng.uniform(-15, 60) * kDeg;
    l.dir = cv::Vec3d(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
    l.diffuse = rng.uniform(0.5, 0.9);
    l.ambient = rng.uniform(0.2, 0.45);
    return l;
}

}  // namespace slface_synth
