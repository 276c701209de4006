// slface train-states / eval-states: the facial-state classifiers (paper 4.2-4.3) trained from
// ELAN tiers of hand-labelled videos, and their leave-one-video-out MCC (paper Figure 4).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "../src/core/csv_text.hpp"
#include "args.hpp"
#include "slface/io/eaf.hpp"
#include "slface/views/plot.hpp"
#include "slface/states/state_classifier.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {

const char* train_help =
    "usage: slface train-states --video V --eaf A.eaf [--video V2 --eaf A2.eaf ...] -o DIR [options]\n"
    "\n"
    "Trains one classifier per facial element (eyebrow, eye, vertical and horizontal mouth,\n"
    "paper Table 4) from the state tiers of hand-annotated ELAN files, and writes the model set\n"
    "DIR/states.txt, which `slface annotate --states DIR/states.txt` (or --models DIR) uses.\n"
    "Each --video is paired with the --eaf at the same position. Every frame of a video is\n"
    "analysed (face, 68 dlib points, the 22 points, the geometric features of equations 9-20,\n"
    "the per-video baseline); a frame is a training sample of an element when the element's\n"
    "tier has an annotation at the frame's middle.\n"
    "\n"
    "  -o, --output DIR          folder for states.txt (created; refuses an existing states.txt\n"
    "                            unless --force)\n"
    "  --labels SET              progressive (down/neutral/raised, closed/squint/open/wide,\n"
    "                            ...) or absolute (two states each) for every element (default:\n"
    "                            eye absolute, the others progressive)\n"
    "  --element-labels ELEMENT=SET  the state set of one element (e.g. eyebrow=absolute)\n"
    "  --classifier KIND         nb or svm for every element (default: per element, see below)\n"
    "  --eyebrow KIND, --eye KIND, --mouth-v KIND, --mouth-h KIND\n"
    "                            the classifier of one element (defaults: nb, nb, nb, svm; the\n"
    "                            SVM without probabilities, its classes balanced)\n"
    "  --landmarks METHOD        the 22 points: ensemble (default), lem or dlib\n"
    "  --baseline B              per-video scaling of the size features: first (the paper: the\n"
    "                            mean of the first 5 frames), first:N, median (the median over\n"
    "                            the whole video, default), median:N (over the first N frames)\n"
    "                            or none\n"
    "  --scale-eyes              also divide the eye openness by its baseline (beyond the paper)\n"
    "  --no-scale-mouth          do not divide the lip heights and mouth aspect by their\n"
    "                            baseline (the default does; --scale-mouth changes nothing)\n"
    "  --pca ELEMENT=N           PCA dimensions of an element (defaults: eyebrow 4, eye 2,\n"
    "                            mouth_v 4, mouth_h 3)\n"
    "  --median N                median filter length in frames, saved with the models\n"
    "                            (default 5; 0 or 1: none)\n"
    "  --tier ELEMENT=NAME       the tier of an element (eyebrow, eye, mouth_v, mouth_h;\n"
    "                            defaults Eyebrows, Eyes, MouthVertical, MouthHorizontal)\n"
    "  --max-frames N            analyse only the first N frames of each video\n"
    "  --force                   replace an existing DIR/states.txt\n"
    "  --quiet                   no progress on stderr\n"
    "\n"
    "The defaults are the shipped recipe: models/states.txt is `slface train-states` on the two\n"
    "annotated videos with no other option (scripts/states.sh train; docs/STATES.md says why).\n";

