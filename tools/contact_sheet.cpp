// slface-sheet: a development aid for labelling facial states by eye (data/annotations).
//
//   slface-sheet sheets VIDEO --out DIR [--from F --to T --step S | --frames A,B,...]
//                                       [--cols C --rows R --part eyes|mouth|face --tile-width W]
//       Contact sheets (PNG) of upscaled crops around the eyes and brows, the mouth, or the
//       whole face of the tracked face, each tile with its frame number. The landmarks only
//       place the crop; nothing is drawn on the face.
//   slface-sheet eaf --labels LABELS.csv --video VIDEO -o OUT.eaf [--overwrite]
//       Converts hand labels (rows `tier,first_frame,last_frame,value`, inclusive frame
//       ranges, '#' comments and a header row allowed) into an ELAN .eaf with one tier per
//       facial element (Luzardo et al., Table 4, progressive set), each with a closed
//       vocabulary. Frame k spans [k/fps, (k+1)/fps) s.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "slface/io/eaf.hpp"
#include "slface/face/face_tracker.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/core/video_reader.hpp"

namespace {

using namespace slface;

struct Usage : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// --name value options and positionals; every option takes a value except the listed flags.
struct Options {
    std::map<std::string, std::string> values;
    std::set<std::string> flags;
    std::vector<std::string> positionals;

    Options(int argc, char** argv, int first, const std::set<std::string>& valued, const std::set<std::string>& flag_names) {
        for (int i = first; i < argc; ++i) {
            std::string a = argv[i];
            if (a.size() > 1 && a[0] == '-') {
                if (flag_names.count(a)) {
                    flags.insert(a);
                } else if (valued.count(a)) {
                    if (i + 1 >= argc) throw Usage(a + " needs a value");
                    values[a] = argv[++i];
                } else {
                    throw Usage("unknown option " + a);
                }
            } else {
                positionals.push_back(a);
            }
        }
    }
    std::optional<std::string> get(const std::string& name) const {
        auto it = values.find(name);
        if (it == values.end()) return std::nullopt;
        return it->second;
    }
    long integer(const std::string& name, long fallback, long lo, long hi) const {
        auto v = get(name);
        if (!v) return fallback;
        char* end = nullptr;
        long x = std::strtol(v->c_str(), &end, 10);
        if (end == v->c_str() || *end != '\0' || x < lo || x > hi)
            throw Usage(name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        return x;
    }
};

enum class Part { eyes, mouth, face };

// The crop of `part` in a frame, from the landmarks: centred on the element, sized from the
// distance between the outer eye corners so all tiles of a video share a scale relative to the
// face. The aspect ratio is fixed per part so tiles line up on the sheet.
cv::Rect2f crop_for(const FaceLandmarks& lm, Part part) {
    const auto& s = lm.shape;
    auto mid = [&](int a, int b) { return Point2{(s[a].x + s[b].x) / 2, (s[a].y + s[b].y) / 2}; };
    const Point2 eye_l = mid(36, 39), eye_r = mid(42, 45);
    const float eye_span = std::hypot(s[45].x - s[36].x, s[45].y - s[36].y);
    float cx = 0, cy = 0, w = 0, h = 0;
    switch (part) {
    case Part::eyes: {
        // Brows (17..26) sit about 0.3 eye spans above the eyes: keep the eye line a little
        // below the centre so raised brows stay in the crop.
        cx = (eye_l.x + eye_r.x) / 2;
        cy = (eye_l.y + eye_r.y) / 2 - 0.2f * eye_span;
        w = 1.5f * eye_span;
        h = 0.85f * eye_span;
        break;
    }
    case Part::mouth: {
        float mx = 0, my = 0;
        for (int i = 48; i < 68; ++i) { mx += s[i].x; my += s[i].y; }
        cx = mx / 20;
        cy = my / 20;
        w = 1.0f * eye_span;
        h = 0.75f * eye_span;
        break;
    }
    case Part::face: {
        const Box b = lm.shape_bounds();
        cx = b.x + b.width / 2;
        cy = b.y + b.height / 2 - 0.05f * b.height;
        w = 2.4f * eye_span;
        h = w * 1.2f;
        break;
    }
    }
    return {cx - w / 2, cy - h / 2, w, h};
}

// `crop` of `bgr` resampled to `size` (cubic), padding with grey outside the frame.
cv::Mat extract(const cv::Mat& bgr, const cv::Rect2f& crop, cv::Size size) {
    const double sx = size.width / crop.width, sy = size.height / crop.height;
    cv::Mat m = (cv::Mat_<double>(2, 3) << sx, 0, -crop.x * sx, 0, sy, -crop.y * sy);
    cv::Mat out;
    cv::warpAffine(bgr, out, m, size, cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar(128, 128, 128));
    return out;
}

void label_tile(cv::Mat& tile, const std::string& text) {
    const double scale = std::max(0.5, tile.cols / 400.0);
    int base = 0;
    const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 2, &base);
    cv::rectangle(tile, cv::Rect(0, 0, ts.width + 8, ts.height + base + 6), cv::Scalar(0, 0, 0), cv::FILLED);
    cv::putText(tile, text, cv::Point(4, ts.height + 3), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 255, 255), 2,
                cv::LINE_AA);
}

