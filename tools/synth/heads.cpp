// Loading the 3D heads (assimp for MakeHuman, a small Open Inventor reader for the CyberHeads)
// and their frontal calibration.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "synth.hpp"

namespace fs = std::filesystem;

namespace slface_synth {

namespace {

const char* const kMakeHuman = "/usr/share/assimp/models/Collada/human.zae";
const char* const kCyberDir = "/usr/share/inventor/data/models/CyberHeads";

[[noreturn]] void fail(const std::string& msg) { throw std::runtime_error(msg); }

void require(const std::string& path, const char* package) {
    if (!fs::exists(path)) fail("missing " + path + " (apt-get install " + package + ")");
}

cv::Mat to_float_tex(const cv::Mat& img8) {
    cv::Mat bgr;
    if (img8.channels() == 4) cv::cvtColor(img8, bgr, cv::COLOR_BGRA2BGR);
    else if (img8.channels() == 1) cv::cvtColor(img8, bgr, cv::COLOR_GRAY2BGR);
    else bgr = img8;
    cv::Mat f;
    bgr.convertTo(f, CV_32FC3, 1.0 / 255.0);
    return f;
}

/// Applies a rigid transform p' = m * (p - pivot) to positions and normals.
void transform(Mesh& mesh, const cv::Matx33d& m, const cv::Vec3d& pivot) {
    for (auto& p : mesh.pos) {
        const cv::Vec3d q = m * (cv::Vec3d(p[0], p[1], p[2]) - pivot);
        p = cv::Vec3f(float(q[0]), float(q[1]), float(q[2]));
    }
    for (auto& n : mesh.nrm) {
        const cv::Vec3d q = m * cv::Vec3d(n[0], n[1], n[2]);
        n = cv::Vec3f(float(q[0]), float(q[1]), float(q[2]));
    }
}

/// Keeps the triangles whose vertices all satisfy keep(p) and drops unused vertices.
template <class Keep>
void crop(Mesh& mesh, Keep keep) {
    std::vector<int> remap(mesh.pos.size(), -1);
    Mesh out;
    out.tex = mesh.tex;
    out.tex_key = mesh.tex_key;
    for (size_t t = 0; t < mesh.tri.size(); ++t) {
        const cv::Vec3i& tr = mesh.tri[t];
        if (!keep(mesh.pos[tr[0]]) || !keep(mesh.pos[tr[1]]) || !keep(mesh.pos[tr[2]])) continue;
        cv::Vec3i nt;
        for (int k = 0; k < 3; ++k) {
            int& r = remap[tr[k]];
            if (r < 0) {
                r = int(out.pos.size());
                out.pos.push_back(mesh.pos[tr[k]]);
                out.col.push_back(mesh.col[tr[k]]);
                if (!mesh.uv.empty()) out.uv.push_back(mesh.uv[tr[k]]);
            }
            nt[k] = r;
        }
        out.tri.push_back(nt);
        out.tri_mat.push_back(mesh.tri_mat[t]);
    }
    mesh = std::move(out);
}

// ------------------------------------------------------------------------------ MakeHuman
Mesh read_assimp(const std::string& path) {
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(
        path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices);
    if (!scene || !scene->mRootNode) fail("cannot load " + path + ": " + importer.GetErrorString());
    Mesh mesh;
    for (unsigned m = 0; m < scene->mNumMaterials; ++m) {
        const aiMaterial* mat = scene->mMaterials[m];
        cv::Mat tex;
        aiString tpath;
        if (mat->GetTexture(aiTextureType_DIFFUSE, 0, &tpath) == AI_SUCCESS) {
            const aiTexture* et = scene->GetEmbeddedTexture(tpath.C_Str());
            if (!et) {  // match the embedded textures by file name
                const std::string want = fs::path(tpath.C_Str()).filename().string();
                for (unsigned k = 0; k < scene->mNumTextures && !et; ++k)
                    if (fs::path(scene->mTextures[k]->mFilename.C_Str()).filename().string() == want) et = scene->mTextures[k];
            }
            if (std::getenv("SLFACE_SYNTH_DEBUG"))
                std::fprintf(stderr, "material %u texture '%s' embedded %p (%u textures)\n", m, tpath.C_Str(),
                             static_cast<const void*>(et), scene->mNumTextures);
            if (et) {
                cv::Mat img;
                if (et->mHeight == 0) {
                    cv::Mat buf(1, int(et->mWidth), CV_8UC1, const_cast<aiTexel*>(et->pcData));
                    img = cv::imdecode(buf, cv::IMREAD_COLOR);
                } else {
                    cv::Mat bgra(int(et->mHeight), int(et->mWidth), CV_8UC4, const_cast<aiTexel*>(et->pcData));
                    img = bgra.clone();  // aiTexel is b, g, r, a
                }
                if (!img.empty()) {
                    tex = to_float_tex(img);
                    cv::flip(tex, tex, 0);  // row 0 = v 0 (assimp's v grows upward)
                }
            }
        }
        mesh.tex.push_back(tex);
        // The texture's fill colour (its corner texel) is transparent: the cornea's UVs map there.
        mesh.tex_key.push_back(tex.empty() ? cv::Vec3f(-1, -1, -1) : tex.at<cv::Vec3f>(2, 2));
    }
    for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
        const aiMesh* am = scene->mMeshes[mi];
        const int base = int(mesh.pos.size());
        aiColor4D diffuse(0.8f, 0.8f, 0.8f, 1.0f);
        scene->mMaterials[am->mMaterialIndex]->Get(AI_MATKEY_COLOR_DIFFUSE, diffuse);
        for (unsigned v = 0; v < am->mNumVertices; ++v) {
            const aiVector3D& p = am->mVertices[v];
            mesh.pos.emplace_back(p.x, p.y, p.z);
            if (am->HasVertexColors(0)) {
                const aiColor4D& c = am->mColors[0][v];
                mesh.col.emplace_back(c.b, c.g, c.r);
            } else {
                mesh.col.emplace_back(diffuse.b, diffuse.g, diffuse.r);
            }
            if (am->HasTextureCoords(0)) mesh.uv.emplace_back(am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y);
            else mesh.uv.emplace_back(0.f, 0.f);
        }
        for (unsigned f = 0; f < am->mNumFaces; ++f) {
            const aiFace& face = am->mFaces[f];
            if (face.mNumIndices != 3) continue;
            mesh.tri.emplace_back(base + int(face.mIndices[0]), base + int(face.mIndices[1]), base + int(face.mIndices[2]));
            mesh.tri_mat.push_back(int(am->mMaterialIndex));
        }
    }
    return mesh;
}

Head load_makehuman() {
    require(kMakeHuman, "assimp-testmodels");
    Head head;
    head.identity = "makehuman";
    head.mesh = read_assimp(kMakeHuman);
    Mesh& m = head.mesh;
    // The model stands upright (+Y up) and faces +Z, symmetric about x = 0 (checked: the
    // bounding box is x in +-0.5258). Top of the head: the highest vertex. Nose tip: the most
    // forward vertex near the midline within 0.3 of the top. Chin (menton): the lowest midline
    // vertex of the face's front (z within 0.06 of the nose tip) below the nose.
    float y_top = -1e9f;
    for (const auto& p : m.pos) y_top = std::max(y_top, p[1]);
    int nose = -1;
    for (size_t i = 0; i < m.pos.size(); ++i) {
        const auto& p = m.pos[i];
        if (p[1] > y_top - 0.3f && std::fabs(p[0]) < 0.02f && (nose < 0 || p[2] > m.pos[nose][2])) nose = int(i);
    }
    const cv::Vec3f tip = m.pos[nose];
    float y_chin = tip[1];
    for (const auto& p : m.pos)
        if (std::fabs(p[0]) < 0.01f && p[1] < tip[1] && p[1] > tip[1] - 0.15f && p[2] > tip[2] - 0.06f)
            y_chin = std::min(y_chin, p[1]);
    head.height = y_top - y_chin;
    // Eyes: the textured material (MakeHuman's "Eye_brown", eyeball + cornea) is drawn with
    // per-vertex colours instead (its texture layout did not map to a visible iris here): per
    // eye (x < 0, x > 0) the most forward vertex is the pupil's centre; within 2.4 mm of it in
    // x-y black, within 6 mm brown iris, else white sclera.
    std::vector<char> is_eye(m.pos.size(), 0);
    for (size_t t = 0; t < m.tri.size(); ++t)
        if (!m.tex[size_t(m.tri_mat[t])].empty())
            for (int k = 0; k < 3; ++k) is_eye[size_t(m.tri[t][k])] = 1;
    for (int side = -1; side <= 1; side += 2) {
        int front = -1;
        for (size_t i = 0; i < m.pos.size(); ++i)
            if (is_eye[i] && m.pos[i][0] * float(side) > 0 && (front < 0 || m.pos[i][2] > m.pos[front][2])) front = int(i);
        if (front < 0) continue;
        for (size_t i = 0; i < m.pos.size(); ++i) {
            if (!is_eye[i] || m.pos[i][0] * float(side) <= 0) continue;
            const double r = std::hypot(m.pos[i][0] - m.pos[front][0], m.pos[i][1] - m.pos[front][1]);
            m.col[i] = r < 0.0024 ? cv::Vec3f(0.03f, 0.03f, 0.04f)
                     : r < 0.006 ? cv::Vec3f(0.10f, 0.20f, 0.33f) : cv::Vec3f(0.82f, 0.85f, 0.88f);
        }
        // Eyebrows (the model has none; painted on the skin): an arc 12-20 mm above the pupil,
        // from 14 mm inside to 24 mm outside it, on the front of the face.
        const cv::Vec3f e = m.pos[front];
        for (size_t i = 0; i < m.pos.size(); ++i) {
            const cv::Vec3f& p = m.pos[i];
            if (is_eye[i] || p[0] * float(side) <= 0 || p[2] < e[2] - 0.03f) continue;
            const double dx = (p[0] - e[0]) * side;  // > 0 toward the outside
            if (dx < -0.014 || dx > 0.024) continue;
            const double yc = e[1] + 0.017 - 25.0 * (dx - 0.002) * (dx - 0.002);
            const double half = 0.0035 - 0.06 * std::max(0.0, dx - 0.01);
            if (std::fabs(p[1] - yc) < half) m.col[i] = cv::Vec3f(0.10f, 0.13f, 0.18f);
        }
    }
    for (auto& t : m.tex) t = cv::Mat();
    // Crop: keep the neck down to 0.45 head heights below the chin (no shoulders).
    const float y_cut = y_chin - 0.45f * float(head.height);
    crop(m, [&](const cv::Vec3f& p) { return p[1] > y_cut; });
    // Pivot: the centre of the bounding box of the head above the chin (x = 0 by symmetry).
    float zmin = 1e9f, zmax = -1e9f;
    for (const auto& p : m.pos)
        if (p[1] > y_chin) { zmin = std::min(zmin, p[2]); zmax = std::max(zmax, p[2]); }
    const cv::Vec3d pivot(0.0, 0.5 * (y_top + y_chin), 0.5 * (zmin + zmax));
    transform(m, cv::Matx33d::eye(), pivot);
    m.compute_normals();
    std::ostringstream os;
    os << "makehuman: model axes (+Y up, +Z forward; symmetric about x=0); nose tip ("
       << tip[0] << "," << tip[1] << "," << tip[2] << "), top y " << y_top << ", chin y " << y_chin
       << "; pivot = centre of the head's bounding box above the chin (" << pivot[0] << ","
       << pivot[1] << "," << pivot[2] << "); neck kept to " << y_cut << ", body removed";
    head.calibration = os.str();
    return head;
}

// ------------------------------------------------------------------------------ CyberHeads
/// The ASCII Open Inventor of a CyberHead (through ivcat, which reads the binary files).
std::string ivcat(const std::string& path) {
    require(path, "inventor-data");
    const char* ivcat_bin = "/usr/bin/ivcat";
    if (!fs::exists(ivcat_bin)) fail(std::string("missing ") + ivcat_bin + " (apt-get install inventor-clients)");
    const std::string cmd = std::string(ivcat_bin) + " '" + path + "' 2>/dev/null";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
    if (!pipe) fail("cannot run " + cmd);
    std::string text;
    char buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, pipe.get())) > 0) text.append(buf, n);
    if (text.rfind("#Inventor", 0) != 0) fail("ivcat could not convert " + path);
    return text;
}

