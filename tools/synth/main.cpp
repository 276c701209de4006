// slface-synth: synthetic ground truth for head pose (rendered 3D heads at known angles).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "hands_cmd.hpp"
#include "synth.hpp"

namespace fs = std::filesystem;
using namespace slface_synth;

namespace {

struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

const char* const kHelp =
    "slface-synth: rendered 3D heads at known angles (ground truth for head pose)\n"
    "\n"
    "  slface-synth grid --out DIR [--heads makehuman,cyber1,cyber2,cyber3] [--yaw -45:15:45]\n"
    "                    [--pitch -30:15:30] [--roll 0] [--per-cell N] [--seed S] [--size 640x480]\n"
    "                    [--plain F]\n"
    "      every head x yaw x pitch x roll x N variants (random light, background photo crop,\n"
    "      head 25-45% of the image height, position jitter +-4%, angle jitter +-2 deg).\n"
    "      --plain F: a fraction F (0..1, default 0) of the images on a plain background of a\n"
    "      random colour instead of a photo, as in a studio (the other images are unchanged).\n"
    "      Writes DIR/images/<identity>_<nnnnn>.png and DIR/truth.csv (file,identity,yaw,pitch,roll;\n"
    "      the true, jittered angles). Ranges: A:STEP:B, a comma list, or one value.\n"
    "  slface-synth track --out DIR --head makehuman --motion nod|shake|tilt|turn|farturn|mixed\n"
    "                    --frames N [--fps 25] [--seed S] [--size 640x480] [--max-yaw 80]\n"
    "      a video DIR/<head>_<motion>.mp4 (mp4v) of the head on a smooth known trajectory, and\n"
    "      DIR/truth.csv (frame,yaw,pitch,roll). nod: pitch 18 sin(0.5 Hz); shake: yaw 28\n"
    "      sin(0.6 Hz); tilt: roll 15 sin(0.4 Hz); turn: yaw 40 sin(0.12 Hz); farturn: yaw\n"
    "      MAX sin(0.1 Hz), MAX = --max-yaw (default 80; farturn only): 250 frames at 25 fps\n"
    "      reach +MAX and -MAX and come back; mixed: all three, incommensurate frequencies.\n"
    "  slface-synth render --out FILE.png [--head makehuman] [--yaw Y] [--pitch P] [--roll R]\n"
    "                    [--size 640x480] [--scale 0.4] [--seed S]   one picture (grey background\n"
    "                    unless --seed is given)\n"
    "  slface-synth hands --video IN --out DIR [--frames N] [--seed S] [--clean-copy 1]\n"
    "                    [--previews DIR]\n"
    "      MakeHuman's hand (assimp-testmodels) composited over a real video: DIR/<stem>_hands.mkv\n"
    "      (FFV1, lossless: a frame without the hand decodes exactly like the input's, checked at\n"
    "      the end; when it does not, or with --clean-copy 1, DIR/<stem>_clean.mkv holds the same\n"
    "      frames without hands from the same encoder) and DIR/truth.csv: frame,episode,kind,\n"
    "      cov_mouth,cov_left_eye,cov_right_eye,cov_left_brow,cov_right_brow,cov_face,hand_near\n"
    "      (episode -1 and kind none outside episodes; cov = the covered fraction of each region of\n"
    "      the clean frame's 68 points: outer lips 48..59, eyes 36..41 / 42..47, brows = a band\n"
    "      from 17..21 / 22..26 35% of the way to the eye's centre, face = hull of 0..26;\n"
    "      image-left first). Episodes (0.4-1.6 s, flash 2+3+2 frames) after a 2 s lead, 2.0-2.4 s\n"
    "      apart, kinds cycled: mouth, left_eye, right_eye, eyes, brow, lower_face, face, flash,\n"
    "      near (beside the face, never over it). Hand length 0.8-1.0 of the face height (1.3 x\n"
    "      chin to brows), tinted to the cheeks' colour. Frames without a face get no hand.\n"
    "      --previews DIR: a PNG of each episode's middle held frame with the regions outlined.\n"
    "  slface-synth info   the heads and the hand, and how each was calibrated\n"
    "\n"
    "Angles are degrees, against the line of sight, in the image the camera saw: yaw > 0 nose to\n"
    "the image's right, pitch > 0 face tilts up, roll > 0 counter-clockwise (the eye on the\n"
    "image's right higher); R = R_yaw R_pitch R_roll. Camera: pinhole, focal length = the larger\n"
    "image side, centred. Heads: makehuman (assimp-testmodels), cyber1..3 = josie, paul, rikk\n"
    "(inventor-data, read through ivcat of inventor-clients). Backgrounds: python3-skimage photos.\n"
    "Deterministic for a seed.\n";

using Args = std::map<std::string, std::string>;

Args parse(int argc, char** argv, int from, const std::vector<std::string>& known) {
    Args a;
    for (int i = from; i < argc; ++i) {
        const std::string k = argv[i];
        if (k == "--help" || k == "-h") { a["help"] = "1"; continue; }
        bool ok = false;
        for (const auto& n : known) ok = ok || n == k;
        if (!ok) throw UsageError("unknown argument '" + k + "'");
        if (i + 1 >= argc) throw UsageError("missing value for " + k);
        a[k.substr(2)] = argv[++i];
    }
    return a;
}

double to_double(const std::string& s, const std::string& what) {
    try {
        size_t n = 0;
        const double v = std::stod(s, &n);
        if (n != s.size() || !std::isfinite(v)) throw 0;
        return v;
    } catch (...) {
        throw UsageError("bad number '" + s + "' for " + what);
    }
}

long to_int(const std::string& s, const std::string& what, long lo, long hi) {
    try {
        size_t n = 0;
        const long v = std::stol(s, &n);
        if (n != s.size() || v < lo || v > hi) throw 0;
        return v;
    } catch (...) {
        throw UsageError("bad value '" + s + "' for " + what + " (an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ")");
    }
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, sep)) out.push_back(item);
    return out;
}

