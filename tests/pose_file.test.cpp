// The .pose file (annotate --pose-file), read back by a reader written here from pose-format's
// specification (docs/specs/v0.2.md of sign-language-processing/pose, and the layout its
// pose_header.py and numpy/pose_body.py read and write), not from libslface's writer.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "slface/io/pose_file.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
using slface_test::Run;
using slface_test::slurp;
using slface_test::cells;
using slface_test::lines_of;

// ---- the specification's reader: every number little-endian ("<" in pose-format's structs).
struct PoseComponent {
    std::string name, format;
    std::vector<std::string> points;
    std::vector<std::pair<unsigned, unsigned>> limbs;
    std::vector<std::array<unsigned, 3>> colors;
};

struct PoseFile {
    float version = 0;
    unsigned width = 0, height = 0, depth = 0;
    std::vector<PoseComponent> components;
    float fps = 0;
    std::uint32_t frames = 0;
    unsigned people = 0;
    std::vector<float> data;        // frames x people x points x dims
    std::vector<float> confidence;  // frames x people x points
    std::size_t points() const {
        std::size_t n = 0;
        for (const auto& c : components) n += c.points.size();
        return n;
    }
    std::size_t dims() const { return components.empty() ? 0 : components[0].format.size() - 1; }
};

class Reader {
public:
    explicit Reader(const std::string& bytes) : b_(bytes) {}
    unsigned u16() { return unsigned(take(2)); }
    std::uint32_t u32() { return std::uint32_t(take(4)); }
    float f32() {
        const std::uint32_t bits = std::uint32_t(take(4));
        float f;
        std::memcpy(&f, &bits, sizeof f);
        return f;
    }
    std::string str() {  // [unsigned short length][bytes]
        const unsigned n = u16();
        need(n);
        std::string s = b_.substr(at_, n);
        at_ += n;
        return s;
    }
    std::size_t left() const { return b_.size() - at_; }

private:
    void need(std::size_t n) const {
        if (b_.size() - at_ < n) throw std::runtime_error("truncated .pose file");
    }
    std::uint64_t take(int n) {
        need(std::size_t(n));
        std::uint64_t v = 0;
        for (int i = 0; i < n; ++i) v |= std::uint64_t(static_cast<unsigned char>(b_[at_ + std::size_t(i)])) << (8 * i);
        at_ += std::size_t(n);
        return v;
    }
    const std::string& b_;
    std::size_t at_ = 0;
};

PoseFile read_pose(const std::string& bytes) {
    Reader r(bytes);
    PoseFile p;
    p.version = r.f32();
    p.width = r.u16();
    p.height = r.u16();
    p.depth = r.u16();
    const unsigned components = r.u16();
    for (unsigned k = 0; k < components; ++k) {
        PoseComponent c;
        c.name = r.str();
        c.format = r.str();
        const unsigned points = r.u16(), limbs = r.u16(), colors = r.u16();
        for (unsigned i = 0; i < points; ++i) c.points.push_back(r.str());
        for (unsigned i = 0; i < limbs; ++i) {
            const unsigned from = r.u16();
            c.limbs.emplace_back(from, r.u16());
        }
        for (unsigned i = 0; i < colors; ++i) {
            const unsigned red = r.u16(), green = r.u16();
            c.colors.push_back({red, green, r.u16()});
        }
        p.components.push_back(c);
    }
    p.fps = r.f32();
    p.frames = r.u32();
    p.people = r.u16();
    const std::size_t n = std::size_t(p.frames) * p.people * p.points();
    for (std::size_t i = 0; i < n * p.dims(); ++i) p.data.push_back(r.f32());
    for (std::size_t i = 0; i < n; ++i) p.confidence.push_back(r.f32());
    if (r.left() != 0) throw std::runtime_error("bytes after the body");
    return p;
}

void check_component(const PoseComponent& c, std::size_t points) {
    CHECK(c.format == "XYC");
    CHECK(c.points.size() == points);
    CHECK(c.colors.size() == c.limbs.size());
    for (const auto& [from, to] : c.limbs) {
        CHECK(from < points);
        CHECK(to < points);
    }
}
}  // namespace