/// Tokens of an Inventor ASCII file: words, with [ ] { } , as separators ('{' and '[' kept).
class Tokens {
public:
    explicit Tokens(const std::string& s) : s_(s) {}
    bool next(std::string& tok) {
        while (i_ < s_.size()) {
            const char c = s_[i_];
            if (c == '#') { while (i_ < s_.size() && s_[i_] != '\n') ++i_; continue; }
            if (std::isspace(static_cast<unsigned char>(c)) || c == ',') { ++i_; continue; }
            break;
        }
        if (i_ >= s_.size()) return false;
        const char c = s_[i_];
        if (c == '[' || c == ']' || c == '{' || c == '}') { tok.assign(1, c); ++i_; return true; }
        const size_t b = i_;
        while (i_ < s_.size() && !std::isspace(static_cast<unsigned char>(s_[i_])) && s_[i_] != ',' &&
               s_[i_] != '[' && s_[i_] != ']' && s_[i_] != '{' && s_[i_] != '}')
            ++i_;
        tok = s_.substr(b, i_ - b);
        return true;
    }
private:
    const std::string& s_;
    size_t i_ = 0;
};

/// Reads a multi-value field: either "[ v v v , ... ]" or one value of `arity` numbers.
std::vector<double> read_values(Tokens& t, int arity) {
    std::vector<double> v;
    std::string tok;
    if (!t.next(tok)) return v;
    if (tok == "[") {
        while (t.next(tok) && tok != "]") v.push_back(std::stod(tok));
    } else {
        v.push_back(std::stod(tok));
        for (int k = 1; k < arity && t.next(tok); ++k) v.push_back(std::stod(tok));
    }
    return v;
}