const char* eval_help =
    "usage: slface eval-states --video V --eaf A.eaf --video V2 --eaf A2.eaf [...] [options]\n"
    "\n"
    "Leave-one-video-out evaluation of the facial-state classifiers (paper 4.3, Figure 4): for\n"
    "each video, the classifiers are trained on the other videos' annotations and tested on its\n"
    "own, after the 5-frame median filter; the score is the multiclass MCC (Gorodkin's R_K;\n"
    "binary MCC for two states) over the frames both the annotation and the estimate label.\n"
    "Rows: every element x classifier (nb, svm) x landmarks (lem, dlib, and ensemble) x label set\n"
    "(progressive, absolute); columns: the MCC of each held-out video and their mean. The other\n"
    "settings are train-states' defaults (the shipped recipe) unless given.\n"
    "\n"
    "  --landmarks LIST          comma-separated methods (default lem,dlib,ensemble)\n"
    "  --classifiers LIST        default nb,svm\n"
    "  --label-sets LIST         default progressive,absolute\n"
    "  --baseline B              as in train-states (default median)\n"
    "  --scale-eyes, --no-scale-mouth  as in train-states\n"
    "  --pca ELEMENT=N           as in train-states (defaults eyebrow 4, eye 2, mouth_v 4,\n"
    "                            mouth_h 3)\n"
    "  --median N                median filter length in frames (default 5; 1 = none)\n"
    "  --tier ELEMENT=NAME       as in train-states\n"
    "  --plot OUT.png            box-and-whisker plot of the MCCs per row (Figure 4)\n"
    "  --csv OUT.csv             the table as CSV\n"
    "  --max-frames N            analyse only the first N frames of each video\n"
    "  --force                   replace existing output files\n"
    "  --quiet                   no progress on stderr\n";

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, sep))
        if (!item.empty()) out.push_back(item);
    return out;
}

BaselineOptions parse_baseline(const std::string& text) {
    const auto colon = text.find(':');
    const std::string kind = text.substr(0, colon);
    long n = -1;
    if (colon != std::string::npos) {
        try {
            std::size_t used = 0;
            n = std::stol(text.substr(colon + 1), &used);
            if (used != text.size() - colon - 1) n = -2;
        } catch (const std::exception&) {
            n = -2;
        }
        if (n < 0) throw UsageError("--baseline: '" + text + "': N must be a whole number >= 0");
    }
    BaselineOptions o;
    if (kind == "first") {
        o.method = BaselineMethod::first_frames_mean;
        o.frames = n < 0 ? 5 : int(n);
        if (o.frames < 1) throw UsageError("--baseline first:N needs N >= 1");
    } else if (kind == "median") {
        o.method = BaselineMethod::median;
        o.frames = n < 0 ? 0 : int(n);
    } else if (kind == "none") {
        o.method = BaselineMethod::none;
    } else {
        throw UsageError("--baseline: '" + text + "' is not first, first:N, median, median:N or none");
    }
    return o;
}

std::string baseline_text(const BaselineOptions& o) {
    const std::string eyes = std::string(o.scale_eyes ? " +eyes" : "") + (o.scale_mouth ? " +mouth" : "");
    switch (o.method) {
        case BaselineMethod::none: return "none";
        case BaselineMethod::first_frames_mean: return "first:" + std::to_string(o.frames) + eyes;
        case BaselineMethod::median: return (o.frames == 0 ? "median" : "median:" + std::to_string(o.frames)) + eyes;
    }
    return "?";
}

FacialElement parse_element_arg(const std::string& name) {
    if (name == "eyebrow" || name == "eyebrows") return FacialElement::eyebrow;
    if (name == "eye" || name == "eyes") return FacialElement::eye;
    if (name == "mouth_v" || name == "mouth-v" || name == "vertical_mouth") return FacialElement::vertical_mouth;
    if (name == "mouth_h" || name == "mouth-h" || name == "horizontal_mouth") return FacialElement::horizontal_mouth;
    throw UsageError("unknown facial element '" + name + "' (eyebrow, eye, mouth_v, mouth_h)");
}


struct Inputs {
    std::vector<std::pair<std::string, std::string>> pairs;  // video, eaf
    FacialStateLabelOptions tiers;
    long max_frames = 0;
    bool progress = true;
};

Inputs parse_inputs(const Args& args) {
    Inputs in;
    const auto videos = args.values("--video");
    const auto eafs = args.values("--eaf");
    if (videos.empty()) throw UsageError("at least one --video V --eaf A.eaf pair is required (see --help)");
    if (videos.size() != eafs.size())
        throw UsageError("every --video needs its --eaf (" + std::to_string(videos.size()) + " videos, " +
                         std::to_string(eafs.size()) + " .eaf files)");
    for (std::size_t i = 0; i < videos.size(); ++i) in.pairs.emplace_back(videos[i], eafs[i]);
    for (const std::string& t : args.values("--tier")) {
        const auto eq = t.find('=');
        if (eq == std::string::npos || eq + 1 >= t.size()) throw UsageError("--tier: expected ELEMENT=NAME, got '" + t + "'");
        in.tiers.tiers[std::size_t(parse_element_arg(t.substr(0, eq)))] = t.substr(eq + 1);
    }
    in.max_frames = args.integer("--max-frames", 0, 0, 1L << 40);
    in.progress = !args.flag("--quiet");
    return in;
}