TEST_CASE("a Track's .pose file by the specification: header, 68 or 22 points, confidence 0 without a face") {
    slface::Track track;
    track.video.width = 640;
    track.video.height = 480;
    track.video.fps = 25.0;
    for (int i = 0; i < 3; ++i) {
        slface::TrackFrame f;
        f.index = i;
        f.time_ms = 40.0 * i;
        if (i != 1) {
            std::array<slface::Point2, slface::shape_point_count> shape{};
            for (int k = 0; k < slface::shape_point_count; ++k) shape[std::size_t(k)] = {float(k) + 0.5f, float(i * 100 + k)};
            f.shape = shape;
            std::array<slface::Point2, slface::ext_point_count> ext{};
            for (int k = 0; k < slface::ext_point_count; ++k) ext[std::size_t(k)] = {float(1000 + k), float(2000 + k)};
            f.extended = ext;
        }
        track.frames.push_back(f);
    }
    for (const auto points : {slface::PosePoints::shape68, slface::PosePoints::extended22}) {
        std::ostringstream out;
        slface::write_pose_file(track, out, points);
        const PoseFile p = read_pose(out.str());
        const std::size_t n = points == slface::PosePoints::shape68 ? 68 : 22;
        CHECK(std::round(p.version * 1000) == 200);  // pose-format reads round(version, 3) == 0.2
        CHECK(p.width == 640);
        CHECK(p.height == 480);
        CHECK(p.depth == 0);
        REQUIRE(p.components.size() == 1);
        check_component(p.components[0], n);
        CHECK(p.fps == 25.0f);
        CHECK(p.frames == 3);
        CHECK(p.people == 1);
        for (std::size_t f = 0; f < 3; ++f)
            for (std::size_t k = 0; k < n; ++k) {
                const float x = p.data[(f * n + k) * 2], y = p.data[(f * n + k) * 2 + 1], c = p.confidence[f * n + k];
                if (f == 1) {
                    CHECK(c == 0.0f);
                    CHECK(x == 0.0f);
                    CHECK(y == 0.0f);
                } else if (n == 68) {
                    CHECK(c == 1.0f);
                    CHECK(x == float(k) + 0.5f);
                    CHECK(y == float(f * 100 + k));
                } else {
                    CHECK(x == float(1000 + k));
                    CHECK(y == float(2000 + k));
                }
            }
    }
    std::ostringstream out;
    slface::write_pose_file(track, out);
    const PoseFile p = read_pose(out.str());
    CHECK(p.components[0].name == "FACE_68");
    CHECK(p.components[0].points[0] == "FB_0");
    CHECK(p.components[0].points[17] == "FEB_17");
    CHECK(p.components[0].points[67] == "FLI_67");
    track.video.width = 70000;
    CHECK_THROWS_AS(slface::write_pose_file(track, out), slface::Error);
}

TEST_CASE("slface annotate --pose-file: franck.mp4's .pose has 4800 frames and the --csv points") {
    const auto dir = slface_test::scratch_dir("pose_file_cli");
    const std::string video = slface_test::media("franck.mp4");
    const fs::path pose = dir / "franck.pose", csv = dir / "franck.csv";
    const Run r = slface_test::run_program("slface", "annotate '" + video + "' -o '" + (dir / "franck.eaf").string() +
                                                         "' --csv '" + csv.string() + "' --format openface --pose-file '" +
                                                         pose.string() + "'",
                                           dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const PoseFile p = read_pose(slurp(pose));
    CHECK(p.frames == 4800);
    REQUIRE(p.components.size() == 1);
    check_component(p.components[0], 68);
    CHECK(p.people == 1);
    CHECK(p.width > 0);
    CHECK(p.fps > 0.0f);
    const auto lines = lines_of(slurp(csv));
    REQUIRE(lines.size() == 4801);
    // x_0..x_67 and y_0..y_67 start at column 11 (OpenFace's -pose -2Dfp layout), 1 decimal.
    std::size_t compared = 0;
    for (std::size_t f = 0; f < 4800; ++f) {
        const auto row = cells(lines[f + 1]);
        const bool success = row[4] == "1";
        for (std::size_t k = 0; k < 68; ++k) {
            const float c = p.confidence[f * 68 + k];
            REQUIRE(c == (success ? 1.0f : 0.0f));
            if (!success) continue;
            REQUIRE(std::abs(p.data[(f * 68 + k) * 2] - std::stod(row[11 + k])) <= 0.05 + 1e-4);
            REQUIRE(std::abs(p.data[(f * 68 + k) * 2 + 1] - std::stod(row[11 + 68 + k])) <= 0.05 + 1e-4);
            ++compared;
        }
    }
    CHECK(compared == 4800u * 68u);

    // --pose-points 22, and "-" for standard output (the same bytes as a file).
    const std::string clip = "annotate '" + video + "' -o '" + (dir / "clip.eaf").string() + "' --max-frames 40 --pose-points 22";
    const Run piped = slface_test::run_program("slface", clip + " --pose-file -", dir);
    REQUIRE(piped.status == 0);
    const PoseFile small = read_pose(piped.out);
    CHECK(small.frames == 40);
    check_component(small.components[0], 22);
    CHECK(small.components[0].name == "SLFACE_22");
    CHECK(small.components[0].points[21] == "mouth_lower_lip");
    const Run filed = slface_test::run_program("slface", clip + " --force --pose-file '" + (dir / "clip.pose").string() + "'", dir);
    REQUIRE(filed.status == 0);
    CHECK(slurp(dir / "clip.pose") == piped.out);
    // An existing .pose is refused without --force, like every output.
    const Run again = slface_test::run_program("slface", clip + " --pose-file '" + (dir / "clip.pose").string() + "'", dir);
    CHECK(again.status != 0);
    CHECK(again.err.find("exists") != std::string::npos);
    const Run usage = slface_test::run_program("slface", "annotate '" + video + "' -o x.eaf --pose-points 22", dir);
    CHECK(usage.status == 2);
}
