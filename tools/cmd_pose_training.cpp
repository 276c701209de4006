// slface train-pose, eval-pose and eval-track: the paper's head-pose training and evaluation.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <array>
#include <map>
#include <sstream>

#include "args.hpp"
#include "slface/research/pose_training.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {

const char* data_options =
    "  --truth CSV            a ground-truth CSV (file,identity,yaw,pitch,roll), e.g. slface-synth's;\n"
    "                         several may be given, separated by commas\n"
    "  --pointing04 DIR       the Pointing'04 images (personneNNSSS+T+P.jpg) below DIR\n"
    "  --flip-yaw             negate Pointing'04's pan (if your copy's sign is the other way)\n";

std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    std::string item;
    std::istringstream in(s);
    while (std::getline(in, item, ','))
        if (!item.empty()) out.push_back(item);
    return out;
}

std::vector<PoseSample> load_all(const Args& args, const FaceDetector& detector, const LandmarkDetector& landmarks) {
    std::vector<PoseSample> all;
    const bool tty = stderr_is_terminal();
    auto progress = [tty](std::size_t done, std::size_t total) {
        if (tty && (done % 20 == 0 || done == total)) std::fprintf(stderr, "\rmeasuring faces: %zu/%zu   ", done, total);
        return true;
    };
    for (const auto& csv : split_commas(args.value_or("--truth", ""))) {
        PoseLoadStats st;
        auto s = load_pose_csv(csv, detector, landmarks, &st, progress);
        if (tty) std::fprintf(stderr, "\n");
        std::fprintf(stderr, "%s: face and landmarks found in %zu of %zu images\n", csv.c_str(), st.faces, st.images);
        all.insert(all.end(), std::make_move_iterator(s.begin()), std::make_move_iterator(s.end()));
    }
    if (const auto dir = args.value("--pointing04")) {
        PoseLoadStats st;
        auto s = load_pointing04(*dir, detector, landmarks, args.flag("--flip-yaw"), &st, progress);
        if (tty) std::fprintf(stderr, "\n");
        std::fprintf(stderr, "%s: face and landmarks found in %zu of %zu images\n", dir->c_str(), st.faces, st.images);
        all.insert(all.end(), std::make_move_iterator(s.begin()), std::make_move_iterator(s.end()));
    }
    if (all.empty()) throw UsageError("no training data: give --truth CSV or --pointing04 DIR");
    return all;
}

// A model file's first comment: the command that made it.
std::string trained_by(const std::string& command, const std::vector<std::string>& argv) {
    std::string s = "trained by: slface " + command;
    for (const auto& a : argv) s += " " + a;
    return s;
}

std::string pct(const PoseScore& s) {
    char b[32];
    std::snprintf(b, sizeof b, "%6.2f", s.accuracy);
    return b;
}

}  // namespace

