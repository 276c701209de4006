// slface eval-occlusion: the issue-11 figures. A video with hands composited over it (made by
// slface-synth hands) against the same frames without hands, both analysed by the library's
// VideoAnalyzer in this one process; and rendered far turns (slface-synth track --motion
// farturn) against their known yaw.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "args.hpp"
#include "slface/face/visibility.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "slface/states/states.hpp"

namespace slface::cli {

namespace {

const char* occlusion_help =
    "usage: slface eval-occlusion --clean CLEAN --occluded OCC --truth TRUTH.csv\n"
    "                             [--labels LABELS.csv] [--schedules LIST] [--csv OUT.csv]\n"
    "                             [--verify-interval N] [--max-frames N]\n"
    "                             [--turn-video V --turn-truth T]\n"
    "\n"
    "Analyses CLEAN and OCC (the same frames with hands over them; slface-synth hands writes OCC\n"
    "and TRUTH) with the default VideoAnalyzer (the shipped models) and reports, per region\n"
    "(mouth, left_eye, right_eye, left_brow, right_brow, face; image-left first):\n"
    "  covered    precision and recall of TrackFrame::visibility covered() against truth\n"
    "             cov >= 0.5 over OCC's frames (a frame without visibility is 'not covered');\n"
    "  false      false alarms: the share of covered() calls on OCC's clean frames (every cov\n"
    "             0, 'near' frames included) and on every frame of CLEAN (frames with visibility);\n"
    "  unknown    per element, the share of frames whose state is unknown among those where the\n"
    "             element is at least half covered: v_mouth and h_mouth where cov_mouth >= 0.5;\n"
    "             eye where BOTH eyes >= 0.5 (one eye covered: the other eye gives the state);\n"
    "             eyebrow where EITHER brow >= 0.5; all four where cov_face >= 0.5. Also the\n"
    "             share of known eye states where exactly one eye is >= 0.5;\n"
    "  mcc        with --labels (data/annotations/X.labels.csv: tier,first_frame,last_frame,\n"
    "             value): each element's state MCC (ConfusionMatrix, unknowns not counted; n/a\n"
    "             when the frames counted are labelled with one state only) on\n"
    "             OCC's uncovered frames (cov_face 0 and every cov < 0.05), CLEAN's on the same\n"
    "             frames, and CLEAN's on every labelled frame;\n"
    "  episodes   per episode of TRUTH: held = a face (any TrackFrame::face_source, or a box) in\n"
    "             every frame and its box centre within 0.25 box widths of CLEAN's; recovery =\n"
    "             frames after the episode's last until the 68 points are back within 5% of the\n"
    "             inter-ocular distance (outer eye corners 36-45 of CLEAN) of CLEAN's points\n"
    "             (every one of the 68); the max over episodes; pts off = the episode's frames\n"
    "             whose points are not within that distance;\n"
    "  events     Track::head_events of CLEAN and OCC: counts, and OCC's events matching one of\n"
    "             CLEAN's by kind with overlapping times (one to one); each of CLEAN's events\n"
    "             listed, a missed one with the share of its frames whose pose OCC flagged;\n"
    "  pose       the unfiltered pose of OCC against CLEAN's on the same frame (mean absolute\n"
    "             yaw, pitch and roll difference) and the share of OCC's frames flagged\n"
    "             (pose_confidence < pose_trusted), grouped by what TRUTH says is at least half\n"
    "             covered (the Occlusion tier's words; 'none' = the uncovered frames);\n"
    "  schedules  the same figures again with each tracker check interval of --schedules (a\n"
    "             comma-separated list of 1..1000 frames, default 6,7,9,10; the library's\n"
    "             default is 8; 'none': no other runs): CLEAN and OCC analysed again with each\n"
    "             (two more analyses per interval: the default list makes the command about\n"
    "             five times as long), and the lowest and highest value over all the runs, the\n"
    "             default's included, of every covered (precision, recall), false_alarm,\n"
    "             unknown and mcc figure, episodes,all,held and the events' counts; n/a when\n"
    "             any run's is. Nothing about the video changes between those runs: the range\n"
    "             is how much of a figure the tracker's schedule alone makes (docs/RESULTS.md).\n"
    "             In the CSV: schedules,SECTION:ITEM:METRIC,min|max,VALUE,RUNS.\n"
    "With --turn-video and --turn-truth (slface-synth track: frame,yaw,pitch,roll): the face present\n"
    "(any face_source, or a box) in % of frames; the yaw sign right in % of the frames with |true\n"
    "yaw| >= 5 (a frame without a yaw counts as wrong); the yaw MAE (the smoothed yaw, else the\n"
    "unfiltered one) over frames with a yaw and |true| <= 60; the same by |true yaw| bins 0-30,\n"
    "30-60, 60-75, 75-90.\n"
    "Either part may be given alone. --csv writes every figure as section,item,metric,value,frames.\n"
    "--max-frames N analyses only the first N frames of each video; --verify-interval N analyses them\n"
    "with the tracker checking every N frames (1..1000; default 8, as slface annotate's).\n";

constexpr int kRegions = face_region_count;

struct TruthRow {
    long frame = 0;
    int episode = -1;
    std::string kind;
    std::array<double, kRegions> cov{};
    bool near = false;
    double max_cov() const { return *std::max_element(cov.begin(), cov.end()); }
    bool clean() const { return max_cov() <= 0.0; }
    bool uncovered() const { return cov[size_t(FaceRegion::face)] <= 0.0 && max_cov() < 0.05; }
};

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
}

double parse_number(const std::string& s, const std::string& where) {
    try {
        size_t n = 0;
        const double v = std::stod(s, &n);
        if (n == s.size() && std::isfinite(v)) return v;
    } catch (...) {
    }
    throw UsageError(where + ": '" + s + "' is not a number");
}

std::vector<TruthRow> read_truth(const std::string& path, long max_frames) {
    std::ifstream in(path);
    if (!in) throw UsageError("cannot read --truth " + path);
    std::string line;
    const std::string header =
        "frame,episode,kind,cov_mouth,cov_left_eye,cov_right_eye,cov_left_brow,cov_right_brow,cov_face,hand_near";
    if (!std::getline(in, line) || line != header)
        throw UsageError(path + ": not a slface-synth hands truth (expected the header '" + header + "')");
    std::vector<TruthRow> rows;
    for (long n = 2; std::getline(in, line); ++n) {
        if (line.empty()) continue;
        const auto c = split_csv(line);
        const std::string where = path + ":" + std::to_string(n);
        if (c.size() != 10) throw UsageError(where + ": expected 10 cells, found " + std::to_string(c.size()));
        TruthRow r;
        r.frame = long(parse_number(c[0], where));
        if (r.frame != long(rows.size())) throw UsageError(where + ": frame " + c[0] + " out of order (expected " + std::to_string(rows.size()) + ")");
        r.episode = int(parse_number(c[1], where));
        r.kind = c[2];
        for (int k = 0; k < kRegions; ++k) r.cov[size_t(k)] = parse_number(c[size_t(3 + k)], where);
        r.near = parse_number(c[9], where) != 0;
        if (max_frames > 0 && r.frame >= max_frames) break;
        rows.push_back(r);
    }
    if (rows.empty()) throw UsageError(path + ": no frames");
    return rows;
}

using Labels = std::array<std::vector<int>, facial_element_count>;  // progressive, unknown_state where unlabelled

std::optional<FacialElement> tier_element(const std::string& tier) {
    if (tier == "Eyebrows") return FacialElement::eyebrow;
    if (tier == "Eyes") return FacialElement::eye;
    if (tier == "MouthVertical") return FacialElement::vertical_mouth;
    if (tier == "MouthHorizontal") return FacialElement::horizontal_mouth;
    return std::nullopt;
}

Labels read_labels(const std::string& path, size_t frames) {
    std::ifstream in(path);
    if (!in) throw UsageError("cannot read --labels " + path);
    Labels out;
    for (auto& v : out) v.assign(frames, unknown_state);
    std::string line;
    for (long n = 1; std::getline(in, line); ++n) {
        if (line.empty() || line[0] == '#' || (n == 1 && line.rfind("tier,", 0) == 0)) continue;
        const auto c = split_csv(line);
        const std::string where = path + ":" + std::to_string(n);
        if (c.size() != 4) throw UsageError(where + ": expected tier,first_frame,last_frame,value");
        const auto e = tier_element(c[0]);
        if (!e) throw UsageError(where + ": unknown tier '" + c[0] + "' (Eyebrows, Eyes, MouthVertical, MouthHorizontal)");
        const auto state = parse_state(*e, LabelSet::progressive, c[3]);
        if (!state) throw UsageError(where + ": '" + c[3] + "' is not a progressive state of " + element_name(*e));
        const long a = long(parse_number(c[1], where)), b = long(parse_number(c[2], where));
        if (a < 0 || b < a) throw UsageError(where + ": bad frame range " + c[1] + ".." + c[2]);
        for (long f = a; f <= b && f < long(frames); ++f) out[size_t(*e)][size_t(f)] = *state;
    }
    return out;
}

/// The CSV and the printed tables (not printed when `print` is false: the runs with other
/// check intervals, of which only the figures are kept).
struct Report {
    std::string csv = "section,item,metric,value,frames\n";
    std::vector<std::pair<std::string, double>> figures;  // "section,item,metric", in order
    bool print = true;
    void add(const std::string& section, const std::string& item, const std::string& metric, double value, long frames) {
        char b[64];
        std::snprintf(b, sizeof b, "%.4f", value);
        csv += section + "," + item + "," + metric + "," + (std::isfinite(value) ? b : "") + "," + std::to_string(frames) + "\n";
        figures.emplace_back(section + "," + item + "," + metric, value);
    }
    void say(const char* format, ...) const __attribute__((format(printf, 2, 3))) {
        if (!print) return;
        va_list args;
        va_start(args, format);
        std::vprintf(format, args);
        va_end(args);
    }
};

double ratio(long a, long b) { return b > 0 ? double(a) / double(b) : std::nan(""); }
std::string pct(double v) {
    char b[32];
    if (!std::isfinite(v)) return "   n/a";
    std::snprintf(b, sizeof b, "%5.1f%%", 100 * v);
    return b;
}

std::string num(double v, bool sign = false) {
    char b[32];
    if (!std::isfinite(v)) return "n/a";
    std::snprintf(b, sizeof b, sign ? "%+.3f" : "%.3f", v);
    return b;
}

bool covered_at(const TrackFrame& f, int r) { return f.visibility && (*f.visibility)[size_t(r)].covered(); }

const TrackFrame* frame_at(const Track& t, size_t i) { return i < t.frames.size() ? &t.frames[i] : nullptr; }

/// A face in the frame: any TrackFrame::face_source, or a box.
bool face_present(const TrackFrame* f) { return f && (f->face_source != TrackSource::none || f->box); }

void report_covered(const Track& occ, const Track& clean, const std::vector<TruthRow>& truth, Report& rep) {
    rep.say("\nCovered (truth cov >= 0.5) and false alarms, per region\n");
    rep.say("%-11s %6s %6s %6s %9s %9s %8s %11s\n", "region", "truth", "prec", "recall", "no vis", "FA occ", "(frames)", "FA clean");
    for (int r = 0; r < kRegions; ++r) {
        long tp = 0, fp = 0, fn = 0, novis = 0, clean_frames = 0, fa_occ = 0;
        for (size_t i = 0; i < truth.size(); ++i) {
            const TrackFrame* f = frame_at(occ, i);
            const bool truly = truth[i].cov[size_t(r)] >= 0.5, said = f && covered_at(*f, r);
            tp += truly && said;
            fp += !truly && said;
            fn += truly && !said;
            novis += truly && !(f && f->visibility);
            if (truth[i].clean() && f && f->visibility) {
                ++clean_frames;
                fa_occ += said;
            }
        }
        long seen = 0, fa_clean = 0;
        for (const auto& f : clean.frames) {
            if (!f.visibility) continue;
            ++seen;
            fa_clean += covered_at(f, r);
        }
        const std::string name = region_name(FaceRegion(r));
        rep.add("covered", name, "precision", ratio(tp, tp + fp), tp + fp);
        rep.add("covered", name, "recall", ratio(tp, tp + fn), tp + fn);
        rep.add("covered", name, "truth_no_visibility", ratio(novis, tp + fn), tp + fn);
        rep.add("false_alarm", name, "occluded_clean_frames", ratio(fa_occ, clean_frames), clean_frames);
        rep.add("false_alarm", name, "clean_video", ratio(fa_clean, seen), seen);
        rep.say("%-11s %6ld %6s %6s %9s %9s %8ld %11s\n", name.c_str(), tp + fn, pct(ratio(tp, tp + fp)).c_str(),
                    pct(ratio(tp, tp + fn)).c_str(), pct(ratio(novis, tp + fn)).c_str(), pct(ratio(fa_occ, clean_frames)).c_str(),
                    clean_frames, pct(ratio(fa_clean, seen)).c_str());
    }
}

/// Whether element `e`'s state must be unknown in a frame of this truth (see the help).
bool must_be_unknown(const TruthRow& t, FacialElement e) {
    const auto c = [&](FaceRegion r) { return t.cov[size_t(r)] >= 0.5; };
    if (c(FaceRegion::face)) return true;
    switch (e) {
        case FacialElement::vertical_mouth:
        case FacialElement::horizontal_mouth: return c(FaceRegion::mouth);
        case FacialElement::eye: return c(FaceRegion::left_eye) && c(FaceRegion::right_eye);
        case FacialElement::eyebrow: return c(FaceRegion::left_brow) || c(FaceRegion::right_brow);
    }
    return false;
}

void report_unknown(const Track& occ, const std::vector<TruthRow>& truth, Report& rep) {
    rep.say("\nStates unknown where the element is at least half covered\n");
    rep.say("%-9s %7s %8s\n", "element", "frames", "unknown");
    for (int e = 0; e < facial_element_count; ++e) {
        long n = 0, unknown = 0;
        for (size_t i = 0; i < truth.size(); ++i) {
            if (!must_be_unknown(truth[i], FacialElement(e))) continue;
            ++n;
            const TrackFrame* f = frame_at(occ, i);
            unknown += !f || !f->states[size_t(e)].known();
        }
        rep.add("unknown", element_name(FacialElement(e)), "rate", ratio(unknown, n), n);
        rep.say("%-9s %7ld %8s\n", element_name(FacialElement(e)), n, pct(ratio(unknown, n)).c_str());
    }
    long one = 0, known = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
        const bool l = truth[i].cov[1] >= 0.5, r = truth[i].cov[2] >= 0.5;
        if (l == r || truth[i].cov[5] >= 0.5) continue;
        ++one;
        const TrackFrame* f = frame_at(occ, i);
        known += f && f->states[size_t(FacialElement::eye)].known();
    }
    rep.add("unknown", "eye_one_covered", "known_rate", ratio(known, one), one);
    rep.say("one eye covered: eye state known in %s of %ld frames\n", pct(ratio(known, one)).c_str(), one);
}