// What `sheets` makes: which frames, which part, the grid and the tile size.
struct SheetSpec {
    std::set<long> chosen;  // --frames a,b,c: just these frames (side-by-side comparisons)
    long from = 0, to = 0, step = 1;
    int cols = 6, rows = 8;
    std::string part_name;
    Part part = Part::eyes;
    cv::Size tile_size;

    bool wanted(long index) const {
        if (index < from) return false;
        return chosen.empty() ? (index - from) % step == 0 : chosen.count(index) > 0;
    }
};

std::set<long> chosen_frames(const Options& o) {
    std::set<long> chosen;
    if (auto list = o.get("--frames")) {
        std::stringstream ss(*list);
        std::string cell;
        while (std::getline(ss, cell, ',')) {
            char* end = nullptr;
            const long f = std::strtol(cell.c_str(), &end, 10);
            if (cell.empty() || *end || f < 0) throw Usage("--frames takes frame numbers separated by commas");
            chosen.insert(f);
        }
        if (chosen.empty()) throw Usage("--frames is empty");
    }
    return chosen;
}

SheetSpec sheet_spec(const Options& o) {
    SheetSpec spec;
    spec.chosen = chosen_frames(o);
    const auto& chosen = spec.chosen;
    spec.from = chosen.empty() ? o.integer("--from", 0, 0, 10000000) : *chosen.begin();
    spec.to = chosen.empty() ? o.integer("--to", 10000000, spec.from, 10000000) : *chosen.rbegin();
    spec.step = o.integer("--step", 1, 1, 100000);
    spec.cols = static_cast<int>(o.integer("--cols", 6, 1, 50));
    spec.rows = static_cast<int>(o.integer("--rows", 8, 1, 50));
    spec.part_name = o.get("--part").value_or("eyes");
    if (spec.part_name == "eyes") spec.part = Part::eyes;
    else if (spec.part_name == "mouth") spec.part = Part::mouth;
    else if (spec.part_name == "face") spec.part = Part::face;
    else throw Usage("--part must be eyes, mouth or face");
    const Part part = spec.part;
    const int default_width = part == Part::eyes ? 300 : part == Part::mouth ? 200 : 180;
    const int tile_w = static_cast<int>(o.integer("--tile-width", default_width, 32, 2000));
    const double aspect = part == Part::face ? 1.2 : part == Part::eyes ? 0.85 / 1.5 : 0.75;
    spec.tile_size = cv::Size(tile_w, static_cast<int>(std::lround(tile_w * aspect)));
    return spec;
}

