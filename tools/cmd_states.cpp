// slface train-states / eval-states: the facial-state classifiers (paper 4.2-4.3) trained from
// ELAN tiers of hand-labelled videos, and their leave-one-video-out MCC (paper Figure 4).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "args.hpp"
#include "slface/io/eaf.hpp"
#include "slface/views/plot.hpp"
#include "slface/states/states.hpp"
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
    "  --labels SET              progressive (default: down/neutral/raised, closed/squint/open/\n"
    "                            wide, ...) or absolute (two states each)\n"
    "  --element-labels ELEMENT=SET  the state set of one element (e.g. eye=absolute)\n"
    "  --classifier KIND         nb or svm for every element (default: per element, see below)\n"
    "  --eyebrow KIND, --eye KIND, --mouth-v KIND, --mouth-h KIND\n"
    "                            the classifier of one element (defaults: nb, nb, nb, svm)\n"
    "  --landmarks METHOD        the 22 points: ensemble (default), lem or dlib\n"
    "  --baseline B              per-video scaling of the size features: first (the paper: the\n"
    "                            mean of the first 5 frames), first:N, median (the median over\n"
    "                            the whole video, default), median:N (over the first N frames)\n"
    "                            or none\n"
    "  --scale-eyes              also divide the eye openness by its baseline (beyond the paper)\n"
    "  --scale-mouth             also divide the lip heights and mouth aspect by their baseline\n"
    "  --pca ELEMENT=N           PCA dimensions of an element (default: the paper's eyebrow 4,\n"
    "                            eye 2, mouth_v 1, mouth_h 3)\n"
    "  --tier ELEMENT=NAME       the tier of an element (eyebrow, eye, mouth_v, mouth_h;\n"
    "                            defaults Eyebrows, Eyes, MouthVertical, MouthHorizontal)\n"
    "  --max-frames N            analyse only the first N frames of each video\n"
    "  --force                   replace an existing DIR/states.txt\n"
    "  --quiet                   no progress on stderr\n"
    "\n"
    "The shipped models/states.txt were made by scripts/states.sh train: --baseline median\n"
    "--scale-mouth --pca mouth_v=4 --element-labels eye=absolute (docs/RESULTS.md says why).\n";

const char* eval_help =
    "usage: slface eval-states --video V --eaf A.eaf --video V2 --eaf A2.eaf [...] [options]\n"
    "\n"
    "Leave-one-video-out evaluation of the facial-state classifiers (paper 4.3, Figure 4): for\n"
    "each video, the classifiers are trained on the other videos' annotations and tested on its\n"
    "own, after the 5-frame median filter; the score is the multiclass MCC (Gorodkin's R_K;\n"
    "binary MCC for two states) over the frames both the annotation and the estimate label.\n"
    "Rows: every element x classifier (nb, svm) x landmarks (lem, dlib, and ensemble) x label set\n"
    "(progressive, absolute); columns: the MCC of each held-out video and their mean.\n"
    "\n"
    "  --landmarks LIST          comma-separated methods (default lem,dlib,ensemble)\n"
    "  --classifiers LIST        default nb,svm\n"
    "  --label-sets LIST         default progressive,absolute\n"
    "  --baseline B              as in train-states (default median)\n"
    "  --scale-eyes, --scale-mouth  as in train-states\n"
    "  --pca ELEMENT=N           as in train-states\n"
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

// One annotated video, analysed with one landmark method: per frame its features (before the
// baseline) and its progressive labels.
struct LabelledVideo {
    std::string video, eaf;
    std::vector<std::optional<FacialFeatures>> features;
    FacialStateLabels labels;
};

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

LabelledVideo analyse(VideoAnalyzer& analyzer, const std::string& video, const std::string& eaf_path,
                      const EafContents& eaf, const Inputs& in, const std::string& what) {
    LabelledVideo out;
    out.video = video;
    out.eaf = eaf_path;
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
            out.features.push_back(f.face ? std::optional<FacialFeatures>(f.face->features) : std::nullopt);
        },
        progress);
    FacialStateLabelOptions opts = in.tiers;
    if (info.fps > 0 && !times.empty()) opts.last_frame_end_ms = times.back() + 1000.0 / info.fps;
    out.labels = facial_state_labels(eaf, times, opts);
    return out;
}