struct InventorHead {
    std::vector<double> coords, colours, texcoords;
    std::vector<std::uint32_t> image;
    int img_w = 0, img_h = 0, img_nc = 0;
    int rows = 0, cols = 0;  // QuadMesh verticesPerColumn, verticesPerRow
};

/// What the CyberHeads contain (checked with ivcat): ShapeHints; a Switch (whichChild -1) with a
/// Material (diffuseColor per vertex, MaterialBinding PER_VERTEX_INDEXED) and a Texture2
/// (128x128x3 image) + TextureCoordinate2; a Coordinate3; a QuadMesh 40 x 40. We use both the
/// colours and the texture even though the Switch hides them in Inventor's own viewer.
InventorHead parse_inventor(const std::string& text) {
    InventorHead h;
    Tokens t(text);
    std::string tok, node;
    std::vector<std::string> stack;
    std::string prev;
    while (t.next(tok)) {
        if (tok == "{") { stack.push_back(prev); continue; }
        if (tok == "}") { if (!stack.empty()) stack.pop_back(); continue; }
        node = stack.empty() ? std::string() : stack.back();
        if (tok == "diffuseColor" && node == "Material") h.colours = read_values(t, 3);
        else if (tok == "point" && node == "Coordinate3") h.coords = read_values(t, 3);
        else if (tok == "point" && node == "TextureCoordinate2") h.texcoords = read_values(t, 2);
        else if (tok == "image" && node == "Texture2") {
            std::string a, b, c;
            t.next(a); t.next(b); t.next(c);
            h.img_w = std::stoi(a); h.img_h = std::stoi(b); h.img_nc = std::stoi(c);
            h.image.reserve(size_t(h.img_w) * size_t(h.img_h));
            for (int i = 0; i < h.img_w * h.img_h && t.next(a); ++i)
                h.image.push_back(std::uint32_t(std::stoul(a, nullptr, 0)));
        } else if (tok == "verticesPerColumn" && node == "QuadMesh") { t.next(tok); h.rows = std::stoi(tok); }
        else if (tok == "verticesPerRow" && node == "QuadMesh") { t.next(tok); h.cols = std::stoi(tok); }
        prev = tok;
    }
    return h;
}

