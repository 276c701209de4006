// The 22 extended points against clmtrackr's hand-placed points (see landmark_eval.hpp).
#include "slface/research/landmark_eval.hpp"
#include "slface/core/video_reader.hpp"
#include "slface/face/still_faces.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace slface {
inline namespace v1 {

namespace {

// A cursor over the page's text, for the two JavaScript literals we need.
struct Cursor {
    const std::string& s;
    std::size_t i = 0;

    void skip_space() {
        while (i < s.size()) {
            if (std::isspace(static_cast<unsigned char>(s[i]))) {
                ++i;
            } else if (s.compare(i, 2, "//") == 0) {  // a line comment inside the literal
                while (i < s.size() && s[i] != '\n') ++i;
            } else if (s.compare(i, 2, "/*") == 0) {
                const auto end = s.find("*/", i + 2);
                i = end == std::string::npos ? s.size() : end + 2;
            } else {
                break;
            }
        }
    }
    bool eat(char c) {
        skip_space();
        if (i < s.size() && s[i] == c) {
            ++i;
            return true;
        }
        return false;
    }
    bool peek(char c) {
        skip_space();
        return i < s.size() && s[i] == c;
    }
    // A "..." or '...' string (no escapes are needed in this page; \x is taken literally).
    bool string(std::string& out) {
        skip_space();
        if (i >= s.size() || (s[i] != '"' && s[i] != '\'')) return false;
        const char q = s[i++];
        out.clear();
        while (i < s.size() && s[i] != q) {
            if (s[i] == '\\' && i + 1 < s.size()) ++i;
            out += s[i++];
        }
        if (i >= s.size()) return false;
        ++i;
        return true;
    }
    // An unquoted identifier key (id : [...]) is accepted as well.
    bool key(std::string& out) {
        if (string(out)) return true;
        skip_space();
        const std::size_t b = i;
        while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_' || s[i] == '$')) ++i;
        out = s.substr(b, i - b);
        return !out.empty();
    }
    bool number(double& out) {
        skip_space();
        if (i >= s.size()) return false;
        const char* begin = s.c_str() + i;
        char* end = nullptr;
        out = std::strtod(begin, &end);
        if (end == begin) return false;
        i += std::size_t(end - begin);
        return true;
    }
    // Skips one value we do not need (balanced brackets, strings).
    void skip_value() {
        skip_space();
        int depth = 0;
        std::string dummy;
        while (i < s.size()) {
            const char c = s[i];
            if (c == '"' || c == '\'') {
                string(dummy);
                continue;
            }
            if (c == '[' || c == '{') ++depth;
            if (c == ']' || c == '}') {
                if (depth == 0) return;
                --depth;
            }
            if (c == ',' && depth == 0) return;
            ++i;
        }
    }
};

// [[x, y], [x, y], ...] -> points; false if it is not such an array (the cursor is then past it).
bool point_array(Cursor& c, std::vector<Point2>& out) {
    out.clear();
    const std::size_t start = c.i;
    if (!c.eat('[')) return false;
    bool ok = true;
    if (c.eat(']')) return true;
    for (;;) {
        double x = 0, y = 0;
        if (c.eat('[') && c.number(x) && c.eat(',') && c.number(y) && c.eat(']')) {
            ok = ok && std::isfinite(x) && std::isfinite(y);
            out.push_back({float(x), float(y)});
        } else {
            ok = false;
            c.i = start;
            c.skip_value();
            return false;
        }
        if (c.eat(',')) {
            if (c.peek(']')) {  // a trailing comma
                c.eat(']');
                break;
            }
            continue;
        }
        if (c.eat(']')) break;
        c.i = start;
        c.skip_value();
        return false;
    }
    return ok;
}

// The value of the first `name` followed by '=' or ':' and then '{', as the position of '{'.
std::size_t find_object(const std::string& text, const std::string& name) {
    std::size_t pos = 0;
    while ((pos = text.find(name, pos)) != std::string::npos) {
        const bool word_start = pos == 0 || !(std::isalnum(static_cast<unsigned char>(text[pos - 1])) || text[pos - 1] == '_');
        std::size_t j = pos + name.size();
        const bool word_end = j >= text.size() || !(std::isalnum(static_cast<unsigned char>(text[j])) || text[j] == '_');
        if (word_start && word_end) {
            while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
            if (j < text.size() && (text[j] == '=' || text[j] == ':')) {
                ++j;
                while (j < text.size() && std::isspace(static_cast<unsigned char>(text[j]))) ++j;
                if (j < text.size() && (text[j] == '{' || text[j] == '[')) return j;
            }
        }
        pos += name.size();
    }
    return std::string::npos;
}

std::string base_name(const std::string& path) {
    const auto slash = path.find_last_of("/\\");
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

// id -> image file name from the page's `images` list of {"id": ..., "path": ...} objects.
std::map<std::string, std::string> image_names(const std::string& text) {
    std::map<std::string, std::string> names;
    const std::size_t at = find_object(text, "images");
    if (at == std::string::npos || text[at] != '[') return names;
    Cursor c{text, at};
    c.eat('[');
    while (c.i < text.size() && !c.eat(']')) {
        if (c.eat(',')) continue;
        if (!c.eat('{')) {
            c.skip_value();
            if (!c.eat(',')) break;
            continue;
        }
        std::string id, path, k, v;
        while (c.i < text.size() && !c.eat('}')) {
            if (c.eat(',')) continue;
            if (!c.key(k) || !c.eat(':')) return names;
            if (c.string(v)) {
                if (k == "id") id = v;
                if (k == "path") path = v;
            } else {
                c.skip_value();
            }
        }
        if (!id.empty() && !path.empty()) names[id] = base_name(path);
    }
    return names;
}

double dist(const Point2& a, const Point2& b) { return std::hypot(double(a.x) - b.x, double(a.y) - b.y); }

// Points at the fractions 0, 1/4, ..., 1 of the arc length of a polyline.
std::array<Point2, 5> along(const std::array<Point2, 4>& poly) {
    std::array<double, 4> cum{};
    for (int i = 1; i < 4; ++i) cum[std::size_t(i)] = cum[std::size_t(i - 1)] + dist(poly[std::size_t(i - 1)], poly[std::size_t(i)]);
    std::array<Point2, 5> out{};
    const double total = cum[3];
    for (int k = 0; k < 5; ++k) {
        const double t = total * k / 4.0;
        int seg = 0;
        while (seg < 2 && cum[std::size_t(seg + 1)] < t) ++seg;
        const double len = cum[std::size_t(seg + 1)] - cum[std::size_t(seg)];
        const double f = len > 0 ? std::clamp((t - cum[std::size_t(seg)]) / len, 0.0, 1.0) : 0.0;
        const Point2& a = poly[std::size_t(seg)];
        const Point2& b = poly[std::size_t(seg + 1)];
        out[std::size_t(k)] = {float(a.x + f * (b.x - a.x)), float(a.y + f * (b.y - a.y))};
    }
    if (total <= 0) out.fill(poly[0]);
    return out;
}

std::string slurp_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::io, "cannot read " + path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

bool exists(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return bool(in);
}

}  // namespace

std::vector<ClmtrackrAnnotation> parse_clmtrackr_annotations(const std::string& html) {
    const std::size_t at = find_object(html, "masks");
    if (at == std::string::npos || html[at] != '{')
        throw Error(ErrorCode::decode, "no 'masks' object of hand-placed points in the clmtrackr page");
    const auto names = image_names(html);
    std::vector<ClmtrackrAnnotation> out;
    Cursor c{html, at};
    c.eat('{');
    std::vector<Point2> pts;
    while (c.i < html.size() && !c.eat('}')) {
        if (c.eat(',')) continue;
        std::string id;
        if (!c.key(id) || !c.eat(':')) break;
        if (point_array(c, pts) && int(pts.size()) == clmtrackr_point_count) {
            ClmtrackrAnnotation a;
            a.id = id;
            const auto it = names.find(id);
            if (it != names.end()) a.image = it->second;
            std::copy(pts.begin(), pts.end(), a.points.begin());
            out.push_back(std::move(a));
        }
    }
    return out;
}

std::vector<ClmtrackrAnnotation> read_clmtrackr_annotations(const std::string& path) {
    return parse_clmtrackr_annotations(slurp_file(path));
}

std::array<Point2, ext_point_count> clmtrackr_to_extended(const std::array<Point2, clmtrackr_point_count>& p) {
    std::array<Point2, ext_point_count> e{};
    const auto left_brow = along({p[19], p[20], p[21], p[22]});
    const auto right_brow = along({p[18], p[17], p[16], p[15]});
    for (int i = 0; i < 5; ++i) {
        e[std::size_t(ext_left_brow + i)] = left_brow[std::size_t(i)];
        e[std::size_t(ext_right_brow + i)] = right_brow[std::size_t(i)];
    }
    e[ext_left_eye + 0] = p[23];
    e[ext_left_eye + 1] = p[25];
    e[ext_left_eye + 2] = p[24];
    e[ext_left_eye + 3] = p[26];
    e[ext_right_eye + 0] = p[30];
    e[ext_right_eye + 1] = p[28];
    e[ext_right_eye + 2] = p[29];
    e[ext_right_eye + 3] = p[31];
    e[ext_mouth + 0] = p[44];
    e[ext_mouth + 1] = p[50];
    e[ext_mouth + 2] = p[47];
    e[ext_mouth + 3] = p[53];
    return e;
}

double clmtrackr_inter_ocular(const std::array<Point2, clmtrackr_point_count>& p) { return dist(p[23], p[28]); }

std::vector<FaceLandmarks> detect_face_landmarks(const cv::Mat& image, const FaceDetector& detector,
                                                 const LandmarkDetector& landmarks) {
    if (!image.empty() && image.type() != CV_8UC1 && image.type() != CV_8UC3)
        throw Error(ErrorCode::invalid_argument, "detect_face_landmarks: the image must be 8-bit grey or BGR");
    std::vector<FaceLandmarks> out;
    for (const auto& f : find_still_faces(image, detector, landmarks)) out.push_back(f.landmarks);
    return out;
}

LandmarkEvaluation evaluate_landmarks(const LandmarkEvalOptions& options) {
    std::string html = options.annotations;
    if (html.empty()) {
        html = options.media_dir + "/../facesubstitution.html";
        if (!exists(html)) html = options.media_dir + "/facesubstitution.html";
    }
    const auto annotations = read_clmtrackr_annotations(html);

    const FaceDetector detector;
    const LandmarkDetector shape(options.shape_predictor);
    const LandmarkEnsemble lem({LandmarkMethod::lem, options.table});
    const LandmarkEnsemble dlib({LandmarkMethod::dlib, options.table});
    const LandmarkEnsemble ens({LandmarkMethod::ensemble, options.table});

    LandmarkEvaluation ev;
    ev.table = options.table;
    std::array<std::array<double, landmark_group_count>, 3> sum{};
    std::array<double, landmark_group_count> sum_dlib_where_lem{};
    std::array<int, landmark_group_count> points_per_image{};
    for (int i = 0; i < ext_point_count; ++i) ++points_per_image[std::size_t(landmark_group_of(i))];

    for (const auto& a : annotations) {
        if (a.image.empty()) continue;
        ++ev.annotated;
        LandmarkImageResult r;
        r.id = a.id;
        r.image = a.image;
        for (auto& m : r.error) m.fill(-1.0);
        cv::Mat bgr;
        try {
            bgr = read_image(options.media_dir + "/" + a.image);  // the pixel limit, from the header
        } catch (const Error&) {
        }
        r.readable = !bgr.empty();
        const auto truth = clmtrackr_to_extended(a.points);
        r.inter_ocular = clmtrackr_inter_ocular(a.points);
        if (r.readable && r.inter_ocular > 0) {
            const auto faces = detect_face_landmarks(bgr, detector, shape);
            // The face nearest the annotation (the crops hold one face; this guards against a
            // false detection in the background).
            Point2 gt{};
            for (const auto& q : a.points) {
                gt.x += q.x / float(clmtrackr_point_count);
                gt.y += q.y / float(clmtrackr_point_count);
            }
            const FaceLandmarks* best = nullptr;
            double best_d = std::numeric_limits<double>::max();
            for (const auto& f : faces) {
                const double d = dist(f.shape_bounds().centre(), gt);
                if (d < best_d) best_d = d, best = &f;
            }
            if (best) {
                r.face_found = true;
                ++ev.evaluated;
                const LandmarkEnsemble* methods[3] = {&lem, &dlib, &ens};
                std::array<EnsembleLandmarks, 3> got;
                for (int m = 0; m < 3; ++m) got[std::size_t(m)] = methods[m]->locate(bgr, *best);
                for (int m = 0; m < 3; ++m) {
                    for (int i = 0; i < ext_point_count; ++i) {
                        const auto& g = got[std::size_t(m)];
                        if (m == int(LandmarkMethod::lem) && g.source[std::size_t(i)] != PointSource::lem) continue;
                        const double e = dist(g.points[std::size_t(i)], truth[std::size_t(i)]) / r.inter_ocular;
                        r.error[std::size_t(m)][std::size_t(i)] = e;
                        const auto grp = std::size_t(landmark_group_of(i));
                        sum[std::size_t(m)][grp] += e;
                        ++ev.by_method[std::size_t(m)][grp].points;
                        if (m == int(LandmarkMethod::lem)) {
                            const double ed =
                                dist(got[std::size_t(LandmarkMethod::dlib)].points[std::size_t(i)], truth[std::size_t(i)]) /
                                r.inter_ocular;
                            sum_dlib_where_lem[grp] += ed;
                            ++ev.dlib_where_lem[grp].points;
                        }
                    }
                }
            }
        }
        ev.images.push_back(std::move(r));
    }
    for (int m = 0; m < 3; ++m)
        for (int g = 0; g < landmark_group_count; ++g) {
            auto& ge = ev.by_method[std::size_t(m)][std::size_t(g)];
            ge.mean = ge.points ? sum[std::size_t(m)][std::size_t(g)] / ge.points : 0.0;
        }
    for (int g = 0; g < landmark_group_count; ++g) {
        auto& ge = ev.dlib_where_lem[std::size_t(g)];
        ge.mean = ge.points ? sum_dlib_where_lem[std::size_t(g)] / ge.points : 0.0;
        const auto& l = ev.by_method[std::size_t(LandmarkMethod::lem)][std::size_t(g)];
        const bool enough = 2 * l.points >= ev.evaluated * points_per_image[std::size_t(g)] && l.points > 0;
        ev.recommended.best[std::size_t(g)] = enough && l.mean < ge.mean ? LandmarkMethod::lem : LandmarkMethod::dlib;
    }
    return ev;
}

}  // namespace v1
}  // namespace slface