int cmd_train_pose(const std::vector<std::string>& argv) {
    const Args args(argv, {"--truth", "--pointing04", "--yaw-variant", "--pitch-variant", "--set", "--output", "--seed"},
                    {"--flip-yaw", "--force", "--no-mirror", "--box-corners", "--help"}, {{"-o", "--output"}, {"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface train-pose (--truth CSV | --pointing04 DIR) -o MODEL.txt [options]\n\n"
                     "Trains the paper's SVR head pose (yaw and pitch, epsilon-SVR with an RBF kernel, C, gamma\n"
                     "and epsilon by cross-validated grid search, folds by identity) and writes the model.\n\n"
                  << data_options
                  << "  --yaw-variant N        feature variant 1..16 of Table 1 for yaw (default 2: 8 x x,y + L,R,T,B)\n"
                     "  --pitch-variant N      the same for pitch (default 2)\n"
                     "  --set A|B              train on the found samples (A) or the balanced set B (default A)\n"
                     "  --seed N               for set B and the folds (default 1)\n"
                     "  --no-mirror            do not add the mirrored copy of every sample\n"
                     "  --box-corners          add the face box's corners to the features, as the paper\n"
                     "  -o, --output FILE      the model to write; --force to overwrite\n";
        return 0;
    }
    const auto output = args.value("--output");
    if (!output) throw UsageError("-o MODEL.txt is required");
    PoseTrainOptions o;
    const bool box = args.flag("--box-corners");
    o.yaw_variant = FeatureVariant::from_index(int(args.integer("--yaw-variant", 2, 1, 16)) - 1, box);
    o.pitch_variant = FeatureVariant::from_index(int(args.integer("--pitch-variant", 2, 1, 16)) - 1, box);
    const std::string set = args.value_or("--set", "A");
    if (set != "A" && set != "B") throw UsageError("--set must be A or B");
    o.set_b = set == "B";
    o.seed = unsigned(args.integer("--seed", 1, 0, 1L << 30));
    o.mirror = !args.flag("--no-mirror");
    const FaceDetector detector;
    const LandmarkDetector landmarks;
    const auto samples = load_all(args, detector, landmarks);
    const SvrHeadPose model = train_svr_head_pose(samples, o);
    std::vector<std::string> provenance{trained_by("train-pose", argv)};
    provenance.push_back("samples: " + std::to_string(samples.size()) + " (set " + set + ")");
    model.save(*output, provenance, args.flag("--force"));
    std::printf("wrote %s (yaw: %s; pitch: %s; %zu samples)\n", output->c_str(), o.yaw_variant.name().c_str(),
                o.pitch_variant.name().c_str(), samples.size());
    return 0;
}

int cmd_train_profile_yaw(const std::vector<std::string>& argv) {
    const Args args(argv, {"--truth", "--output", "--min-yaw", "--folds", "--seed"}, {"--force", "--help"},
                    {{"-o", "--output"}, {"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface train-profile-yaw --truth CSV -o MODEL.txt [options]\n\n"
                     "Trains the approximate yaw of far turns (ProfileYaw: a ridge regression of |yaw| on\n"
                     "the HOG of the profile detector's box) on images with a true yaw, e.g. slface-synth\n"
                     "grid's. Every image and its mirror image is searched for the profile box on the\n"
                     "turn's side as the tracker takes it; the penalty is chosen by cross-validation,\n"
                     "whose MAE is printed: with exactly --folds identities one fold each (leave one head\n"
                     "out), with more the identities dealt round the folds in order, with fewer folds of\n"
                     "whole images (an image with its mirror) drawn with --seed.\n\n"
                     "  --truth CSV            file,identity,yaw,pitch,roll; several separated by commas\n"
                     "  --min-yaw DEG          only images turned at least this far (default 0)\n"
                     "  --folds N              cross-validation folds (default 4: the four heads of slface-synth)\n"
                     "  --seed N               for folds of whole images (default 1)\n"
                     "  -o, --output FILE      the model to write; --force to overwrite\n";
        return 0;
    }
    const auto output = args.value("--output");
    if (!output) throw UsageError("-o MODEL.txt is required");
    if (!args.value("--truth")) throw UsageError("--truth CSV is required");
    const double min_yaw = args.number("--min-yaw", 0, 0, 90);
    const int folds = int(args.integer("--folds", 4, 2, 100));
    const unsigned seed = unsigned(args.integer("--seed", 1, 0, 1L << 30));
    if (std::error_code ec; !args.flag("--force") && std::filesystem::exists(*output, ec))
        throw Error(ErrorCode::exists, *output + ": file exists (use --force to overwrite)");
    const ProfileDetector profiles;
    std::vector<ProfileYawSample> samples;
    const bool tty = stderr_is_terminal();
    for (const auto& csv : split_commas(*args.value("--truth"))) {
        PoseLoadStats st;
        auto s = load_profile_yaw_csv(csv, profiles, min_yaw, &st, [tty](std::size_t done, std::size_t total) {
            if (tty && (done % 20 == 0 || done == total)) std::fprintf(stderr, "\rfinding profiles: %zu/%zu   ", done, total);
            return true;
        });
        if (tty) std::fprintf(stderr, "\n");
        std::fprintf(stderr, "%s: a profile box in %zu of %zu images (mirror images included)\n", csv.c_str(), st.faces,
                     st.images);
        samples.insert(samples.end(), std::make_move_iterator(s.begin()), std::make_move_iterator(s.end()));
    }
    if (samples.size() < 2 * std::size_t(folds))
        throw UsageError("only " + std::to_string(samples.size()) + " profile boxes found: too few to train on");
    const ProfileYawFit fit = train_profile_yaw(samples, default_profile_yaw_penalties(), folds, seed);
    std::printf("folds: %s\n", fit.by_identity ? "of whole identities (the error on heads left out of the training)"
                                                : "of whole images (fewer identities than folds)");
    for (const auto& [lambda, mae] : fit.cv_mae) std::printf("lambda %-8g cross-validated |yaw| MAE %.2f\n", lambda, mae);
    // The chosen penalty's cross-validated errors by 15-degree bin of the true |yaw|.
    std::map<int, std::pair<double, int>> bins;
    for (std::size_t i = 0; i < samples.size(); ++i) {
        auto& b = bins[int(std::fabs(samples[i].yaw) / 15)];
        b.first += std::fabs(fit.cv_abs_yaw[i] - std::fabs(samples[i].yaw));
        ++b.second;
    }
    for (const auto& [bin, v] : bins)
        std::printf("  |yaw| %2d-%-2d: %4d boxes, MAE %.2f\n", bin * 15, bin * 15 + 15, v.second, v.first / v.second);
    std::map<std::string, std::pair<double, int>> heads;  // and by identity
    for (std::size_t i = 0; i < samples.size(); ++i) {
        auto& h = heads[samples[i].identity];
        h.first += std::fabs(fit.cv_abs_yaw[i] - std::fabs(samples[i].yaw));
        ++h.second;
    }
    for (const auto& [head, v] : heads)
        std::printf("  %-12s %4d boxes, MAE %.2f\n", head.c_str(), v.second, v.first / v.second);
    std::vector<std::string> provenance{trained_by("train-profile-yaw", argv)};
    char line[160];
    std::snprintf(line, sizeof line, "samples: %zu profile boxes; lambda %g (cross-validated MAE %.2f over %d folds)",
                  samples.size(), fit.lambda, [&] {
                      for (const auto& [l, m] : fit.cv_mae)
                          if (l == fit.lambda) return m;
                      return 0.0;
                  }(), folds);
    provenance.emplace_back(line);
    fit.model.save(*output, provenance, args.flag("--force"));
    std::printf("wrote %s (%zu profile boxes, |yaw| %.1f..%.1f)\n", output->c_str(), samples.size(),
                fit.model.min_abs_yaw(), fit.model.max_abs_yaw());
    return 0;
}

int cmd_eval_pose(const std::vector<std::string>& argv) {
    const Args args(argv, {"--truth", "--pointing04", "--protocol", "--variants", "--threads", "--seed"},
                    {"--flip-yaw", "--no-mirror", "--box-corners", "--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface eval-pose (--truth CSV | --pointing04 DIR) [--protocol identity|sample]\n\n"
                     "Cross-validates the SVR head pose for the 16 feature variants of the paper's Table 1 on\n"
                     "set A and set B, and the PnP method on the same samples; prints Table 1 (accuracy after\n"
                     "quantising to the grid: yaw 0, +-15, +-30, +-45; pitch 0, +-15, +-30) and Table 2 (MAE).\n"
                     "Only real samples are tested; set B is built from each training fold.\n\n"
                  << data_options
                  << "  --protocol identity    leave one identity out (default: no person on both sides)\n"
                     "  --protocol sample      leave one sample out (the paper's; slow: one training per sample)\n"
                     "  --variants LIST        e.g. 1,2,6 (default: all 16)\n"
                     "  --threads N            (default 2)\n"
                     "  --seed N               for set B and the folds (default 1)\n"
                     "  --no-mirror            train without the mirrored copies of the samples\n"
                     "  --box-corners          add the face box's corners to every variant (the paper's features)\n";
        return 0;
    }
    PoseEvalOptions o;
    const std::string protocol = args.value_or("--protocol", "identity");
    if (protocol == "identity") o.protocol = Protocol::leave_one_identity_out;
    else if (protocol == "sample") o.protocol = Protocol::leave_one_sample_out;
    else throw UsageError("--protocol must be identity or sample");
    for (const auto& v : split_commas(args.value_or("--variants", ""))) {
        const int n = std::atoi(v.c_str());
        if (n < 1 || n > 16) throw UsageError("--variants: " + v + " is not 1..16");
        o.variants.push_back(n - 1);
    }
    o.threads = int(args.integer("--threads", 2, 1, 64));
    o.mirror = !args.flag("--no-mirror");
    o.seed = unsigned(args.integer("--seed", 1, 0, 1L << 30));
    o.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
    const FaceDetector detector;
    const LandmarkDetector landmarks;
    const auto samples = load_all(args, detector, landmarks);
    const PnpHeadPose pnp;
    const PoseEvaluation ev = evaluate_pose(samples, pnp, o);

    std::printf("%s, %zu samples, %zu identities\n\n",
                protocol == "identity" ? "leave one identity out" : "leave one sample out", ev.samples, ev.identities);
    std::printf("Table 1: accuracy (%%) after quantising to the grid\n");
    std::printf("%-4s %-26s %8s %8s %8s %8s\n", "row", "point set", "Yaw_A", "Yaw_B", "Pitch_A", "Pitch_B");
    const VariantScores* best[4] = {nullptr, nullptr, nullptr, nullptr};
    for (const auto& v : ev.variants) {
        std::printf("%-4d %-26s %8s %8s %8s %8s\n", v.variant.index() + 1, v.variant.name().c_str(), pct(v.yaw_a).c_str(),
                    pct(v.yaw_b).c_str(), pct(v.pitch_a).c_str(), pct(v.pitch_b).c_str());
        const PoseScore* s[4] = {&v.yaw_a, &v.yaw_b, &v.pitch_a, &v.pitch_b};
        for (int k = 0; k < 4; ++k) {
            const PoseScore* b = !best[k] ? nullptr
                                 : k == 0 ? &best[k]->yaw_a
                                 : k == 1 ? &best[k]->yaw_b
                                 : k == 2 ? &best[k]->pitch_a
                                          : &best[k]->pitch_b;
            if (!b || s[k]->mae < b->mae) best[k] = &v;
        }
    }
    std::printf("\nTable 2: mean absolute error of the variant with the lowest MAE per column, and PnP\n");
    std::printf("%-22s %-26s %9s %9s %18s\n", "model", "variant (yaw / pitch)", "MAE yaw", "MAE pitch", "accuracy yaw,pitch");
    for (int set = 0; set < 2; ++set) {
        const VariantScores* y = best[set];
        const VariantScores* p = best[2 + set];
        const PoseScore& ys = set ? y->yaw_b : y->yaw_a;
        const PoseScore& ps = set ? p->pitch_b : p->pitch_a;
        std::printf("%-22s %-26s %8.2f° %8.2f° %8.1f, %5.1f\n", set ? "FL+SVR B" : "FL+SVR A",
                    (std::to_string(y->variant.index() + 1) + " / " + std::to_string(p->variant.index() + 1)).c_str(), ys.mae,
                    ps.mae, ys.accuracy, ps.accuracy);
    }
    std::printf("%-22s %-26s %8.2f° %8.2f° %8.1f, %5.1f\n", "PnP (mean face)", "-", ev.pnp_yaw.mae, ev.pnp_pitch.mae,
                ev.pnp_yaw.accuracy, ev.pnp_pitch.accuracy);
    std::printf("roll from the eye line: MAE %.2f°\n", ev.roll_mae);
    return 0;
}

int cmd_eval_track(const std::vector<std::string>& argv) {
    const Args args(argv, {"--truth", "--pose", "--models"}, {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface eval-track VIDEO --truth TRUTH.csv [--pose pnp|svr]\n\n"
                     "Analyses VIDEO and compares the low-pass filtered angles with a per-frame ground truth\n"
                     "(header frame,yaw,pitch,roll): the correlation and the standard deviation of the\n"
                     "difference per angle, as the paper's Table 3, over the frames with a face.\n\n"
                     "  --truth TRUTH.csv      the per-frame ground truth (required)\n"
                     "  --pose pnp|svr         yaw/pitch method (default pnp)\n"
                     "  --models DIR           folder of the shipped models (default: the installed ones)\n";
        return 0;
    }
    if (args.positionals().size() != 1) throw UsageError("expected exactly one VIDEO (see --help)");
    const auto truth_path = args.value("--truth");
    if (!truth_path) throw UsageError("--truth TRUTH.csv is required");
    std::ifstream in(*truth_path);
    if (!in) throw Error(ErrorCode::io, *truth_path + ": cannot open");
    std::string line;
    if (!std::getline(in, line) || line.rfind("frame,yaw,pitch,roll", 0) != 0)
        throw Error(ErrorCode::decode, *truth_path + ": expected the header frame,yaw,pitch,roll");
    std::map<std::int64_t, HeadPose> truth;
    while (std::getline(in, line)) {
        if (line.empty()) continue;
        long long f;
        HeadPose p;
        if (std::sscanf(line.c_str(), "%lld,%lf,%lf,%lf", &f, &p.yaw, &p.pitch, &p.roll) != 4)
            throw Error(ErrorCode::decode, *truth_path + ": bad row '" + line + "'");
        truth[f] = p;
    }
    AnalyzerOptions options;
    options.pose_method = args.value_or("--pose", options.pose_method);
    options.models_dir = args.value_or("--models", "");
    VideoAnalyzer analyzer(options);
    std::vector<std::array<double, 6>> pairs;  // estimate yaw,pitch,roll, truth yaw,pitch,roll
    std::size_t frames = 0;
    analyzer.run(args.positionals().front(), [&](const FrameResult& f) {
        ++frames;
        const auto t = truth.find(f.index);
        if (!f.smoothed || t == truth.end()) return;
        pairs.push_back({f.smoothed->yaw, f.smoothed->pitch, f.smoothed->roll, t->second.yaw, t->second.pitch, t->second.roll});
    });
    if (pairs.size() < 3) throw Error(ErrorCode::decode, "fewer than 3 frames with both a face and a truth row");
    std::printf("%s: %zu frames, %zu with a face and a truth row (pose: %s)\n", args.positionals().front().c_str(), frames,
                pairs.size(), analyzer.pose_estimator().name().c_str());
    std::printf("%-8s %12s %18s %10s\n", "angle", "correlation", "difference sigma", "MAE");
    const char* names[3] = {"yaw", "pitch", "roll"};
    for (int a = 0; a < 3; ++a) {
        double me = 0, mt = 0;
        for (const auto& p : pairs) {
            me += p[a] / pairs.size();
            mt += p[3 + a] / pairs.size();
        }
        double se = 0, st = 0, cov = 0, md = 0, mae = 0;
        for (const auto& p : pairs) {
            se += (p[a] - me) * (p[a] - me);
            st += (p[3 + a] - mt) * (p[3 + a] - mt);
            cov += (p[a] - me) * (p[3 + a] - mt);
            md += (p[a] - p[3 + a]) / pairs.size();
            mae += std::abs(p[a] - p[3 + a]) / pairs.size();
        }
        double sd = 0;
        for (const auto& p : pairs) sd += (p[a] - p[3 + a] - md) * (p[a] - p[3 + a] - md) / pairs.size();
        char r[32] = "n/a";  // no correlation with a constant truth (the angle does not move)
        if (se > 0 && st > 1e-9) std::snprintf(r, sizeof r, "%.3f", cov / std::sqrt(se * st));
        std::printf("%-8s %12s %17.2f° %9.2f°\n", names[a], r, std::sqrt(sd), mae);
    }
    return 0;
}

}  // namespace slface::cli