Head load_cyber(const std::string& name, const std::string& file) {
    const std::string path = std::string(kCyberDir) + "/" + file + ".iv";
    const InventorHead ih = parse_inventor(ivcat(path));
    const size_t nv = ih.coords.size() / 3;
    if (nv == 0 || ih.rows * ih.cols != int(nv)) fail("unexpected content in " + path + " (QuadMesh / Coordinate3 mismatch)");
    Head head;
    head.identity = name;
    Mesh& m = head.mesh;
    for (size_t i = 0; i < nv; ++i) {
        m.pos.emplace_back(float(ih.coords[3 * i]), float(ih.coords[3 * i + 1]), float(ih.coords[3 * i + 2]));
        if (ih.colours.size() >= 3 * nv) m.col.emplace_back(float(ih.colours[3 * i + 2]), float(ih.colours[3 * i + 1]), float(ih.colours[3 * i]));
        else m.col.emplace_back(0.7f, 0.75f, 0.85f);
        if (ih.texcoords.size() >= 2 * nv) m.uv.emplace_back(float(ih.texcoords[2 * i]), float(ih.texcoords[2 * i + 1]));
    }
    cv::Mat tex;
    if (ih.img_w > 0 && int(ih.image.size()) == ih.img_w * ih.img_h && !m.uv.empty()) {
        tex.create(ih.img_h, ih.img_w, CV_32FC3);  // Inventor images start at the bottom row: row 0 = t 0
        for (int y = 0; y < ih.img_h; ++y)
            for (int x = 0; x < ih.img_w; ++x) {
                const std::uint32_t p = ih.image[size_t(y) * ih.img_w + x];
                tex.at<cv::Vec3f>(y, x) = cv::Vec3f(float(p & 0xff), float((p >> 8) & 0xff), float((p >> 16) & 0xff)) / 255.f;
            }
    }
    m.tex.push_back(tex);
    if (tex.empty()) m.uv.clear();
    if (m.uv.empty()) m.uv.assign(nv, cv::Vec2f(0, 0));
    for (int r = 0; r + 1 < ih.rows; ++r)
        for (int c = 0; c + 1 < ih.cols; ++c) {
            const int a = r * ih.cols + c, b = a + 1, d = a + ih.cols, e = d + 1;
            m.tri.emplace_back(a, b, e); m.tri_mat.push_back(0);
            m.tri.emplace_back(a, e, d); m.tri_mat.push_back(0);
        }
    // Calibration: the scans are upright (+Y up: each QuadMesh row is one height, rows at
    // constant y, the top row first); each row is an arc about the scanner's vertical axis
    // (x = 0, z = 0; the arcs' ends are at z ~ 0, x ~ +-0.1). Forward: the horizontal direction
    // from that axis to the nose tip, the most forward (+Z) vertex of the rows between 25% and
    // 75% of the height.
    float ymin = 1e9f, ymax = -1e9f;
    for (const auto& p : m.pos) { ymin = std::min(ymin, p[1]); ymax = std::max(ymax, p[1]); }
    int nose = -1;
    for (size_t i = 0; i < nv; ++i) {
        const auto& p = m.pos[i];
        if (p[1] < ymin + 0.25f * (ymax - ymin) || p[1] > ymin + 0.75f * (ymax - ymin)) continue;
        if (nose < 0 || p[2] > m.pos[nose][2]) nose = int(i);
    }
    const cv::Vec3f tip = m.pos[nose];
    const double a = std::atan2(tip[0], tip[2]);  // heading of the nose from +Z
    const cv::Vec3d c0(0, 0, 0);
    const double ca = std::cos(-a), sa = std::sin(-a);  // rotate about Y by -a: nose to +Z
    const cv::Matx33d ry(ca, 0, sa, 0, 1, 0, -sa, 0, ca);
    // Height: the scans stop at the forehead / the neck; use the vertical extent above the
    // lowest row that is still face (the grid's full extent, a scan of face and neck).
    head.height = double(ymax - ymin);
    const cv::Vec3d pivot(c0[0], 0.5 * (ymin + ymax), c0[2]);
    transform(m, ry, pivot);
    m.compute_normals();
    std::ostringstream os;
    os << name << " (" << file << ".iv): scan axes (+Y up, +Z forward); forward = horizontal direction from the "
       << "scanner axis (x=z=0) to the nose tip (" << tip[0] << "," << tip[1] << "," << tip[2] << "), heading "
       << a * 180 / M_PI << " deg from +Z, rotated away; pivot = the scanner axis at mid height";
    head.calibration = os.str();
    return head;
}