// The analysis of training videos: the given landmark method, no states (they are being made).
AnalyzerOptions analyzer_options(const Args& args, const Inputs& in, const std::string& method) {
    AnalyzerOptions options;
    options.landmark_method = method;
    options.state_models = "none";
    options.max_frames = in.max_frames;
    options.models_dir = args.value_or("--models", "");
    options.shape_predictor_path = args.value_or("--shape-predictor", "");
    return options;
}

// Checks every input before any long analysis: files readable, tiers present.
std::vector<EafContents> check_inputs(const Inputs& in) {
    std::vector<EafContents> eafs;
    for (const auto& [video, eaf] : in.pairs) {
        probe_video(video);
        eafs.push_back(read_eaf(eaf));
        bool any = false;
        for (const auto& name : in.tiers.tiers) any = any || eafs.back().tier(name) != nullptr;
        if (!any)
            throw Error(ErrorCode::invalid_argument,
                        eaf + ": none of the state tiers (" + in.tiers.tiers[0] + ", " + in.tiers.tiers[1] + ", " +
                            in.tiers.tiers[2] + ", " + in.tiers.tiers[3] + ") is in the file (see --tier)");
    }
    return eafs;
}

// One annotated video analysed with one landmark method: per frame its features (before the
// baseline) and its progressive labels.
LabelledSequence analyse(VideoAnalyzer& analyzer, const std::string& video, const EafContents& eaf, const Inputs& in, const std::string& what) {
    LabelledSequence out;
    std::vector<double> times;
    double last_shown = -1e9;
    ProgressCallback progress;
    if (in.progress) {
        progress = [&](const Progress& p) {
            if (p.time_ms - last_shown < 5000.0 && !(p.frames_total > 0 && p.frames_done >= p.frames_total)) return true;
            last_shown = p.time_ms;
            std::fprintf(stderr, "%s (%s): frame %lld/%lld\n", video.c_str(), what.c_str(), (long long)p.frames_done,
                         (long long)p.frames_total);
            return true;
        };
    }
    const VideoInfo info = analyzer.run(
        video,
        [&](const FrameResult& f) {
            times.push_back(f.time_ms);
            out.features.push_back(f.face && f.face->fitted ? std::optional<FacialFeatures>(f.face->features) : std::nullopt);
        },
        progress);
    FacialStateLabelOptions opts = in.tiers;
    if (info.fps > 0 && !times.empty()) opts.last_frame_end_ms = times.back() + 1000.0 / info.fps;
    const FacialStateLabels labels = facial_state_labels(eaf, times, opts);
    for (int e = 0; e < facial_element_count; ++e)
        for (const auto& l : labels.labels[std::size_t(e)]) out.truth[std::size_t(e)].push_back(l.value_or(unknown_state));
    out.truth_labels = LabelSet::progressive;
    return out;
}

// --pca ELEMENT=N: PCA dimensions per element (0 = the recipe's).
std::array<int, facial_element_count> parse_pca(const Args& args) {
    std::array<int, facial_element_count> dims{};
    for (const std::string& t : args.values("--pca")) {
        const auto eq = t.find('=');
        if (eq == std::string::npos) throw UsageError("--pca: expected ELEMENT=N, got '" + t + "'");
        const FacialElement e = parse_element_arg(t.substr(0, eq));
        int n = 0;
        try {
            n = std::stoi(t.substr(eq + 1));
        } catch (const std::exception&) {
            n = -1;
        }
        const int features = int(element_feature_indices(e).size());
        if (n < 1 || n > features)
            throw UsageError("--pca: " + t + ": N must be 1.." + std::to_string(features) + " for " + element_name(e));
        dims[std::size_t(e)] = n;
    }
    return dims;
}