// The samples of one element from one analysed video, in `labels`, after `baseline`.
void add_samples(std::vector<StateSample>& samples, const LabelledVideo& v, FacialElement element, LabelSet labels,
                 const BaselineOptions& baseline_options, int group) {
    std::vector<FacialFeatures> measured;
    for (const auto& f : v.features)
        if (f) measured.push_back(*f);
    const FeatureBaseline baseline = FeatureBaseline::compute(measured, baseline_options);
    const auto& truth = v.labels.labels[std::size_t(element)];
    for (std::size_t i = 0; i < v.features.size(); ++i) {
        if (i >= truth.size() || !truth[i]) continue;
        StateSample s;
        s.group = group;
        s.frame = int(i);
        s.state = labels == LabelSet::absolute ? absolute_state(element, *truth[i]) : *truth[i];
        if (!v.features[i]) continue;
        const auto x = element_features(baseline.apply(*v.features[i]), element);
        // A labelled frame whose element could not be measured (no face) is no sample: in
        // training it has nothing to learn from; in evaluation it would be an unknown
        // prediction, which the MCC leaves out anyway (eval-states reports the frame counts).
        if (!x) continue;
        s.features = *x;
        samples.push_back(std::move(s));
    }
}

// --pca ELEMENT=N: PCA dimensions per element (0 = the paper's 4, 2, 1, 3).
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

ElementModelOptions element_options(ClassifierKind kind, LabelSet labels, int pca = 0) {
    ElementModelOptions o;
    o.pca_components = pca;
    o.classifier = kind;
    o.labels = labels;
    o.svm.probability = false;
    o.svm.balance_classes = true;
    o.naive_bayes.uniform_priors = false;
    return o;
}

ClassifierKind default_classifier(FacialElement e) {
    // From eval-states on the annotated videos (docs/RESULTS.md): naive Bayes scored higher
    // than the SVM for the eye and the vertical mouth; the eyebrow follows the paper (NB), the
    // horizontal mouth too (SVM), since our data cannot tell (their states do not overlap
    // between the two videos).
    return e == FacialElement::horizontal_mouth ? ClassifierKind::svm : ClassifierKind::naive_bayes;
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

}  // namespace

int cmd_train_states(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--video", "--eaf", "--output", "--labels", "--classifier", "--eyebrow", "--eye", "--mouth-v",
                     "--mouth-h", "--landmarks", "--baseline", "--tier", "--max-frames", "--models", "--shape-predictor", "--pca", "--element-labels"},
                    {"--force", "--quiet", "--help", "--scale-eyes", "--scale-mouth"}, {{"-o", "--output"}, {"-h", "--help"}, {"-q", "--quiet"}});
    if (args.flag("--help")) {
        std::cout << train_help;
        return 0;
    }
    if (!args.positionals().empty()) throw UsageError("unexpected argument '" + args.positionals().front() + "' (see --help)");
    const Inputs in = parse_inputs(args);
    const auto out_dir = args.value("--output");
    if (!out_dir) throw UsageError("-o DIR is required");
    const auto labels = parse_label_set(args.value_or("--labels", "progressive"));
    if (!labels) throw UsageError("--labels: '" + args.value_or("--labels", "") + "' is not progressive or absolute");
    std::array<LabelSet, facial_element_count> element_labels{};
    element_labels.fill(*labels);
    for (const std::string& t : args.values("--element-labels")) {
        const auto eq = t.find('=');
        const auto set = eq == std::string::npos ? std::nullopt : parse_label_set(t.substr(eq + 1));
        if (!set) throw UsageError("--element-labels: expected ELEMENT=progressive|absolute, got '" + t + "'");
        element_labels[std::size_t(parse_element_arg(t.substr(0, eq)))] = *set;
    }
    std::array<ClassifierKind, facial_element_count> kinds{};
    for (int e = 0; e < facial_element_count; ++e) kinds[std::size_t(e)] = default_classifier(FacialElement(e));
    if (const auto k = args.value("--classifier")) kinds.fill(parse_kind(*k));
    const char* per_element[] = {"--eyebrow", "--eye", "--mouth-v", "--mouth-h"};
    for (int e = 0; e < facial_element_count; ++e)
        if (const auto k = args.value(per_element[e])) kinds[std::size_t(e)] = parse_kind(*k);
    BaselineOptions baseline = parse_baseline(args.value_or("--baseline", "median"));
    baseline.scale_eyes = args.flag("--scale-eyes");
    baseline.scale_mouth = args.flag("--scale-mouth");
    const auto pca = parse_pca(args);
    const std::string method = args.value_or("--landmarks", "ensemble");
    parse_landmark_method(method);

    const std::filesystem::path model_path = std::filesystem::path(*out_dir) / "states.txt";
    std::error_code ec;
    if (std::filesystem::exists(model_path, ec) && !args.flag("--force"))
        throw Error(ErrorCode::exists, model_path.string() + ": file exists (use --force to overwrite)");
    const std::vector<EafContents> eafs = check_inputs(in);

    VideoAnalyzer analyzer(analyzer_options(args, in, method));
    std::vector<LabelledVideo> videos;
    for (std::size_t i = 0; i < in.pairs.size(); ++i)
        videos.push_back(analyse(analyzer, in.pairs[i].first, in.pairs[i].second, eafs[i], in, method));

    StateModelSet set;
    set.set_baseline(baseline);
    for (int e = 0; e < facial_element_count; ++e) {
        const auto element = FacialElement(e);
        std::vector<StateSample> samples;
        const LabelSet set_e = element_labels[std::size_t(e)];
        for (std::size_t v = 0; v < videos.size(); ++v) add_samples(samples, videos[v], element, set_e, baseline, int(v));
        std::map<int, long> counts;
        for (const auto& s : samples) ++counts[s.state];
        std::string dist;
        for (const auto& [state, n] : counts) dist += std::string(dist.empty() ? "" : ", ") + state_name(element, set_e, state) + " " + std::to_string(n);
        if (counts.size() < 2) {
            std::printf("%-16s skipped: %zu labelled frames (%s); needs at least two states\n", element_name(element),
                        samples.size(), dist.empty() ? "none" : dist.c_str());
            continue;
        }
        set.set(train_element_model(samples, element, element_options(kinds[std::size_t(e)], set_e, pca[std::size_t(e)])));
        std::printf("%-16s %s, %s states, on %zu frames (%s)\n", element_name(element),
                    classifier_name(kinds[std::size_t(e)]), label_set_name(set_e), samples.size(), dist.c_str());
    }
    std::filesystem::create_directories(*out_dir, ec);
    if (!std::filesystem::is_directory(*out_dir)) throw Error(ErrorCode::io, *out_dir + ": cannot create the folder");
    set.save(model_path.string());
    std::printf("wrote %s (landmarks %s, baseline %s)\n", model_path.string().c_str(), method.c_str(),
                baseline_text(baseline).c_str());
    return 0;
}

