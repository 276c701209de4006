#include "annotate_job.hpp"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <utility>

#include <unistd.h>

#include "slface/face/landmarks.hpp"
#include "slface/io/csv.hpp"
#include "slface/states/state_classifier.hpp"
#include "slface/views/track_views.hpp"

namespace slface::cli {

const std::set<std::string>& analysis_valued_options() {
    static const std::set<std::string> names = {
        "--pose", "--yaw-threshold", "--pitch-threshold", "--roll-threshold", "--hysteresis", "--min-duration",
        "--cutoff", "--verify-interval", "--redetect-interval", "--max-frames", "--models", "--shape-predictor",
        "--states", "--landmarks", "--nod-swing", "--shake-swing", "--min-swings", "--tilt-threshold",
        "--turn-threshold", "--min-hold", "--min-blink", "--max-blink", "--median-window", "--threads", "--spill-dir"};
    return names;
}

const std::set<std::string>& analysis_flag_options() {
    static const std::set<std::string> names = {"--no-smoothing", "--assume-visible"};
    return names;
}

namespace {
// The tier IDs the run will write: the document of an empty track analysed with the run's
// options and, as analyze() does, the states of the loaded models (so the two never disagree).
std::vector<std::string> planned_tier_ids(const AnalyzerOptions& options, const TrackDocumentOptions& document,
                                          const StateClassifier* models) {
    Track empty;
    if (models) estimate_states(empty, *models, options.median_window);
    analyze_track(empty, options.analysis);
    std::vector<std::string> ids;
    for (const auto& t : track_document(empty, document).tiers) ids.push_back(t.id);
    return ids;
}

// The file write_overlay_video writes before renaming it to `out_path` (exporters/video/overlay.cpp
// names it so), removed with the temporaries when the run is killed while the overlay is written.
std::string overlay_scratch_path(const std::string& out_path) {
    const auto target = std::filesystem::absolute(out_path);
    return (target.parent_path() / ("." + target.stem().string() + ".slface-tmp-" + std::to_string(::getpid()) +
                                    target.extension().string()))
        .string();
}

// The whole-video analysis options of the command line.
TrackAnalysisOptions analysis_options(const Args& args) {
    TrackAnalysisOptions a;
    const double min_ms = args.number("--min-duration", 200.0, 0.0, 1e7);
    const double hyst = args.number("--hysteresis", 2.0, 0.0, 45.0);
    a.directions[std::size_t(Angle::yaw)] = {args.number("--yaw-threshold", 10.0, 0.0, 90.0), hyst, min_ms};
    a.directions[std::size_t(Angle::pitch)] = {args.number("--pitch-threshold", 10.0, 0.0, 90.0), hyst, min_ms};
    a.directions[std::size_t(Angle::roll)] = {args.number("--roll-threshold", 8.0, 0.0, 90.0), hyst, min_ms};
    HeadEventOptions& e = a.head_events;
    e.nod_swing_deg = args.number("--nod-swing", e.nod_swing_deg, 0.0, 90.0);
    e.shake_swing_deg = args.number("--shake-swing", e.shake_swing_deg, 0.0, 90.0);
    e.min_swings = int(args.integer("--min-swings", e.min_swings, 1, 1000));
    e.tilt_deg = args.number("--tilt-threshold", e.tilt_deg, 0.0, 90.0);
    e.turn_deg = args.number("--turn-threshold", e.turn_deg, 0.0, 90.0);
    e.min_hold_ms = args.number("--min-hold", e.min_hold_ms, 0.0, 1e7);
    BlinkOptions& b = a.blinks;
    b.min_blink_ms = args.number("--min-blink", b.min_blink_ms, 0.0, 1e7);
    b.max_blink_ms = args.number("--max-blink", b.max_blink_ms, 0.0, 1e7);
    if (b.min_blink_ms > b.max_blink_ms) throw UsageError("--min-blink must not exceed --max-blink");
    return a;
}

}  // namespace

AnalyzerOptions analyzer_options(const Args& args) {
    AnalyzerOptions options;
    options.pose_method = args.value_or("--pose", options.pose_method);
    options.models_dir = args.value_or("--models", "");
    options.shape_predictor_path = args.value_or("--shape-predictor", "");
    options.landmark_method = args.value_or("--landmarks", options.landmark_method);
    parse_landmark_method(options.landmark_method);
    options.state_models = args.value_or("--states", "");
    options.smoothing.enabled = !args.flag("--no-smoothing");
    options.detect_occlusion = !args.flag("--assume-visible");
    options.smoothing.cutoff = args.number("--cutoff", options.smoothing.cutoff, 1e-3, 0.499);
    options.max_frames = args.integer("--max-frames", 0, 0, 1L << 40);
    options.threads = int(args.integer("--threads", 0, 0, 64));
    options.spill_dir = args.value_or("--spill-dir", "");
    options.tracker.verify_interval = int(args.integer("--verify-interval", options.tracker.verify_interval, 0, 100000));
    options.tracker.redetect_interval = int(args.integer("--redetect-interval", options.tracker.redetect_interval, 0, 100000));
    if (args.value("--median-window")) {
        const int window = int(args.integer("--median-window", 5, 0, 1001));
        if (window > 1 && window % 2 == 0)
            throw UsageError("--median-window must be odd (or 0 or 1 for none), not " + std::to_string(window));
        options.median_window = window;
    }
    options.analysis = analysis_options(args);
    // The state models, resolved here as AnalyzerOptions documents it and handed to the analyzer
    // by path, so that the tiers checked against --merge are the tiers the run writes.
    if (options.state_models.empty()) {
        const std::string shipped = (options.models_dir.empty() ? default_models_dir() : options.models_dir) + "/states.txt";
        std::error_code ec;
        options.state_models = std::filesystem::exists(shipped, ec) ? shipped : "none";
    }
    return options;
}

namespace {
// The output slots of one run (indices into its OutputSet).
struct AnnotateOutputs {
    std::size_t eaf = 0;
    std::string series_path, tsconf_path;
    std::optional<std::size_t> series, tsconf, csv, timeline, overlay, pose;
};

// Every file the run reads and writes, before any work: no output may be an input or another
// output, and --force replaces only files at output paths.
AnnotateOutputs register_files(const AnnotateJob& job, OutputSet& files) {
    const AnalyzerOptions& o = job.options;
    files.add_input(job.video, "the video");
    if (job.merge) files.add_input(*job.merge, "the --merge file");
    if (job.truth) files.add_input(*job.truth, "the --truth file");
    if (o.state_models != "none") files.add_input(o.state_models, "the state models");
    files.add_input_folder(o.models_dir.empty() ? default_models_dir() : o.models_dir, "a model file");
    files.add_input(o.shape_predictor_path.empty() ? LandmarkDetector::default_model_path() : o.shape_predictor_path,
                    "the shape predictor");
    AnnotateOutputs out;
    const bool in_place = job.merge && std::filesystem::weakly_canonical(std::filesystem::absolute(*job.merge)) ==
                                           std::filesystem::weakly_canonical(std::filesystem::absolute(job.output));
    out.eaf = in_place ? files.add_in_place_output(job.output, "the -o file", *job.merge)
                       : files.add_output(job.output, "the -o file");
    // The time-series pair beside the .eaf, named as write_time_series_files names them.
    out.tsconf_path = tsconf_path_for(job.output);
    out.series_path = out.tsconf_path.substr(0, out.tsconf_path.size() - std::string("_tsconf.xml").size()) +
                      "_timeseries.csv";
    if (job.timeseries) {
        out.series = files.add_output(out.series_path, "the time-series CSV");
        out.tsconf = files.add_output(out.tsconf_path, "the time-series configuration");
    }
    if (job.csv && !is_stdout(job.csv)) out.csv = files.add_output(*job.csv, "the --csv file");
    if (job.timeline) out.timeline = files.add_output(*job.timeline, "the --timeline file");
    if (job.overlay) out.overlay = files.add_output(*job.overlay, "the --overlay file");
    if (job.pose_file && !is_stdout(job.pose_file)) out.pose = files.add_output(*job.pose_file, "the --pose-file file");
    return out;
}

// Every output of `track` to its temporary file; they appear together at commit().
EafDocument write_outputs(const AnnotateJob& job, const Track& track, const std::optional<EafContents>& truth_eaf,
                          const MergeOptions& merge_options, OutputSet& files, const AnnotateOutputs& out,
                          MergeResult& merged) {
    EafDocument doc = track_document(track, job.document);
    if (job.timeseries) {
        const TimeSeries series = track_time_series(track);
        files.write(*out.series, [&](const std::string& tmp) { write_time_series_csv(series, tmp, true); });
        // source-url names the CSV where it will be, not its temporary file.
        files.write(*out.tsconf, [&](const std::string& tmp) { write_tsconf(series, out.series_path, tmp, true); });
        doc.linked_files = {LinkedFile{out.series_path, "text/plain", 0}, LinkedFile{out.tsconf_path, "text/xml", 0}};
    }
    // The temporary .eaf is in the output's folder: the relative URLs come out as for the output.
    if (job.merge)
        files.write(out.eaf, [&](const std::string& tmp) { merged = merge_eaf(*job.merge, doc, tmp, merge_options); });
    else
        files.write(out.eaf, [&](const std::string& tmp) { write_eaf(doc, tmp, true); });
    if (out.csv)
        files.write(*out.csv, [&](const std::string& tmp) { write_frames_csv(track, tmp, job.csv_format, true); });
    if (out.pose) files.write(*out.pose, [&](const std::string& tmp) { write_pose_file(track, tmp, job.pose_points, true); });
    if (out.timeline)
        files.write(*out.timeline, [&](const std::string& tmp) {
            write_timeline_png(track_timeline(track, truth_eaf ? &*truth_eaf : nullptr), tmp, {}, true);
        });
    if (out.overlay)
        files.write_interruptible(*out.overlay, overlay_scratch_path(files.temporary_path(*out.overlay)),
                                  [&](const std::string& tmp) { write_overlay_video(job.video, track, tmp, {}, true); });
    return doc;
}

}  // namespace

namespace {
void print_summary(std::FILE* to, const AnnotateJob& job, const Track& track, const EafDocument& doc,
                   const MergeResult& merged, bool have_states, const std::string& backup) {
    std::size_t annotations = 0;
    for (const auto& t : doc.tiers) annotations += t.segments.size();
    const double found = track.frames.empty() ? 0.0 : 100.0 * double(track.faces_found()) / double(track.frames.size());
    // Frames decoded, against the container's count when it gives one.
    const std::string of_container =
        track.video.container_frames > 0 ? " of " + std::to_string(track.video.container_frames) + " in the container" : "";
    std::fprintf(to, "%s: %zu frames decoded%s, face found in %zu (%.1f%%)\n", job.video.c_str(), track.frames.size(),
                of_container.c_str(), track.faces_found(), found);
    if (!have_states) std::fprintf(to, "no facial-state models (see --states): the state tiers are left out\n");
    if (job.merge) {
        std::fprintf(to, "wrote %s: %s with %zu tiers added (%zu annotations)%s\n", job.output.c_str(), job.merge->c_str(),
                    merged.added_tiers.size() + merged.replaced_tiers.size(), annotations,
                    backup.empty() ? "" : (", original kept as " + backup).c_str());
    } else {
        std::fprintf(to, "wrote %s (%zu tiers, %zu annotations)\n", job.output.c_str(), doc.tiers.size(), annotations);
    }
    for (const auto& lf : doc.linked_files) std::fprintf(to, "wrote %s\n", lf.path.c_str());
    for (const auto& [p, option] : {std::pair{job.csv, "--csv"}, std::pair{job.timeline, "--timeline"},
                                    std::pair{job.overlay, "--overlay"}, std::pair{job.pose_file, "--pose-file"}})
        if (is_stdout(p))
            std::fprintf(to, "wrote %s to standard output\n", option);
        else if (p)
            std::fprintf(to, "wrote %s\n", p->c_str());
    // A truncated or damaged video is still a result (exit 0), but it says so (issue 9).
    if (track.video.ended_early) {
        std::fflush(to);
        std::fprintf(stderr, "warning: %s: the video ended after %zu of %lld frames (damaged or truncated file)\n",
                     job.video.c_str(), track.frames.size(), (long long)track.video.container_frames);
    }
}
}  // namespace

std::string clock_text(double seconds) {
    char buf[32];
    const long s = long(seconds + 0.5);
    if (s >= 3600)
        std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
    else
        std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
    return buf;
}

std::vector<std::string> annotate_output_paths(const AnnotateJob& job) {
    std::vector<std::string> paths{job.output};
    if (job.timeseries) {
        const std::string tsconf = tsconf_path_for(job.output);
        paths.push_back(tsconf.substr(0, tsconf.size() - std::string("_tsconf.xml").size()) + "_timeseries.csv");
        paths.push_back(tsconf);
    }
    for (const auto& p : {job.csv, job.timeline, job.overlay, job.pose_file})
        if (p && !is_stdout(p)) paths.push_back(*p);
    return paths;
}

AnnotateResult run_annotate(const AnnotateJob& job, const std::function<VideoAnalyzer&()>& analyzer, OutputSet& files,
                            const ProgressCallback& progress, const AnnotateHooks& hooks) {
    std::optional<StateClassifier> state_models;
    if (job.options.state_models != "none") state_models = StateClassifier::load(job.options.state_models);
    const AnnotateOutputs out = register_files(job, files);
    // Refuse before the long analysis, not after it: unreadable inputs, a --merge file the merge
    // would refuse, an existing output without --force, a missing or unwritable folder
    // (prepare() creates the temporary files now).
    std::optional<EafContents> truth_eaf;
    if (job.truth) truth_eaf = read_eaf(*job.truth);
    probe_video(job.video);  // a clear error for a missing or undecodable file before loading models
    MergeOptions merge_options;
    merge_options.on_clash = job.replace_ours ? TierClash::replace_ours : TierClash::refuse;
    merge_options.overwrite = true;  // the merge writes to its temporary file; commit() decides
    if (job.merge)  // what merge_eaf would refuse, refused now
        check_merge(*job.merge, planned_tier_ids(job.options, job.document, state_models ? &*state_models : nullptr),
                    merge_options);
    files.prepare();
    if (hooks.prepared) hooks.prepared(files);

    VideoAnalyzer& a = analyzer();
    AnnotateResult result;
    result.track = a.analyze(job.video, progress);
    result.have_states = a.state_models() != nullptr;
    result.doc = write_outputs(job, result.track, truth_eaf, merge_options, files, out, result.merged);
    if (hooks.written) hooks.written(files, result);
    files.commit();
    result.backup = files.backup_path(out.eaf);
    // Standard output last, once every file is in place (it cannot be taken back).
    if (is_stdout(job.csv)) write_frames_csv(result.track, std::cout, job.csv_format);
    if (is_stdout(job.pose_file)) write_pose_file(result.track, std::cout, job.pose_points);
    return result;
}

void check_stdout_outputs(const AnnotateJob& job) {
    if (job.output == "-")
        throw UsageError("-o - is refused: an .eaf goes with its time-series files (OUT_timeseries.csv, OUT_tsconf.xml) "
                         "beside it; give a file name (--csv - or --pose-file - write to standard output)");
    for (const auto& [path, option] : {std::pair{job.timeline, "--timeline"}, std::pair{job.overlay, "--overlay"},
                                       std::pair{job.truth, "--truth"}, std::pair{job.merge, "--merge"}})
        if (is_stdout(path)) throw UsageError(std::string(option) + " - is refused: give a file name");
    if (is_stdout(job.csv) && is_stdout(job.pose_file))
        throw UsageError("--csv - and --pose-file - cannot both go to standard output");
}

void print_annotate_summary(const AnnotateJob& job, const AnnotateResult& result) {
    std::FILE* to = is_stdout(job.csv) || is_stdout(job.pose_file) ? stderr : stdout;
    print_summary(to, job, result.track, result.doc, result.merged, result.have_states, result.backup);
}

}  // namespace slface::cli