// ------------------------------------------------------------------------------ the hand
/// MakeHuman's left hand with its forearm, in the hand frame (synth.hpp). Found from the
/// model's geometry: the arm is the part with x > 0.29 (the torso ends at x ~0.26, checked);
/// the elbow E is the centroid of its vertices within 0.02 of that cut; the middle fingertip T
/// is the arm's vertex farthest from E; the wrist centre W is the centroid of the arm's
/// vertices between 0.17 and 0.19 from T (the hand is 0.18 of the 1.66-unit body, as real
/// hands are ~0.108 of the stature); fingers = T - W; the palm normal is the hand's (within
/// 0.17 of T) direction of least spread, made orthogonal to the fingers and signed toward the
/// palm by the thumb: the thumb is the hand's vertex farthest from the fingers' axis among
/// those nearer W than T; for a left hand, palm = fingers x thumb side. The forearm is kept to
/// 0.8 of the way to the elbow and stretched 4x along its axis (see below).
Head load_hand_mesh() {
    require(kMakeHuman, "assimp-testmodels");
    Mesh m = read_assimp(kMakeHuman);
    for (auto& t : m.tex) t = cv::Mat();
    // drop the eyes (material 1) and everything but the arm
    crop(m, [](const cv::Vec3f& p) { return p[0] > 0.29f; });
    cv::Vec3d e(0, 0, 0);
    int ne = 0;
    for (const auto& p : m.pos)
        if (p[0] < 0.31f) { e += cv::Vec3d(p[0], p[1], p[2]); ++ne; }
    if (ne == 0) fail(std::string("unexpected geometry in ") + kMakeHuman + " (no arm at x > 0.29)");
    e *= 1.0 / ne;
    cv::Vec3d tip = e;
    for (const auto& p : m.pos)
        if (cv::norm(cv::Vec3d(p[0], p[1], p[2]) - e) > cv::norm(tip - e)) tip = cv::Vec3d(p[0], p[1], p[2]);
    cv::Vec3d w(0, 0, 0);
    int nw = 0;
    std::vector<cv::Vec3d> hand_pts;
    for (const auto& p : m.pos) {
        const cv::Vec3d q(p[0], p[1], p[2]);
        const double d = cv::norm(q - tip);
        if (d > 0.17 && d < 0.19) { w += q; ++nw; }
        if (d < 0.17) hand_pts.push_back(q);
    }
    if (nw == 0 || hand_pts.size() < 50) fail(std::string("unexpected geometry in ") + kMakeHuman + " (no hand found)");
    w *= 1.0 / nw;
    const cv::Vec3d fingers = cv::normalize(tip - w);
    cv::Mat data(int(hand_pts.size()), 3, CV_64F);
    for (size_t i = 0; i < hand_pts.size(); ++i)
        for (int k = 0; k < 3; ++k) data.at<double>(int(i), k) = hand_pts[i][k];
    cv::PCA pca(data, cv::Mat(), cv::PCA::DATA_AS_ROW);
    cv::Vec3d normal(pca.eigenvectors.at<double>(2, 0), pca.eigenvectors.at<double>(2, 1), pca.eigenvectors.at<double>(2, 2));
    normal = cv::normalize(normal - fingers * normal.dot(fingers));
    cv::Vec3d across = fingers.cross(normal);  // in the palm plane
    double thumb = 0;
    for (const auto& q : hand_pts) {
        const cv::Vec3d r = q - w;
        if (r.dot(fingers) > 0.5 * cv::norm(tip - w)) continue;
        const double s = r.dot(across);
        if (std::fabs(s) > std::fabs(thumb)) thumb = s;
    }
    // The forearm: from the wrist to 0.8 of the way to the elbow (the elbow's bend dropped),
    // then stretched 4x along its axis so that it reaches out of the picture when the hand
    // enters from an edge (no cut end in view).
    const cv::Vec3d forearm = cv::normalize(w - e);
    const double forearm_len = cv::norm(w - e);
    crop(m, [&](const cv::Vec3f& p) { return (cv::Vec3d(p[0], p[1], p[2]) - w).dot(forearm) > -0.8 * forearm_len; });
    for (auto& p : m.pos) {
        const double sa = (cv::Vec3d(p[0], p[1], p[2]) - w).dot(forearm);
        if (sa < 0) p += cv::Vec3f(forearm * (3.0 * sa));
    }
    const cv::Vec3d thumb_side = thumb >= 0 ? across : -across;
    const cv::Vec3d palm = cv::normalize(fingers.cross(thumb_side));
    const cv::Vec3d x_axis = fingers.cross(palm);  // hand frame: +Y fingers, +Z palm, +X = Y x Z
    const double length = cv::norm(tip - w);
    const cv::Vec3d centre = w + fingers * (0.35 * length);  // the palm's centre
    const cv::Matx33d to_hand(x_axis[0], x_axis[1], x_axis[2], fingers[0], fingers[1], fingers[2], palm[0], palm[1], palm[2]);
    transform(m, to_hand, centre);
    m.compute_normals();
    Head hand;
    hand.identity = "hand";
    hand.mesh = std::move(m);
    hand.height = length;
    std::ostringstream os;
    os << "hand: MakeHuman's left arm (x > 0.29), elbow (" << e[0] << "," << e[1] << "," << e[2] << "), middle fingertip ("
       << tip[0] << "," << tip[1] << "," << tip[2] << "), wrist (" << w[0] << "," << w[1] << "," << w[2]
       << "), hand length " << length << ", thumb " << thumb << " across; forearm to 0.8 of the elbow, stretched 4x; origin at the palm centre (0.35 of the length from the wrist)";
    hand.calibration = os.str();
    return hand;
}

}  // namespace