std::vector<double> parse_range(const std::string& s, const std::string& what) {
    std::vector<double> v;
    const auto parts = split(s, ':');
    if (parts.size() == 3) {
        const double a = to_double(parts[0], what), step = to_double(parts[1], what), b = to_double(parts[2], what);
        if (step <= 0 || b < a || (b - a) / step > 10000) throw UsageError("bad range '" + s + "' for " + what + " (A:STEP:B, STEP > 0, A <= B)");
        for (int i = 0; a + i * step <= b + 1e-9; ++i) v.push_back(a + i * step);
    } else if (parts.size() == 1) {
        for (const auto& p : split(s, ',')) v.push_back(to_double(p, what));
    } else {
        throw UsageError("bad range '" + s + "' for " + what);
    }
    if (v.empty()) throw UsageError("empty range for " + what);
    for (double x : v)
        if (std::fabs(x) > 90) throw UsageError("angle out of -90..90 in " + what);
    return v;
}

void parse_size(const std::string& s, int& w, int& h) {
    const auto p = split(s, 'x');
    if (p.size() != 2) throw UsageError("bad --size '" + s + "' (WxH)");
    w = int(to_int(p[0], "--size width", 64, 8192));
    h = int(to_int(p[1], "--size height", 64, 8192));
}

std::string canonical_head(const std::string& n) {
    if (n == "josie") return "cyber1";
    if (n == "paul") return "cyber2";
    if (n == "rikk") return "cyber3";
    for (const auto& k : head_names())
        if (k == n) return n;
    throw UsageError("unknown head '" + n + "' (makehuman, cyber1, cyber2, cyber3)");
}

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", v);
    return b;
}

void write_text_atomically(const fs::path& path, const std::string& text) {
    const fs::path tmp = path.string() + ".tmp";
    {
        std::ofstream o(tmp, std::ios::binary);
        o << text;
        if (!o) throw std::runtime_error("cannot write " + tmp.string());
    }
    fs::rename(tmp, path);
}