// The recipe's options of `element` with a classifier, label set and PCA size (0: the recipe's).
ElementModelOptions element_options(FacialElement element, ClassifierKind kind, LabelSet labels, int pca) {
    ElementModelOptions o = default_element_options(element);
    o.classifier = kind;
    o.labels = labels;
    if (pca > 0) o.pca_components = pca;
    return o;
}

// --baseline, --scale-eyes, --no-scale-mouth (default: the recipe's).
BaselineOptions baseline_options(const Args& args) {
    BaselineOptions b = parse_baseline(args.value_or("--baseline", "median"));
    b.scale_eyes = args.flag("--scale-eyes");
    b.scale_mouth = !args.flag("--no-scale-mouth");
    return b;
}

ClassifierKind parse_kind(const std::string& s) {
    const auto k = parse_classifier(s);
    if (!k) throw UsageError("unknown classifier '" + s + "' (nb or svm)");
    return *k;
}

std::string fmt(double v, int decimals = 3) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}


// One row of eval-states: printed, and returned as a CSV line; `values` gets its MCCs.
std::string report_row(FacialElement element, LabelSet labels, ClassifierKind kind, const std::string& method,
                       const std::vector<GroupEvaluation>& result, const Inputs& in, std::vector<double>& values) {
    std::string row =
        std::string(element_name(element)) + "," + label_set_name(labels) + "," + classifier_name(kind) + "," + method;
    std::printf("%-17s %-11s %-4s %-9s", element_name(element), label_set_name(labels), classifier_name(kind), method.c_str());
    for (std::size_t v = 0; v < in.pairs.size(); ++v) {
        const auto it = std::find_if(result.begin(), result.end(), [&](const GroupEvaluation& g) { return g.group == int(v); });
        if (it != result.end() && it->mcc) {
            values.push_back(*it->mcc);
            row += "," + fmt(*it->mcc);
            std::printf(" %6s (%5ld)", fmt(*it->mcc).c_str(), it->frames);
        } else {
            row += ",";
            std::printf(" %14s", "n/a");
        }
    }
    double mean = 0.0;
    for (double x : values) mean += x;
    if (!values.empty()) mean /= double(values.size());
    row += "," + (values.empty() ? std::string() : fmt(mean));
    std::printf(" %7s\n", values.empty() ? "n/a" : fmt(mean).c_str());
    for (const auto& g : result)
        if (!g.mcc && !g.note.empty())
            std::fprintf(stderr, "  %s, held out %s: %s\n", element_name(element), in.pairs[std::size_t(g.group)].first.c_str(),
                         g.note.c_str());
    return row;
}

// `text` into `path` through a temporary file beside it.
void write_text(const std::string& path, const std::string& text) {
    const std::string tmp = path + ".tmp";
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw Error(ErrorCode::io, path + ": cannot write");
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) throw Error(ErrorCode::io, path + ": cannot write");
    std::filesystem::rename(tmp, path);
}

// The training options of the command line: the library's defaults (the shipped recipe)
// changed by what is given.
StateTrainingOptions training_options(const Args& args) {
    StateTrainingOptions o;
    if (const auto labels = args.value("--labels")) {
        const auto set = parse_label_set(*labels);
        if (!set) throw UsageError("--labels: '" + *labels + "' is not progressive or absolute");
        for (auto& e : o.elements) e->labels = *set;
    }
    for (const std::string& t : args.values("--element-labels")) {
        const auto eq = t.find('=');
        const auto set = eq == std::string::npos ? std::nullopt : parse_label_set(t.substr(eq + 1));
        if (!set) throw UsageError("--element-labels: expected ELEMENT=progressive|absolute, got '" + t + "'");
        o.elements[std::size_t(parse_element_arg(t.substr(0, eq)))]->labels = *set;
    }
    if (const auto k = args.value("--classifier"))
        for (auto& e : o.elements) e->classifier = parse_kind(*k);
    const char* per_element[] = {"--eyebrow", "--eye", "--mouth-v", "--mouth-h"};
    for (int e = 0; e < facial_element_count; ++e)
        if (const auto k = args.value(per_element[e])) o.elements[std::size_t(e)]->classifier = parse_kind(*k);
    const auto pca = parse_pca(args);
    for (int e = 0; e < facial_element_count; ++e)
        if (pca[std::size_t(e)] > 0) o.elements[std::size_t(e)]->pca_components = pca[std::size_t(e)];
    o.baseline = baseline_options(args);
    o.median_window = int(args.integer("--median", 5, 0, 999));
    if (o.median_window > 1 && o.median_window % 2 == 0) throw UsageError("--median: the filter length must be odd");
    return o;
}