/// MCC of `track`'s states of element e against the labels over the frames `use` selects.
template <class Use>
std::pair<double, long> element_mcc(const Track& track, const Labels& labels, FacialElement e, Use use) {
    const auto set = track.state_labels[size_t(e)];
    if (!set) return {std::nan(""), 0};
    ConfusionMatrix m(state_count(e, *set));
    std::vector<char> seen(size_t(state_count(e, *set)), 0);
    for (size_t i = 0; i < labels[size_t(e)].size(); ++i) {
        int truth = labels[size_t(e)][i];
        if (truth == unknown_state || !use(i)) continue;
        if (*set == LabelSet::absolute) truth = absolute_state(e, truth);
        const TrackFrame* f = frame_at(track, i);
        const int said = f ? f->states[size_t(e)].state : unknown_state;
        m.add(truth, said);
        if (said != unknown_state) seen[size_t(truth)] = 1;
    }
    // undefined (n/a) when nothing is counted or the labels counted hold one state only
    const bool defined = std::count(seen.begin(), seen.end(), 1) >= 2;
    return {defined ? m.mcc() : std::nan(""), m.total()};
}

void report_mcc(const Track& occ, const Track& clean, const std::vector<TruthRow>& truth, const Labels& labels, Report& rep) {
    rep.say("\nState MCC against the labels (frames counted)\n");
    rep.say("%-9s %16s %16s %8s %16s\n", "element", "occ uncovered", "clean same", "delta", "clean all");
    const auto uncovered = [&](size_t i) { return i < truth.size() && truth[i].uncovered(); };
    const auto all = [](size_t) { return true; };
    for (int e = 0; e < facial_element_count; ++e) {
        const FacialElement el = FacialElement(e);
        const auto o = element_mcc(occ, labels, el, uncovered);
        const auto c = element_mcc(clean, labels, el, uncovered);
        const auto a = element_mcc(clean, labels, el, all);
        rep.add("mcc", element_name(el), "occluded_uncovered", o.first, o.second);
        rep.add("mcc", element_name(el), "clean_same_frames", c.first, c.second);
        rep.add("mcc", element_name(el), "delta", o.first - c.first, o.second);
        rep.add("mcc", element_name(el), "clean_all_labelled", a.first, a.second);
        rep.say("%-9s %8s (%5ld) %8s (%5ld) %8s %8s (%5ld)\n", element_name(el), num(o.first).c_str(), o.second,
                    num(c.first).c_str(), c.second, num(o.first - c.first, true).c_str(), num(a.first).c_str(), a.second);
    }
}