int cmd_grid(const Args& a) {
    if (!a.count("out")) throw UsageError("grid needs --out DIR");
    const fs::path out = a.at("out");
    std::vector<std::string> heads;
    for (const auto& h : split(a.count("heads") ? a.at("heads") : "makehuman,cyber1,cyber2,cyber3", ','))
        heads.push_back(canonical_head(h));
    const auto yaws = parse_range(a.count("yaw") ? a.at("yaw") : "-45:15:45", "--yaw");
    const auto pitches = parse_range(a.count("pitch") ? a.at("pitch") : "-30:15:30", "--pitch");
    const auto rolls = parse_range(a.count("roll") ? a.at("roll") : "0", "--roll");
    const long per_cell = a.count("per-cell") ? to_int(a.at("per-cell"), "--per-cell", 1, 100000) : 1;
    const auto seed = std::uint64_t(a.count("seed") ? to_int(a.at("seed"), "--seed", 0, 0x7fffffffffffffffL) : 1);
    const double plain = a.count("plain") ? to_double(a.at("plain"), "--plain") : 0.0;
    if (!(plain >= 0 && plain <= 1)) throw UsageError("--plain must be between 0 and 1");
    int w = 640, h = 480;
    if (a.count("size")) parse_size(a.at("size"), w, h);
    const Camera cam = make_camera(w, h);
    fs::create_directories(out / "images");
    std::string csv = "file,identity,yaw,pitch,roll\n";
    double render_s = 0;
    long count = 0;
    for (size_t hi = 0; hi < heads.size(); ++hi) {
        const Head head = load_head(heads[hi]);
        long n = 0;
        for (double yaw : yaws)
            for (double pitch : pitches)
                for (double roll : rolls)
                    for (long k = 0; k < per_cell; ++k, ++n) {
                        Rng rng(seed * 0x9E3779B97F4A7C15ull + std::uint64_t(hi) * 0x100000001B3ull + std::uint64_t(n));
                        rng.next();
                        Shot s;
                        s.pose.yaw = yaw + rng.uniform(-2, 2);
                        s.pose.pitch = pitch + rng.uniform(-2, 2);
                        s.pose.roll = roll + rng.uniform(-2, 2);
                        s.head_frac = rng.uniform(0.25, 0.45);
                        s.du = rng.uniform(-0.04, 0.04);
                        s.dv = rng.uniform(-0.04, 0.04);
                        s.light = random_light(rng);
                        s.background = random_background(rng, w, h);
                        if (plain > 0) {
                            // Its own numbers, so that the photos' draws stay those of --plain 0.
                            Rng prng(seed * 0xC2B2AE3D27D4EB4Full + std::uint64_t(hi) * 0x100000001B3ull + std::uint64_t(n));
                            prng.next();
                            if (prng.uniform() < plain) {
                                const double level = prng.uniform(30, 225);
                                s.background = cv::Mat(h, w, CV_8UC3,
                                                       cv::Scalar(std::clamp(level + prng.uniform(-30, 30), 0.0, 255.0),
                                                                  std::clamp(level + prng.uniform(-30, 30), 0.0, 255.0),
                                                                  std::clamp(level + prng.uniform(-30, 30), 0.0, 255.0)));
                            }
                        }
                        const auto t0 = std::chrono::steady_clock::now();
                        const cv::Mat img = render_shot(head, cam, s);
                        render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                        char name[64];
                        std::snprintf(name, sizeof name, "%s_%05ld.png", head.identity.c_str(), n);
                        const fs::path file = out / "images" / name;
                        if (!cv::imwrite(file.string(), img)) throw std::runtime_error("cannot write " + file.string());
                        csv += std::string("images/") + name + "," + head.identity + "," + fmt(s.pose.yaw) + "," +
                               fmt(s.pose.pitch) + "," + fmt(s.pose.roll) + "\n";
                        ++count;
                    }
    }
    write_text_atomically(out / "truth.csv", csv);
    std::printf("%ld images in %s, truth in %s (%.0f ms per render)\n", count, (out / "images").c_str(),
                (out / "truth.csv").c_str(), count ? 1000.0 * render_s / double(count) : 0.0);
    return 0;
}