void Mesh::compute_normals() {
    nrm.assign(pos.size(), cv::Vec3f(0, 0, 0));
    for (const auto& t : tri) {
        const cv::Vec3f e1 = pos[t[1]] - pos[t[0]], e2 = pos[t[2]] - pos[t[0]];
        const cv::Vec3f n = e1.cross(e2);
        for (int k = 0; k < 3; ++k) nrm[t[k]] += n;
    }
    cv::Vec3d c(0, 0, 0);
    for (const auto& p : pos) c += cv::Vec3d(p[0], p[1], p[2]);
    c *= 1.0 / std::max<size_t>(1, pos.size());
    double out = 0;
    for (size_t i = 0; i < pos.size(); ++i) {
        const float l = float(cv::norm(nrm[i]));
        if (l > 0) nrm[i] /= l;
        out += nrm[i].dot(cv::Vec3f(float(pos[i][0] - c[0]), float(pos[i][1] - c[1]), float(pos[i][2] - c[2])));
    }
    if (out < 0)
        for (auto& n : nrm) n = -n;
}

Head load_hand() { return load_hand_mesh(); }

std::vector<std::string> head_names() { return {"makehuman", "cyber1", "cyber2", "cyber3"}; }

Head load_head(const std::string& name) {
    if (name == "makehuman") return load_makehuman();
    if (name == "cyber1" || name == "josie") return load_cyber("cyber1", "josie");
    if (name == "cyber2" || name == "paul") return load_cyber("cyber2", "paul");
    if (name == "cyber3" || name == "rikk") return load_cyber("cyber3", "rikk");
    throw std::invalid_argument("unknown head '" + name + "' (makehuman, cyber1, cyber2, cyber3)");
}

}  // namespace slface_synth
