#include "slface/io/pose_file.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"

namespace slface {
inline namespace v1 {
namespace {

// Little-endian bytes, whatever the host's order (pose-format packs with struct "<").
class Bytes {
public:
    void u16(unsigned v) {
        if (v > 0xffff) throw Error(ErrorCode::invalid_argument, "pose file: " + std::to_string(v) + " does not fit a uint16");
        put(v, 2);
    }
    void u32(std::uint64_t v) {
        if (v > 0xffffffffu) throw Error(ErrorCode::invalid_argument, "pose file: too many frames");
        put(v, 4);
    }
    void f32(float f) {
        std::uint32_t bits = 0;
        std::memcpy(&bits, &f, sizeof bits);
        put(bits, 4);
    }
    void str(const std::string& s) {
        u16(unsigned(s.size()));
        data += s;
    }
    std::string data;

private:
    void put(std::uint64_t v, int n) {
        for (int i = 0; i < n; ++i) data += char((v >> (8 * i)) & 0xff);
    }
};

struct Component {
    std::string name;
    std::vector<std::string> points;
    std::vector<std::pair<int, int>> limbs;
};

// pose-format's OpenPose face names for dlib's 68 points, and its limbs among them (without
// the two pupils OpenPose adds).
Component face68() {
    Component c{"FACE_68", {}, {}};
    auto name = [](int i) {
        const char* group = i < 17 ? "FB_" : i < 27 ? "FEB_" : i < 36 ? "FN_" : i < 48 ? "FE_" : i < 60 ? "FLO_" : "FLI_";
        return group + std::to_string(i);
    };
    for (int i = 0; i < shape_point_count; ++i) c.points.push_back(name(i));
    for (int i = 8; i >= 1; --i) c.limbs.emplace_back(i, i - 1);  // jaw, from the chin out
    for (int i = 8; i <= 15; ++i) c.limbs.emplace_back(i, i + 1);
    for (int i = 48; i < 59; ++i) c.limbs.emplace_back(i, i + 1);  // outer lips
    c.limbs.emplace_back(59, 48);
    for (int i = 60; i < 67; ++i) c.limbs.emplace_back(i, i + 1);  // inner lips
    c.limbs.emplace_back(67, 60);
    for (int i = 27; i < 31; ++i) c.limbs.emplace_back(i, i + 1);  // nose bridge
    for (int i = 31; i < 35; ++i) c.limbs.emplace_back(i, i + 1);  // nose base
    c.limbs.emplace_back(30, 33);
    for (int i = 17; i < 21; ++i) c.limbs.emplace_back(i, i + 1);  // brows
    for (int i = 22; i < 26; ++i) c.limbs.emplace_back(i, i + 1);
    for (int i = 36; i < 41; ++i) c.limbs.emplace_back(i, i + 1);  // eyes
    c.limbs.emplace_back(41, 36);
    for (int i = 42; i < 47; ++i) c.limbs.emplace_back(i, i + 1);
    c.limbs.emplace_back(47, 42);
    return c;
}

Component extended22() {
    Component c{"SLFACE_22", {}, {}};
    for (const char* side : {"left", "right"})
        for (int i = 1; i <= 5; ++i) c.points.push_back(std::string(side) + "_brow_" + std::to_string(i));
    for (const char* side : {"left", "right"})
        for (const char* part : {"left_corner", "right_corner", "upper_lid", "lower_lid"})
            c.points.push_back(std::string(side) + "_eye_" + part);
    for (const char* part : {"left_corner", "right_corner", "upper_lip", "lower_lip"})
        c.points.push_back(std::string("mouth_") + part);
    for (int b : {ext_left_brow, ext_right_brow})
        for (int i = 0; i < 4; ++i) c.limbs.emplace_back(b + i, b + i + 1);
    // Eyes and mouth: left corner, upper, right corner, lower, back to the left corner.
    for (int e : {ext_left_eye, ext_right_eye, ext_mouth})
        for (const auto& [from, to] : {std::pair{0, 2}, std::pair{2, 1}, std::pair{1, 3}, std::pair{3, 0}})
            c.limbs.emplace_back(e + from, e + to);
    return c;
}

void put_header(Bytes& b, const Track& track, const Component& c) {
    b.f32(0.2f);
    for (int side : {track.video.width, track.video.height}) {
        if (side < 0 || side > 0xffff)
            throw Error(ErrorCode::invalid_argument, "pose file: the video's size " + std::to_string(track.video.width) +
                                                         "x" + std::to_string(track.video.height) +
                                                         " does not fit the format's 16 bits");
        b.u16(unsigned(side));
    }
    b.u16(0);  // depth: 2D points
    b.u16(1);  // one component
    b.str(c.name);
    b.str("XYC");
    b.u16(unsigned(c.points.size()));
    b.u16(unsigned(c.limbs.size()));
    b.u16(unsigned(c.limbs.size()));  // one colour per limb
    for (const auto& p : c.points) b.str(p);
    for (const auto& [from, to] : c.limbs) {
        b.u16(unsigned(from));
        b.u16(unsigned(to));
    }
    for (std::size_t i = 0; i < c.limbs.size(); ++i)
        for (unsigned v : {255u, 255u, 255u}) b.u16(v);
}

double frames_per_second(const Track& track) {
    if (track.video.fps > 0.0 && std::isfinite(track.video.fps)) return track.video.fps;
    if (track.frames.size() > 1 && track.duration_ms > 0.0) return 1000.0 * double(track.frames.size()) / track.duration_ms;
    return 0.0;
}

// The points of frame f, or nullptr when it has none.
const Point2* frame_points(const TrackFrame& f, PosePoints points) {
    if (points == PosePoints::shape68) return f.shape ? f.shape->data() : nullptr;
    return f.extended ? f.extended->data() : nullptr;
}

// The file's bytes in pieces of about 64 KiB, to `sink`: hours of frames are never one string.
void pose_bytes(const Track& track, PosePoints points, const std::function<void(const std::string&)>& sink) {
    const Component c = points == PosePoints::shape68 ? face68() : extended22();
    const std::size_t n = c.points.size();
    Bytes b;
    put_header(b, track, c);
    b.f32(float(frames_per_second(track)));
    b.u32(track.frames.size());
    b.u16(1);  // one person: the signer
    auto flush = [&](bool always) {
        if (always || b.data.size() >= (1u << 16)) {
            sink(b.data);
            b.data.clear();
        }
    };
    for (const TrackFrame& f : track.frames) {
        const Point2* p = frame_points(f, points);
        for (std::size_t i = 0; i < n; ++i) {
            b.f32(p ? p[i].x : 0.0f);
            b.f32(p ? p[i].y : 0.0f);
        }
        flush(false);
    }
    for (const TrackFrame& f : track.frames) {
        const float confidence = frame_points(f, points) ? 1.0f : 0.0f;
        for (std::size_t i = 0; i < n; ++i) b.f32(confidence);
        flush(false);
    }
    flush(true);
}

}  // namespace

const char* pose_points_name(PosePoints points) { return points == PosePoints::extended22 ? "22" : "68"; }

std::optional<PosePoints> parse_pose_points(const std::string& name) {
    if (name == "68") return PosePoints::shape68;
    if (name == "22") return PosePoints::extended22;
    return std::nullopt;
}

void write_pose_file(const Track& track, const std::string& path, PosePoints points, bool overwrite) {
    detail::AtomicFileWriter file(path, overwrite);
    pose_bytes(track, points, [&](const std::string& piece) { file.write(piece); });
    file.commit();
}

void write_pose_file(const Track& track, std::ostream& out, PosePoints points) {
    pose_bytes(track, points, [&](const std::string& piece) { out.write(piece.data(), std::streamsize(piece.size())); });
    out.flush();
    if (!out) throw Error(ErrorCode::io, "could not write the pose file to the stream");
}

}  // namespace v1
}  // namespace slface