double centre_offset(const TrackFrame& occ, const TrackFrame& clean) {
    if (!occ.box || !clean.box || clean.box->width <= 0) return 0;  // a face without a box (profile): no offset known
    const Point2 a = occ.box->centre(), b = clean.box->centre();
    return std::hypot(a.x - b.x, a.y - b.y) / clean.box->width;
}

/// Whether each of the occluded frame's 68 points lies within 5% of the inter-ocular distance
/// of the clean frame's; true when the clean frame has none. (The mean over the 68 does not see
/// a hand over one eye: measured on cap13_edit2, its 6 points moved 8-19% of the distance while
/// the mean stayed at 2-5%; after the hand, every point is within 4%.)
bool points_back(const TrackFrame* occ, const TrackFrame* clean) {
    if (!clean || !clean->shape) return true;
    if (!occ || !occ->shape) return false;
    const auto& c = *clean->shape;
    const auto& o = *occ->shape;
    const double iod = std::hypot(c[45].x - c[36].x, c[45].y - c[36].y);
    double worst = 0;
    for (int k = 0; k < shape_point_count; ++k)
        worst = std::max(worst, double(std::hypot(o[size_t(k)].x - c[size_t(k)].x, o[size_t(k)].y - c[size_t(k)].y)));
    return worst <= 0.05 * std::max(1.0, iod);
}