// The sheets being filled, tile by tile, and written when full.
struct SheetWriter {
    const SheetSpec& spec;
    std::string out_dir, stem;
    cv::Mat sheet;
    int in_sheet = 0;
    long first_on_sheet = -1, last_on_sheet = -1;
    int sheets_written = 0;

    SheetWriter(const SheetSpec& s, std::string dir, std::string video_stem)
        : spec(s), out_dir(std::move(dir)), stem(std::move(video_stem)) {}

    void add(const cv::Mat& tile, long index) {
        const cv::Size& ts = spec.tile_size;
        if (in_sheet == 0) {
            sheet = cv::Mat(ts.height * spec.rows, ts.width * spec.cols, CV_8UC3, cv::Scalar(40, 40, 40));
            first_on_sheet = index;
        }
        const int r = in_sheet / spec.cols, c = in_sheet % spec.cols;
        tile.copyTo(sheet(cv::Rect(c * ts.width, r * ts.height, ts.width, ts.height)));
        last_on_sheet = index;
        if (++in_sheet == spec.cols * spec.rows) flush();
    }

    void flush() {
        if (in_sheet == 0) return;
        char name[256];
        std::snprintf(name, sizeof name, "%s_%s_%05ld-%05ld.png", stem.c_str(), spec.part_name.c_str(), first_on_sheet,
                      last_on_sheet);
        const std::string path = (std::filesystem::path(out_dir) / name).string();
        if (!cv::imwrite(path, sheet)) throw Error(ErrorCode::io, "cannot write " + path);
        std::cout << path << "\n";
        ++sheets_written;
        in_sheet = 0;
    }
};

// The tile of one frame: the crop of its face, else of the last face seen (marked), else grey.
cv::Mat frame_tile(const DecodedFrame& frame, const std::optional<FaceLandmarks>& lm,
                   const std::optional<FaceLandmarks>& last, const SheetSpec& spec) {
    cv::Mat tile;
    std::string text = std::to_string(frame.index);
    if (lm) {
        tile = extract(frame.bgr, crop_for(*lm, spec.part), spec.tile_size);
    } else if (last) {
        // No face: show where it was, marked, so the labeller sees why it is missing.
        tile = extract(frame.bgr, crop_for(*last, spec.part), spec.tile_size);
        text += " noface";
    } else {
        tile = cv::Mat(spec.tile_size, CV_8UC3, cv::Scalar(128, 128, 128));
        text += " noface";
    }
    label_tile(tile, text);
    return tile;
}

int cmd_sheets(int argc, char** argv) {
    Options o(argc, argv, 2, {"--out", "--from", "--to", "--step", "--cols", "--rows", "--part", "--tile-width", "--frames"}, {});
    if (o.positionals.size() != 1) throw Usage("sheets needs exactly one VIDEO");
    const std::string video = o.positionals[0];
    const auto out_dir = o.get("--out");
    if (!out_dir) throw Usage("sheets needs --out DIR");
    const SheetSpec spec = sheet_spec(o);

    std::filesystem::create_directories(*out_dir);
    VideoReader reader(video, true, spec.to + 1);
    FaceTracker tracker;
    LandmarkDetector landmarks;
    SheetWriter sheets(spec, *out_dir, std::filesystem::path(video).stem().string());

    // Every frame goes through the tracker (it follows the face from frame to frame); only the
    // frames on the step grid become tiles.
    DecodedFrame frame;
    std::optional<FaceLandmarks> last;
    while (reader.read(frame)) {
        std::optional<FaceLandmarks> lm;
        for (int attempt = 0; attempt < 2 && !lm; ++attempt) {
            auto face = tracker.next(frame.gray);
            if (!face) break;
            FaceLandmarks l = landmarks.detect(frame.gray, face->box);
            if (tracker.update(l)) lm = l;
        }
        if (!spec.wanted(frame.index)) continue;
        sheets.add(frame_tile(frame, lm, last, spec), frame.index);
        if (lm) last = lm;
    }
    sheets.flush();
    std::cerr << "slface-sheet: " << sheets.sheets_written << " sheet(s) in " << *out_dir << "\n";
    return 0;
}