int cmd_track(const Args& a) {
    if (!a.count("out")) throw UsageError("track needs --out DIR");
    if (!a.count("frames")) throw UsageError("track needs --frames N");
    const fs::path out = a.at("out");
    const std::string head_name = canonical_head(a.count("head") ? a.at("head") : "makehuman");
    const std::string motion = a.count("motion") ? a.at("motion") : "mixed";
    bool known = false;
    for (const auto& m : motion_names()) known = known || m == motion;
    if (!known) throw UsageError("bad --motion '" + motion + "' (nod, shake, tilt, turn, farturn, mixed)");
    double max_yaw = 80;
    if (a.count("max-yaw")) {
        if (motion != "farturn") throw UsageError("--max-yaw is for --motion farturn only");
        max_yaw = to_double(a.at("max-yaw"), "--max-yaw");
        if (max_yaw <= 0 || max_yaw > 90) throw UsageError("bad --max-yaw (0 < DEG <= 90)");
    }
    const long frames = to_int(a.at("frames"), "--frames", 1, 1000000);
    const double fps = a.count("fps") ? to_double(a.at("fps"), "--fps") : 25.0;
    if (fps <= 0 || fps > 240) throw UsageError("bad --fps (0 < fps <= 240)");
    const auto seed = std::uint64_t(a.count("seed") ? to_int(a.at("seed"), "--seed", 0, 0x7fffffffffffffffL) : 1);
    int w = 640, h = 480;
    if (a.count("size")) parse_size(a.at("size"), w, h);
    const Camera cam = make_camera(w, h);
    const Head head = load_head(head_name);
    Rng rng(seed * 0x9E3779B97F4A7C15ull + 0x5bd1e995ull);
    rng.next();
    Shot s;
    s.light = random_light(rng);
    s.background = random_background(rng, w, h);
    s.head_frac = rng.uniform(0.33, 0.42);
    const double p0 = motion == "mixed" ? rng.uniform(0, 2 * M_PI) : 0.0;
    const double p1 = rng.uniform(0, 2 * M_PI), p2 = rng.uniform(0, 2 * M_PI);
    fs::create_directories(out);
    const fs::path video = out / (head_name + "_" + motion + ".mp4");
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(w, h));
    if (!writer.isOpened()) throw std::runtime_error("cannot open " + video.string() + " for writing (mp4v)");
    std::string csv = "frame,yaw,pitch,roll\n";
    for (long i = 0; i < frames; ++i) {
        s.pose = trajectory(motion, double(i) / fps, p0, p1, p2, max_yaw);
        writer.write(render_shot(head, cam, s));
        csv += std::to_string(i) + "," + fmt(s.pose.yaw) + "," + fmt(s.pose.pitch) + "," + fmt(s.pose.roll) + "\n";
    }
    writer.release();
    cv::VideoCapture cap(video.string());
    long decoded = 0;
    cv::Mat f;
    while (cap.isOpened() && cap.read(f)) ++decoded;
    if (decoded != frames)
        throw std::runtime_error(video.string() + " decodes to " + std::to_string(decoded) + " frames, not " + std::to_string(frames));
    write_text_atomically(out / "truth.csv", csv);
    std::printf("%s: %ld frames at %g fps (decoded back: %ld), truth in %s\n", video.c_str(), frames, fps, decoded,
                (out / "truth.csv").c_str());
    return 0;
}

int cmd_render(const Args& a) {
    if (!a.count("out")) throw UsageError("render needs --out FILE.png");
    const Head head = load_head(canonical_head(a.count("head") ? a.at("head") : "makehuman"));
    int w = 640, h = 480;
    if (a.count("size")) parse_size(a.at("size"), w, h);
    const Camera cam = make_camera(w, h);
    Shot s;
    s.pose.yaw = a.count("yaw") ? to_double(a.at("yaw"), "--yaw") : 0;
    s.pose.pitch = a.count("pitch") ? to_double(a.at("pitch"), "--pitch") : 0;
    s.pose.roll = a.count("roll") ? to_double(a.at("roll"), "--roll") : 0;
    s.head_frac = a.count("scale") ? to_double(a.at("scale"), "--scale") : 0.4;
    if (s.head_frac <= 0.01 || s.head_frac > 3) throw UsageError("bad --scale (0.01..3)");
    if (a.count("seed")) {
        Rng rng(std::uint64_t(to_int(a.at("seed"), "--seed", 0, 0x7fffffffffffffffL)));
        s.light = random_light(rng);
        s.background = random_background(rng, w, h);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat img = render_shot(head, cam, s);
    const double ms = 1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!cv::imwrite(a.at("out"), img)) throw std::runtime_error("cannot write " + a.at("out"));
    std::printf("%s (%.0f ms)\n", a.at("out").c_str(), ms);
    return 0;
}