// One line per element: what was trained on how many frames of each state, or why not.
void print_report(const StateTrainingOptions& options, const StateTrainingReport& report) {
    for (int e = 0; e < facial_element_count; ++e) {
        const auto element = FacialElement(e);
        const ElementTrainingReport& r = report[std::size_t(e)];
        std::string dist;
        for (std::size_t s = 0; s < r.state_frames.size(); ++s)
            if (r.state_frames[s] > 0)
                dist += std::string(dist.empty() ? "" : ", ") + state_name(element, *r.labels, int(s)) + " " +
                        std::to_string(r.state_frames[s]);
        if (!r.trained)
            std::printf("%-16s skipped: %ld labelled frames (%s); needs at least two states\n", element_name(element), r.frames,
                        dist.empty() ? "none" : dist.c_str());
        else
            std::printf("%-16s %s, %s states, on %ld frames (%s)\n", element_name(element),
                        classifier_name(options.elements[std::size_t(e)]->classifier), label_set_name(*r.labels), r.frames,
                        dist.c_str());
    }
}

}  // namespace

int cmd_train_states(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--video", "--eaf", "--output", "--labels", "--classifier", "--eyebrow", "--eye", "--mouth-v", "--mouth-h",
                     "--landmarks", "--baseline", "--tier", "--max-frames", "--models", "--shape-predictor", "--pca",
                     "--element-labels", "--median"},
                    {"--force", "--quiet", "--help", "--scale-eyes", "--scale-mouth", "--no-scale-mouth"},
                    {{"-o", "--output"}, {"-h", "--help"}, {"-q", "--quiet"}});
    if (args.flag("--help")) {
        std::cout << train_help;
        return 0;
    }
    if (!args.positionals().empty()) throw UsageError("unexpected argument '" + args.positionals().front() + "' (see --help)");
    const Inputs in = parse_inputs(args);
    const auto out_dir = args.value("--output");
    if (!out_dir) throw UsageError("-o DIR is required");
    const StateTrainingOptions options = training_options(args);
    const std::string method = args.value_or("--landmarks", "ensemble");
    parse_landmark_method(method);

    const std::filesystem::path model_path = std::filesystem::path(*out_dir) / "states.txt";
    std::error_code ec;
    if (std::filesystem::exists(model_path, ec) && !args.flag("--force"))
        throw Error(ErrorCode::exists, model_path.string() + ": file exists (use --force to overwrite)");
    const std::vector<EafContents> eafs = check_inputs(in);

    VideoAnalyzer analyzer(analyzer_options(args, in, method));
    std::vector<LabelledSequence> videos;
    for (std::size_t i = 0; i < in.pairs.size(); ++i) videos.push_back(analyse(analyzer, in.pairs[i].first, eafs[i], in, method));
    StateTrainingReport report;
    const StateClassifier classifier = StateClassifier::train(videos, options, &report);
    print_report(options, report);
    std::filesystem::create_directories(*out_dir, ec);
    if (!std::filesystem::is_directory(*out_dir)) throw Error(ErrorCode::io, *out_dir + ": cannot create the folder");
    classifier.save(model_path.string());
    std::printf("wrote %s (landmarks %s, baseline %s)\n", model_path.string().c_str(), method.c_str(),
                baseline_text(options.baseline).c_str());
    return 0;
}