struct EpisodeSpan {
    int index = 0;
    std::string kind;
    long first = 0, last = 0;
};

std::vector<EpisodeSpan> episodes_of(const std::vector<TruthRow>& truth) {
    std::vector<EpisodeSpan> out;
    for (const auto& r : truth) {
        if (r.episode < 0) continue;
        if (out.empty() || out.back().index != r.episode) out.push_back({r.episode, r.kind, r.frame, r.frame});
        out.back().last = r.frame;
    }
    return out;
}

void report_episodes(const Track& occ, const Track& clean, const std::vector<TruthRow>& truth, Report& rep) {
    rep.say("\nTrack continuity per episode\n");
    rep.say("%3s %-11s %6s %6s %6s %5s %8s %7s %10s\n", "ep", "kind", "first", "frames", "held", "lost", "max off", "pts off",
                "recovery");
    long held_n = 0, max_recovery = 0;
    const auto eps = episodes_of(truth);
    for (size_t k = 0; k < eps.size(); ++k) {
        const EpisodeSpan& e = eps[k];
        long lost = 0, moved = 0;
        double max_off = 0;
        bool held = true;
        for (long i = e.first; i <= e.last; ++i) {
            const TrackFrame* o = frame_at(occ, size_t(i));
            const TrackFrame* c = frame_at(clean, size_t(i));
            moved += !points_back(o, c);
            if (!face_present(o)) { ++lost; held = false; continue; }
            if (c) max_off = std::max(max_off, centre_offset(*o, *c));
        }
        held = held && max_off <= 0.25;
        const long end = k + 1 < eps.size() ? eps[k + 1].first : long(truth.size());
        long recovery = 0;
        while (e.last + 1 + recovery < end &&
               !points_back(frame_at(occ, size_t(e.last + 1 + recovery)), frame_at(clean, size_t(e.last + 1 + recovery))))
            ++recovery;
        const bool recovered = e.last + 1 + recovery < end;
        held_n += held;
        max_recovery = std::max(max_recovery, recovery);
        const std::string item = std::to_string(e.index) + ":" + e.kind;
        const long frames = e.last - e.first + 1;
        rep.add("episode", item, "held", held ? 1 : 0, frames);
        rep.add("episode", item, "frames_lost", double(lost), frames);
        rep.add("episode", item, "max_centre_offset", max_off, frames);
        rep.add("episode", item, "frames_points_off", double(moved), frames);
        rep.add("episode", item, "recovery_frames", recovered ? double(recovery) : std::nan(""), recovery);
        rep.say("%3d %-11s %6ld %6ld %6s %5ld %8.3f %7ld %10s\n", e.index, e.kind.c_str(), e.first, frames, held ? "yes" : "NO",
                    lost, max_off, moved, recovered ? std::to_string(recovery).c_str() : ("never (" + std::to_string(recovery) + ")").c_str());
    }
    rep.add("episodes", "all", "held", double(held_n), long(eps.size()));
    rep.add("episodes", "all", "max_recovery_frames", double(max_recovery), long(eps.size()));
    rep.say("held: %ld of %zu episodes; max recovery %ld frames\n", held_n, eps.size(), max_recovery);
}