int cmd_info() {
    std::vector<Head> all;
    for (const auto& n : head_names()) all.push_back(load_head(n));
    all.push_back(load_hand());
    for (const Head& h : all)
        std::printf("%s: %zu vertices, %zu triangles, height %.4f\n  %s\n", h.identity.c_str(), h.mesh.pos.size(),
                    h.mesh.tri.size(), h.height, h.calibration.c_str());
    return 0;
}

int cmd_hands(const Args& a) {
    if (!a.count("video")) throw UsageError("hands needs --video IN");
    if (!a.count("out")) throw UsageError("hands needs --out DIR");
    HandsOptions o;
    o.video = a.at("video");
    if (!fs::exists(o.video)) throw UsageError("no such video '" + o.video + "'");
    o.out = a.at("out");
    if (a.count("frames")) o.frames = to_int(a.at("frames"), "--frames", 1, 10000000);
    if (a.count("seed")) o.seed = std::uint64_t(to_int(a.at("seed"), "--seed", 0, 0x7fffffffffffffffL));
    if (a.count("clean-copy")) o.clean_copy = to_int(a.at("clean-copy"), "--clean-copy", 0, 1) == 1;
    if (a.count("previews")) o.previews = a.at("previews");
    const HandsSummary s = make_hands(o);
    std::printf("%s: %ld frames, %ld episodes, %ld frames with a hand drawn, %ld without a face\n", s.hands_path.c_str(),
                s.frames, s.episodes, s.rendered, s.no_face);
    std::printf("hand-free frames decoding identical to the input: %ld of %ld%s\n", s.identical, s.hand_free,
                s.clean_path.empty() ? " (no clean copy needed: use the input as the clean video)"
                                     : (" (clean copy: " + s.clean_path.string() + ")").c_str());
    std::printf("time: %.1f s in all, %.1f s drawing hands (%.1f ms per hand frame), truth in %s\n", s.total_seconds,
                s.render_seconds, s.rendered ? 1000 * s.render_seconds / double(s.rendered) : 0.0,
                (o.out / "truth.csv").c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        if (argc < 2) throw UsageError("missing command (grid, track, render, hands, info; --help)");
        const std::string cmd = argv[1];
        if (cmd == "--help" || cmd == "-h" || cmd == "help") { std::fputs(kHelp, stdout); return 0; }
        Args a;
        if (cmd == "grid")
            a = parse(argc, argv, 2, {"--out", "--heads", "--yaw", "--pitch", "--roll", "--per-cell", "--seed", "--size", "--plain"});
        else if (cmd == "track")
            a = parse(argc, argv, 2, {"--out", "--head", "--motion", "--frames", "--fps", "--seed", "--size", "--max-yaw"});
        else if (cmd == "render")
            a = parse(argc, argv, 2, {"--out", "--head", "--yaw", "--pitch", "--roll", "--size", "--scale", "--seed"});
        else if (cmd == "hands")
            a = parse(argc, argv, 2, {"--video", "--out", "--frames", "--seed", "--clean-copy", "--previews"});
        else if (cmd == "info")
            a = parse(argc, argv, 2, {});
        else
            throw UsageError("unknown command '" + cmd + "' (grid, track, render, hands, info)");
        if (a.count("help")) { std::fputs(kHelp, stdout); return 0; }
        if (cmd == "grid") return cmd_grid(a);
        if (cmd == "track") return cmd_track(a);
        if (cmd == "render") return cmd_render(a);
        if (cmd == "hands") return cmd_hands(a);
        return cmd_info();
    } catch (const UsageError& e) {
        std::fprintf(stderr, "slface-synth: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "slface-synth: %s\n", e.what());
        return 1;
    }
}