// The Table 4 progressive vocabularies, one per tier, in label order.
struct TierSpec {
    std::string tier;
    std::string vocabulary;
    std::string description;
    std::vector<VocabularyEntry> entries;
};

std::vector<TierSpec> tier_specs() {
    return {
        {"Eyebrows", "EyebrowPosition", "Eyebrow position relative to this person's rest position (hand labelled)",
         {{"down", "brows lowered / drawn together below rest"},
          {"neutral", "brows at rest"},
          {"raised", "brows lifted above rest"}}},
        {"Eyes", "EyeOpenness", "Eye openness (hand labelled)",
         {{"closed", "lids shut, no iris visible"},
          {"squint", "lids narrowed, iris partly covered"},
          {"open", "normally open"},
          {"wide", "opened wider than normal, white above or below the iris"}}},
        {"MouthVertical", "MouthVerticalState", "Vertical mouth opening (hand labelled)",
         {{"closed", "lips together"}, {"open", "lips apart"}, {"wide", "jaw wide open"}}},
        {"MouthHorizontal", "MouthHorizontalState", "Horizontal mouth shape (hand labelled)",
         {{"relaxed", "mouth corners at rest"},
          {"narrow", "lips rounded, pursed or pressed narrower"},
          {"wide", "lips stretched: smile, \"ee\""}}},
    };
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return {};
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

struct LabelRow {
    long first, last;
    std::string value;
    int line;
};

// The problems found in the labels file, each reported as "<file>:<line>: <what>".
struct LabelProblems {
    std::string file;
    int line_no = 0, count = 0;
    void bad(const std::string& what) {
        std::cerr << file << ":" << line_no << ": " << what << "\n";
        ++count;
    }
};

// The rows of the labels file by tier; what is wrong is reported to `problems`.
std::map<std::string, std::vector<LabelRow>> read_label_rows(std::istream& in, const std::vector<TierSpec>& specs,
                                                             const VideoInfo& info, LabelProblems& problems) {
    std::map<std::string, const TierSpec*> by_tier;
    for (const auto& s : specs) by_tier[s.tier] = &s;
    std::map<std::string, std::vector<LabelRow>> rows;
    std::string line;
    int& line_no = problems.line_no;
    while (std::getline(in, line)) {
        ++line_no;
        const std::string t = trim(line);
        if (t.empty() || t[0] == '#') continue;
        std::vector<std::string> f;
        std::stringstream ss(t);
        std::string cell;
        while (std::getline(ss, cell, ',')) f.push_back(trim(cell));
        if (f.size() != 4) { problems.bad("expected tier,first_frame,last_frame,value"); continue; }
        if (line_no == 1 && f[0] == "tier") continue;  // header
        auto spec = by_tier.find(f[0]);
        if (spec == by_tier.end()) { problems.bad("unknown tier " + f[0]); continue; }
        char* e1 = nullptr; char* e2 = nullptr;
        const long a = std::strtol(f[1].c_str(), &e1, 10), b = std::strtol(f[2].c_str(), &e2, 10);
        if (*e1 || *e2 || f[1].empty() || f[2].empty() || a < 0 || b < a) { problems.bad("bad frame range"); continue; }
        if (info.frame_count > 0 && b >= info.frame_count)
            problems.bad("frame " + std::to_string(b) + " is past the video's " + std::to_string(info.frame_count) + " frames");
        const auto& entries = spec->second->entries;
        if (std::none_of(entries.begin(), entries.end(), [&](const VocabularyEntry& v) { return v.value == f[3]; })) {
            problems.bad("\"" + f[3] + "\" is not a " + f[0] + " value");
            continue;
        }
        rows[f[0]].push_back({a, b, f[3], line_no});
    }
    return rows;
}

// One tier of the labels: the rows in frame order, adjacent rows of one value merged.
EafTier label_tier(const TierSpec& s, std::vector<LabelRow>& rs, double fps, LabelProblems& problems) {
    EafTier tier{s.tier, s.vocabulary, {}};
    std::sort(rs.begin(), rs.end(), [](const LabelRow& x, const LabelRow& y) { return x.first < y.first; });
    for (size_t i = 0; i < rs.size(); ++i) {
        if (i > 0 && rs[i].first <= rs[i - 1].last) {
            problems.line_no = rs[i].line;
            problems.bad(s.tier + ": frames " + std::to_string(rs[i].first) + ".." + std::to_string(rs[i].last) +
                         " overlap the row on line " + std::to_string(rs[i - 1].line));
            continue;
        }
        const double start = rs[i].first * 1000.0 / fps, end = (rs[i].last + 1) * 1000.0 / fps;
        // Adjacent rows with the same value become one annotation.
        if (!tier.segments.empty() && i > 0 && rs[i].first == rs[i - 1].last + 1 &&
            tier.segments.back().value == rs[i].value) {
            tier.segments.back().end_ms = end;
        } else {
            tier.segments.push_back({start, end, rs[i].value});
        }
    }
    return tier;
}

int cmd_eaf(int argc, char** argv) {
    Options o(argc, argv, 2, {"--labels", "--video", "-o", "--output"}, {"--overwrite"});
    const auto labels = o.get("--labels");
    const auto video = o.get("--video");
    auto out = o.get("-o");
    if (!out) out = o.get("--output");
    if (!labels || !video || !out) throw Usage("eaf needs --labels LABELS.csv --video VIDEO -o OUT.eaf");
    if (!o.positionals.empty()) throw Usage("eaf takes no positional arguments");

    const VideoInfo info = probe_video(*video);
    if (!(info.fps > 0)) throw Error(ErrorCode::decode, *video + " has no frame rate");
    const auto specs = tier_specs();

    std::ifstream in(*labels);
    if (!in) throw Error(ErrorCode::io, "cannot read " + *labels);
    LabelProblems problems{*labels};
    auto rows = read_label_rows(in, specs, info, problems);

    EafDocument doc;
    doc.media_path = std::filesystem::absolute(*video).string();
    doc.author = "hand labels: " + std::filesystem::path(*labels).filename().string();
    for (const auto& s : specs) {
        doc.vocabularies.push_back({s.vocabulary, s.description, s.entries});
        doc.tiers.push_back(label_tier(s, rows[s.tier], info.fps, problems));
    }
    if (problems.count > 0) {
        std::cerr << "slface-sheet eaf: " << problems.count << " problem(s); nothing written\n";
        return 1;
    }
    write_eaf(doc, *out, o.flags.count("--overwrite") > 0);
    for (const auto& t : doc.tiers) std::cerr << t.id << ": " << t.segments.size() << " annotations\n";
    std::cout << *out << "\n";
    return 0;
}

void usage(std::ostream& os) {
    os << "usage: slface-sheet sheets VIDEO --out DIR [--from F --to T --step S | --frames A,B,...]\n"
          "                    [--cols C --rows R --part eyes|mouth|face --tile-width W]\n"
          "       slface-sheet eaf --labels LABELS.csv --video VIDEO -o OUT.eaf [--overwrite]\n";
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        usage(std::cerr);
        return 2;
    }
    const std::string cmd = argv[1];
    try {
        if (cmd == "sheets") return cmd_sheets(argc, argv);
        if (cmd == "eaf") return cmd_eaf(argc, argv);
        if (cmd == "-h" || cmd == "--help") {
            usage(std::cout);
            return 0;
        }
        throw Usage("unknown command " + cmd);
    } catch (const Usage& e) {
        std::cerr << "slface-sheet: " << e.what() << "\n";
        usage(std::cerr);
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "slface-sheet: " << e.what() << "\n";
        return 1;
    }
}