void report_events(const Track& occ, const Track& clean, Report& rep) {
    std::vector<char> used(clean.head_events.size(), 0);
    long matched = 0;
    for (const auto& o : occ.head_events)
        for (size_t k = 0; k < clean.head_events.size(); ++k) {
            const auto& c = clean.head_events[k];
            if (used[k] || c.kind != o.kind || o.end_ms <= c.start_ms || c.end_ms <= o.start_ms) continue;
            used[k] = 1;
            ++matched;
            break;
        }
    const long nc = long(clean.head_events.size()), no = long(occ.head_events.size());
    rep.add("events", "head", "clean", double(nc), nc);
    rep.add("events", "head", "occluded", double(no), no);
    rep.add("events", "head", "matched", double(matched), nc);
    rep.say("\nHeadMovement events: clean %ld, occluded %ld, matched by kind and overlap %ld (missed %ld, extra %ld)\n",
                nc, no, matched, nc - matched, no - matched);
    // Each clean event, and for a missed one how much of it the occluded run could not trust
    // (its pose flagged, or no face): an event made under a hand cannot be seen; one missed on
    // trusted frames was lost by the event's own definition at its edge.
    if (nc > 0) rep.say("clean event       from s    to s  in the occluded video\n");
    for (size_t k = 0; k < clean.head_events.size(); ++k) {
        const auto& c = clean.head_events[k];
        long frames = 0, flagged = 0;
        for (const TrackFrame& f : occ.frames) {
            if (f.time_ms < c.start_ms || f.time_ms >= c.end_ms) continue;
            ++frames;
            flagged += !f.pose || f.pose_confidence < pose_trusted;
        }
        const std::string where = used[k] ? "matched"
                                          : "missed; its pose flagged on " + std::to_string(flagged) + " of " + std::to_string(frames) + " frames";
        rep.say("%-14s %9.2f %7.2f  %s\n", to_string(c.kind).c_str(), c.start_ms / 1000.0, c.end_ms / 1000.0, where.c_str());
    }
}