int cmd_eval_states(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--video", "--eaf", "--landmarks", "--classifiers", "--label-sets", "--baseline", "--median", "--tier",
                     "--plot", "--csv", "--max-frames", "--models", "--shape-predictor", "--pca"},
                    {"--force", "--quiet", "--help", "--scale-eyes", "--scale-mouth"}, {{"-h", "--help"}, {"-q", "--quiet"}});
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
    BaselineOptions baseline = parse_baseline(args.value_or("--baseline", "median"));
    baseline.scale_eyes = args.flag("--scale-eyes");
    baseline.scale_mouth = args.flag("--scale-mouth");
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
    std::map<std::string, std::vector<LabelledVideo>> analysed;
    for (const auto& method : methods) {
        VideoAnalyzer analyzer(analyzer_options(args, in, method));
        for (std::size_t i = 0; i < in.pairs.size(); ++i)
            analysed[method].push_back(analyse(analyzer, in.pairs[i].first, in.pairs[i].second, eafs[i], in, method));
    }

    std::string header = "element,labels,classifier,landmarks";
    for (const auto& [video, eaf] : in.pairs) header += "," + std::filesystem::path(video).stem().string();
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
                    std::vector<StateSample> samples;
                    const auto& vids = analysed[method];
                    for (std::size_t v = 0; v < vids.size(); ++v) add_samples(samples, vids[v], element, set, baseline, int(v));
                    const auto result = leave_one_group_out(samples, element, element_options(kind, set, pca[std::size_t(e)]), median);
                    std::string row = std::string(element_name(element)) + "," + label_set_name(set) + "," +
                                      classifier_name(kind) + "," + method;
                    std::printf("%-17s %-11s %-4s %-9s", element_name(element), label_set_name(set), classifier_name(kind),
                                method.c_str());
                    std::vector<double> values;
                    for (std::size_t v = 0; v < in.pairs.size(); ++v) {
                        const auto it = std::find_if(result.begin(), result.end(),
                                                     [&](const GroupEvaluation& g) { return g.group == int(v); });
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
                    rows.push_back(row);
                    boxes.push_back({std::string(element_name(element)) + " " + (set == LabelSet::absolute ? "2st" : "prog") +
                                         " " + classifier_name(kind) + " " + method,
                                     values});
                    for (const auto& g : result)
                        if (!g.mcc && !g.note.empty())
                            std::fprintf(stderr, "  %s, held out %s: %s\n", element_name(element),
                                         in.pairs[std::size_t(g.group)].first.c_str(), g.note.c_str());
                }
    }
    if (csv) {
        std::string text = header + "\n";
        for (const auto& r : rows) text += r + "\n";
        const std::string tmp = *csv + ".tmp";
        {
            std::FILE* f = std::fopen(tmp.c_str(), "wb");
            if (!f) throw Error(ErrorCode::io, *csv + ": cannot write");
            const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
            if (std::fclose(f) != 0 || !ok) throw Error(ErrorCode::io, *csv + ": cannot write");
        }
        std::filesystem::rename(tmp, *csv);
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