int cmd_eval_states(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--video", "--eaf", "--landmarks", "--classifiers", "--label-sets", "--baseline", "--median", "--tier",
                     "--plot", "--csv", "--max-frames", "--models", "--shape-predictor", "--pca"},
                    {"--force", "--quiet", "--help", "--scale-eyes", "--scale-mouth", "--no-scale-mouth"},
                    {{"-h", "--help"}, {"-q", "--quiet"}});
    if (args.flag("--help")) {
        std::cout << eval_help;
        return 0;
    }
    if (!args.positionals().empty()) throw UsageError("unexpected argument '" + args.positionals().front() + "' (see --help)");
    const Inputs in = parse_inputs(args);
    if (in.pairs.size() < 2) throw UsageError("leave-one-video-out needs at least two --video/--eaf pairs");
    std::vector<std::string> methods = split(args.value_or("--landmarks", "lem,dlib,ensemble"), ',');
    for (const auto& m : methods) parse_landmark_method(m);
    std::vector<ClassifierKind> kinds;
    for (const auto& k : split(args.value_or("--classifiers", "nb,svm"), ',')) kinds.push_back(parse_kind(k));
    std::vector<LabelSet> sets;
    for (const auto& s : split(args.value_or("--label-sets", "progressive,absolute"), ',')) {
        const auto l = parse_label_set(s);
        if (!l) throw UsageError("--label-sets: '" + s + "' is not progressive or absolute");
        sets.push_back(*l);
    }
    if (methods.empty() || kinds.empty() || sets.empty()) throw UsageError("empty --landmarks, --classifiers or --label-sets");
    const BaselineOptions baseline = baseline_options(args);
    const auto pca = parse_pca(args);
    const int median = int(args.integer("--median", 5, 0, 999));
    if (median > 1 && median % 2 == 0) throw UsageError("--median: the filter length must be odd");
    const auto plot = args.value("--plot");
    const auto csv = args.value("--csv");
    const bool force = args.flag("--force");
    std::error_code ec;
    for (const auto& p : {plot, csv})
        if (p && std::filesystem::exists(*p, ec) && !force)
            throw Error(ErrorCode::exists, *p + ": file exists (use --force to overwrite)");
    const std::vector<EafContents> eafs = check_inputs(in);

    // Analyse each video once per landmark method.
    std::map<std::string, std::vector<LabelledSequence>> analysed;
    for (const auto& method : methods) {
        VideoAnalyzer analyzer(analyzer_options(args, in, method));
        for (std::size_t i = 0; i < in.pairs.size(); ++i)
            analysed[method].push_back(analyse(analyzer, in.pairs[i].first, eafs[i], in, method));
    }

    std::string header = "element,labels,classifier,landmarks";
    for (const auto& [video, eaf] : in.pairs) header += "," + detail::csv_field(std::filesystem::path(video).stem().string());
    header += ",mean";
    std::vector<std::string> rows;
    std::vector<BoxGroup> boxes;
    std::printf("leave-one-video-out MCC (median filter %d, baseline %s); frames: held-out frames with a label\n", median,
                baseline_text(baseline).c_str());
    std::printf("%-17s %-11s %-4s %-9s", "element", "labels", "clf", "landmarks");
    for (const auto& [video, eaf] : in.pairs) std::printf(" %14s", std::filesystem::path(video).stem().string().substr(0, 14).c_str());
    std::printf(" %7s\n", "mean");
    for (int e = 0; e < facial_element_count; ++e) {
        const auto element = FacialElement(e);
        for (LabelSet set : sets)
            for (ClassifierKind kind : kinds)
                for (const auto& method : methods) {
                    const auto samples = training_samples(analysed[method], element, set, baseline);
                    const auto result =
                        leave_one_group_out(samples, element, element_options(element, kind, set, pca[std::size_t(e)]), median);
                    boxes.push_back({std::string(element_name(element)) + " " + (set == LabelSet::absolute ? "2st" : "prog") +
                                         " " + classifier_name(kind) + " " + method,
                                     {}});
                    rows.push_back(report_row(element, set, kind, method, result, in, boxes.back().values));
                }
    }
    if (csv) {
        std::string text = header + "\n";
        for (const auto& r : rows) text += r + "\n";
        write_text(*csv, text);
        std::printf("wrote %s\n", csv->c_str());
    }
    if (plot) {
        BoxPlotOptions o;
        o.title = "Leave-one-video-out MCC per held-out video";
        o.group_width = 64;
        write_boxplot_png(boxes, *plot, o, force);
        std::printf("wrote %s\n", plot->c_str());
    }
    return 0;
}

}  // namespace slface::cli