// The unfiltered pose of OCC against CLEAN's on the same frame, grouped by what the truth says
// is covered (occlusion_label of the regions at least half covered; "none" for the uncovered
// frames): how much a hand over each part moves the pose, and how often it is flagged.
void report_pose(const Track& occ, const Track& clean, const std::vector<TruthRow>& truth, Report& rep) {
    struct Tally {
        long n = 0, flagged = 0;
        double yaw = 0, pitch = 0, roll = 0;
    };
    std::map<std::string, Tally> by;
    for (size_t i = 0; i < truth.size(); ++i) {
        const TrackFrame *o = frame_at(occ, i), *c = frame_at(clean, i);
        if (!o || !c || !o->pose || !c->pose) continue;
        Visibility v{};
        for (int r = 0; r < kRegions; ++r) v[size_t(r)].visible = truth[i].cov[size_t(r)] >= 0.5 ? 0.0f : 1.0f;
        std::string label = occlusion_label(v);
        if (label.empty() && !truth[i].uncovered()) continue;  // partly covered: neither
        if (label.empty()) label = "none";
        Tally& t = by[label];
        ++t.n;
        t.flagged += o->pose_confidence < pose_trusted ? 1 : 0;
        t.yaw += std::fabs(o->pose->yaw - c->pose->yaw);
        t.pitch += std::fabs(o->pose->pitch - c->pose->pitch);
        t.roll += std::fabs(o->pose->roll - c->pose->roll);
    }
    rep.say("\nUnfiltered pose, occluded vs clean (mean absolute difference, degrees), by what is at least half covered\n");
    rep.say("%-22s %6s %7s %7s %7s %8s\n", "covered", "frames", "yaw", "pitch", "roll", "flagged");
    for (const auto& [label, t] : by) {
        const double n = double(std::max(1L, t.n));
        rep.say("%-22s %6ld %7.2f %7.2f %7.2f %8s\n", label.c_str(), t.n, t.yaw / n, t.pitch / n, t.roll / n,
                    pct(ratio(t.flagged, t.n)).c_str());
        rep.add("pose", label, "yaw_mad", t.yaw / n, t.n);
        rep.add("pose", label, "pitch_mad", t.pitch / n, t.n);
        rep.add("pose", label, "roll_mad", t.roll / n, t.n);
        rep.add("pose", label, "flagged", ratio(t.flagged, t.n), t.n);
    }
}

std::vector<double> read_turn_truth(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw UsageError("cannot read --turn-truth " + path);
    std::string line;
    if (!std::getline(in, line) || line != "frame,yaw,pitch,roll")
        throw UsageError(path + ": not a slface-synth track truth (expected the header 'frame,yaw,pitch,roll')");
    std::vector<double> yaw;
    for (long n = 2; std::getline(in, line); ++n) {
        if (line.empty()) continue;
        const auto c = split_csv(line);
        const std::string where = path + ":" + std::to_string(n);
        if (c.size() != 4) throw UsageError(where + ": expected 4 cells");
        if (long(parse_number(c[0], where)) != long(yaw.size())) throw UsageError(where + ": frame out of order");
        yaw.push_back(parse_number(c[1], where));
    }
    if (yaw.empty()) throw UsageError(path + ": no frames");
    return yaw;
}

struct TurnTally {
    long frames = 0, present = 0, signed_frames = 0, sign_right = 0, mae_frames = 0;
    double abs_err = 0;
};

void report_turns(const Track& track, const std::vector<double>& yaw, Report& rep) {
    const char* bins[] = {"0-30", "30-60", "60-75", "75-90", "all"};
    TurnTally t[5];
    for (size_t i = 0; i < yaw.size(); ++i) {
        const double a = std::fabs(yaw[i]);
        const int bin = a < 30 ? 0 : a < 60 ? 1 : a < 75 ? 2 : 3;
        const TrackFrame* f = frame_at(track, i);
        const bool present = face_present(f);
        const std::optional<HeadPose> pose = f ? (f->smoothed ? f->smoothed : f->pose) : std::nullopt;
        for (TurnTally* x : {&t[bin], &t[4]}) {
            ++x->frames;
            x->present += present;
            if (a >= 5) {
                ++x->signed_frames;
                x->sign_right += pose && (pose->yaw > 0) == (yaw[i] > 0) && pose->yaw != 0;
            }
            if (pose && (x != &t[4] || a <= 60)) {
                ++x->mae_frames;
                x->abs_err += std::fabs(pose->yaw - yaw[i]);
            }
        }
    }
    rep.say("\nFar turns (|true yaw| bins; MAE of 'all' within |true| <= 60)\n");
    rep.say("%-6s %7s %8s %8s %8s\n", "bin", "frames", "present", "sign", "MAE");
    for (int b = 0; b < 5; ++b) {
        const double mae = t[b].mae_frames ? t[b].abs_err / double(t[b].mae_frames) : std::nan("");
        rep.add("turn", bins[b], "present", ratio(t[b].present, t[b].frames), t[b].frames);
        rep.add("turn", bins[b], "sign_right", ratio(t[b].sign_right, t[b].signed_frames), t[b].signed_frames);
        rep.add("turn", bins[b], "yaw_mae", mae, t[b].mae_frames);
        rep.say("%-6s %7ld %8s %8s %8s\n", bins[b], t[b].frames, pct(ratio(t[b].present, t[b].frames)).c_str(),
                    pct(ratio(t[b].sign_right, t[b].signed_frames)).c_str(), num(mae).c_str());
    }
}

Track analyse(VideoAnalyzer& analyzer, const std::string& path) {
    std::fprintf(stderr, "analysing %s\n", path.c_str());
    return analyzer.analyze(path);
}

/// Every figure of CLEAN and OCC against the truth (and the labels, when given).
void evaluate(const Track& occ, const Track& clean, const std::vector<TruthRow>& truth, const Labels* labels, Report& rep) {
    report_covered(occ, clean, truth, rep);
    report_unknown(occ, truth, rep);
    if (labels) report_mcc(occ, clean, truth, *labels, rep);
    report_episodes(occ, clean, truth, rep);
    report_events(occ, clean, rep);
    report_pose(occ, clean, truth, rep);
}

/// The figures the targets are about, as `rep` has them (this run's check interval),
/// and their range over this run and the runs with the other check intervals.
void report_schedules(const std::vector<std::pair<int, Report>>& others, int base_interval, Report& rep) {
    const auto wanted = [](const std::string& key) {
        for (const char* k : {"covered,", "false_alarm,", "unknown,", "mcc,", "episodes,all,held", "events,head,"})
            if (key.rfind(k, 0) == 0) return key.find("truth_no_visibility") == std::string::npos;
        return false;
    };
    std::string intervals;
    for (const auto& [k, r] : others) intervals += (intervals.empty() ? "" : ",") + std::to_string(k);
    rep.say("\nThe same figures with the tracker's check interval %s (both videos analysed again with each;\n"
            "the one above is %d): how much of each the schedule alone moves\n",
            intervals.c_str(), base_interval);
    rep.say("%-44s %9s %9s %9s\n", "figure (rates as fractions)", "this run", "min", "max");
    const auto figures = rep.figures;  // a copy: `rep` grows below
    for (const auto& [key, value] : figures) {
        if (!wanted(key)) continue;
        double lo = value, hi = value;
        for (const auto& [k, r] : others)
            for (const auto& [key2, v] : r.figures)
                if (key2 == key) {
                    // NaN (n/a) anywhere makes the range n/a
                    lo = std::isfinite(v) && std::isfinite(lo) ? std::min(lo, v) : NAN;
                    hi = std::isfinite(v) && std::isfinite(hi) ? std::max(hi, v) : NAN;
                }
        std::string item = key;  // SECTION:ITEM:METRIC
        std::replace(item.begin(), item.end(), ',', ':');
        rep.add("schedules", item, "min", lo, long(others.size()) + 1);
        rep.add("schedules", item, "max", hi, long(others.size()) + 1);
        const bool signed_value = key.find(",delta") != std::string::npos;
        rep.say("%-44s %9s %9s %9s\n", key.c_str(), num(value, signed_value).c_str(), num(lo, signed_value).c_str(),
                num(hi, signed_value).c_str());
    }
}

/// --schedules: the other check intervals (default 6, 7, 9, 10; none for "none").
std::vector<int> schedule_intervals(const std::optional<std::string>& list) {
    if (!list) return {6, 7, 9, 10};
    std::vector<int> intervals;
    if (*list == "none") return intervals;
    // Digits only, every item (getline drops a last empty one: "7," is refused here).
    if (list->empty() || list->back() == ',')
        throw UsageError("--schedules: '" + *list + "' ends without an interval (a list: 6,7,9,10; or none)");
    std::stringstream in(*list);
    std::string item;
    while (std::getline(in, item, ',')) {
        const bool digits =
            !item.empty() && item.size() <= 4 && std::all_of(item.begin(), item.end(), [](char c) { return c >= '0' && c <= '9'; });
        const long k = digits ? std::stol(item) : 0;
        if (k < 1 || k > 1000)
            throw UsageError("--schedules: '" + item + "' is not a check interval of 1..1000 frames (a list: 6,7,9,10; or none)");
        intervals.push_back(int(k));
    }
    return intervals;
}

/// CLEAN and OCC analysed with `options` and evaluated against the truth (and the labels), then
/// again with each of the other check intervals for the schedules table.
void evaluate_occlusion(const std::string& clean_path, const std::string& occ_path, const AnalyzerOptions& options,
                        const std::vector<TruthRow>& truth, const Labels* labels, const std::vector<int>& intervals, Report& rep) {
    AnalyzerOptions o = options;
    o.max_frames = long(truth.size());  // the frames the truth describes (CLEAN may be the longer original)
    VideoAnalyzer analyzer(o);
    const Track clean = analyse(analyzer, clean_path);
    const Track occ = analyse(analyzer, occ_path);
    if (occ.frames.size() != truth.size())
        std::fprintf(stderr, "note: %s has %zu frames, the truth %zu\n", occ_path.c_str(), occ.frames.size(), truth.size());
    evaluate(occ, clean, truth, labels, rep);
    std::vector<std::pair<int, Report>> others;
    for (const int k : intervals) {
        AnalyzerOptions ok = o;
        ok.tracker.verify_interval = k;
        VideoAnalyzer other(ok);
        std::fprintf(stderr, "check interval %d: ", k);
        const Track clean_k = analyse(other, clean_path);
        std::fprintf(stderr, "check interval %d: ", k);
        const Track occ_k = analyse(other, occ_path);
        Report r;
        r.print = false;
        evaluate(occ_k, clean_k, truth, labels, r);
        others.emplace_back(k, std::move(r));
    }
    if (!others.empty()) report_schedules(others, o.tracker.verify_interval, rep);
}

}  // namespace

int cmd_eval_occlusion(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--clean", "--occluded", "--truth", "--labels", "--schedules", "--verify-interval", "--csv", "--max-frames",
                     "--turn-video", "--turn-truth"},
                    {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << occlusion_help;
        return 0;
    }
    if (!args.positionals().empty()) throw UsageError("unexpected argument '" + args.positionals().front() + "' (see --help)");
    const bool occlusion = args.value("--clean") || args.value("--occluded") || args.value("--truth");
    const bool turns = args.value("--turn-video") || args.value("--turn-truth");
    if (!occlusion && !turns) throw UsageError("give --clean, --occluded and --truth, or --turn-video and --turn-truth (see --help)");
    if (occlusion && !(args.value("--clean") && args.value("--occluded") && args.value("--truth")))
        throw UsageError("--clean, --occluded and --truth go together");
    if (turns && !(args.value("--turn-video") && args.value("--turn-truth")))
        throw UsageError("--turn-video and --turn-truth go together");
    if (args.value("--labels") && !occlusion) throw UsageError("--labels needs --clean, --occluded and --truth");
    if (args.value("--schedules") && !occlusion) throw UsageError("--schedules needs --clean, --occluded and --truth");
    const std::vector<int> intervals = schedule_intervals(args.value("--schedules"));
    AnalyzerOptions options;
    options.max_frames = args.integer("--max-frames", 0, 0, 1L << 40);
    // The analyses' check interval (the schedules' runs replace it with theirs).
    options.tracker.verify_interval = int(args.integer("--verify-interval", options.tracker.verify_interval, 1, 1000));
    // Read every input before the long analysis, so that a mistake is reported at once.
    std::vector<TruthRow> truth;
    Labels labels;
    if (occlusion) truth = read_truth(*args.value("--truth"), options.max_frames);
    if (args.value("--labels")) labels = read_labels(*args.value("--labels"), truth.size());
    std::vector<double> yaw;
    if (turns) yaw = read_turn_truth(*args.value("--turn-truth"));
    if (turns && options.max_frames > 0 && long(yaw.size()) > options.max_frames) yaw.resize(size_t(options.max_frames));
    Report rep;
    if (occlusion)
        evaluate_occlusion(*args.value("--clean"), *args.value("--occluded"), options, truth,
                           args.value("--labels") ? &labels : nullptr, intervals, rep);
    if (turns) {
        AnalyzerOptions o = options;
        o.max_frames = long(yaw.size());
        VideoAnalyzer analyzer(o);
        report_turns(analyse(analyzer, *args.value("--turn-video")), yaw, rep);
    }
    if (const auto out = args.value("--csv")) {
        std::ofstream o(*out, std::ios::binary);
        o << rep.csv;
        if (!o) throw Error(ErrorCode::io, "cannot write " + *out);
        std::printf("\nwritten %s\n", out->c_str());
    }
    return 0;
}

}  // namespace slface::cli
