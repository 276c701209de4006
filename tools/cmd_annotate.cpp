#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <unistd.h>

#include "args.hpp"
#include "outputs.hpp"
#include "slface/headpose/head_pose.hpp"
#include "slface/face/landmarks.hpp"
#include "slface/states/state_classifier.hpp"
#include "slface/io/csv.hpp"
#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/views/track_views.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {
const char* annotate_help =
    "usage: slface annotate VIDEO -o OUT.eaf [--csv FRAMES.csv] [--merge EXISTING.eaf] [options]\n"
    "\n"
    "Tracks the signer's face through VIDEO, estimates the head pose of every frame, low-pass\n"
    "filters the angle tracks (an order-5 FIR, applied forward and backward), places the 22\n"
    "extended landmarks, classifies the states of eyebrows, eyes and mouth (paper Table 4,\n"
    "5-frame median filter) and writes ELAN tiers: HeadYaw (left / frontal / right), HeadPitch\n"
    "(down / level / up), HeadRoll (right / upright / left), HeadMovement (nod, shake, tilt,\n"
    "turn), Eyebrows, Eyes, MouthVertical, MouthHorizontal, Blink and Occlusion (what covers\n"
    "the face: mouth, left eye, eyes, brows, face, ... joined with \" + \"); sides as seen in the\n"
    "image. A covered element's state is unknown (with one eye covered, the eye state comes\n"
    "from the other eye). The continuous angles and features, the pose confidence and the\n"
    "visibility of each region (vis_mouth ... vis_face) go to OUT_timeseries.csv, linked from\n"
    "the .eaf, with OUT_tsconf.xml for ELAN's time-series viewer.\n"
    "\n"
    "Nothing of yours is overwritten: no output (OUT.eaf, its two time-series files, --csv,\n"
    "--timeline, --overlay) may be an input (VIDEO, the --merge file unless merged in place,\n"
    "--truth, the state models, the files in --models, the shape predictor) or another output,\n"
    "under any name (a symbolic or hard link): that is refused, --force or not. An existing\n"
    "file at an output path is refused unless --force. The outputs are written to temporary\n"
    "files beside them and renamed into place together at the end: a run that fails or is\n"
    "interrupted (Ctrl-C, SIGTERM, SIGHUP) leaves none of them (only SIGKILL, which no program\n"
    "can catch, leaves hidden .slface-tmp-* files). These refusals, a missing or read-only\n"
    "output folder, and a --merge file the merge would refuse (not EAF, a tier name it has)\n"
    "come before the analysis.\n"
    "\n"
    "  -o, --output OUT.eaf     the ELAN file to write (required)\n"
    "  --merge EXISTING.eaf     add the tiers to a copy of EXISTING.eaf written as OUT.eaf (give\n"
    "                           the same path to merge in place: the original is kept as\n"
    "                           EXISTING.eaf.bak, or .bak.1, ... when that exists; a backup is\n"
    "                           never replaced); nothing of EXISTING is changed or dropped; a\n"
    "                           tier name it already has is refused, unless --replace-ours and\n"
    "                           that tier was written by libslface\n"
    "  --replace-ours           with --merge: replace tiers an earlier slface run added\n"
    "  --csv FRAMES.csv         also one row per frame: frame,time_ms,face,yaw,pitch,roll,\n"
    "                           eyebrow,eye,mouth_v,mouth_h,head_movement,blink,face_source,\n"
    "                           pose_confidence,vis_mouth,vis_left_eye,vis_right_eye,\n"
    "                           vis_left_brow,vis_right_brow,vis_face,occlusion (smoothed\n"
    "                           angles in degrees; face_source detected / tracked / held /\n"
    "                           profile; pose_confidence and vis_* (the probability that the\n"
    "                           region is visible, covered below 0.5) in 0..1; the events and\n"
    "                           the occlusion as the .eaf has them)\n"
    "  --timeline OUT.png       the states over time (paper Figure 5), with --truth below\n"
    "  --truth A.eaf            hand-annotated state tiers to draw under the timeline\n"
    "  --overlay OUT.mp4        the video with the landmarks and states drawn on it (covered\n"
    "                           regions outlined in red; the face box green detected, yellow\n"
    "                           tracked, orange held through an occlusion, magenta profile)\n"
    "  --no-timeseries          do not write the linked time-series CSV and its _tsconf.xml\n"
    "  --no-occlusion           leave out the Occlusion tier (the CSV and the time series keep\n"
    "                           their visibility columns)\n"
    "  --states FILE            facial-state models (default MODELS/states.txt; 'none': no states)\n"
    "  --landmarks METHOD       the 22 points: ensemble (default), lem or dlib\n"
    "  --force                  replace existing files at the output paths (an earlier run's\n"
    "                           outputs; default: refuse); never an input\n"
    "  --pose METHOD            yaw/pitch method: svr (the paper's regression) or pnp\n"
    "  --yaw-threshold DEG      |yaw| beyond this is left/right (default 10)\n"
    "  --pitch-threshold DEG    |pitch| beyond this is up/down (default 10)\n"
    "  --roll-threshold DEG     |roll| beyond this is a tilt (default 8)\n"
    "  --hysteresis DEG         a label changes only this far past a threshold (default 2)\n"
    "  --min-duration MS        shorter segments merge into their neighbours (default 200)\n"
    "  --nod-swing DEG          a nod's pitch swings, peak to trough, at least this (default 5)\n"
    "  --shake-swing DEG        a shake's yaw swings, peak to trough, at least this (default 5)\n"
    "  --min-swings N           alternating swings for a nod or a shake (default 2)\n"
    "  --tilt-threshold DEG     roll held this far from the signer's own is a tilt (default 8)\n"
    "  --turn-threshold DEG     yaw held this far from the signer's own is a turn (default 10)\n"
    "  --min-hold MS            a tilt or a turn lasts at least this (default 400)\n"
    "  --min-blink MS           shorter eye closures are noise (default 50)\n"
    "  --max-blink MS           longer closures are \"closed\", not \"blink\" (default 500)\n"
    "  --median-window N        frames of the states' median filter, odd; 0 or 1: none\n"
    "                           (default: the state models' own, 5 for the shipped ones)\n"
    "  --cutoff C               low-pass cut-off in cycles per frame, 0 < C < 0.5 (default 0.2)\n"
    "  --no-smoothing           use the unfiltered angles\n"
    "  --verify-interval N      check the tracked face with the detector every N frames (8)\n"
    "  --redetect-interval N    run the full-frame detector every N frames (96)\n"
    "  --max-frames N           analyse only the first N frames\n"
    "  --models DIR             folder of the shipped models\n"
    "  --shape-predictor FILE   dlib's 68-point model\n"
    "  --progress / --quiet     force / suppress the progress line (default: on a terminal)\n";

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

std::string clock_text(double seconds) {
    char buf[32];
    const long s = long(seconds + 0.5);
    if (s >= 3600)
        std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
    else
        std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
    return buf;
}
// What one annotate run reads, writes and how.
struct AnnotateJob {
    std::string video, output;
    std::optional<std::string> csv, merge, timeline, truth, overlay;
    bool timeseries = true, force = false, replace_ours = false;
    AnalyzerOptions options;
    TrackDocumentOptions document;
};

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

// The analyzer's options of the command line.
AnalyzerOptions analyzer_options(const Args& args) {
    AnalyzerOptions options;
    options.pose_method = args.value_or("--pose", options.pose_method);
    options.models_dir = args.value_or("--models", "");
    options.shape_predictor_path = args.value_or("--shape-predictor", "");
    options.landmark_method = args.value_or("--landmarks", options.landmark_method);
    parse_landmark_method(options.landmark_method);
    options.state_models = args.value_or("--states", "");
    options.smoothing.enabled = !args.flag("--no-smoothing");
    options.smoothing.cutoff = args.number("--cutoff", options.smoothing.cutoff, 1e-3, 0.499);
    options.max_frames = args.integer("--max-frames", 0, 0, 1L << 40);
    options.tracker.verify_interval = int(args.integer("--verify-interval", options.tracker.verify_interval, 0, 100000));
    options.tracker.redetect_interval = int(args.integer("--redetect-interval", options.tracker.redetect_interval, 0, 100000));
    if (args.value("--median-window")) {
        const int window = int(args.integer("--median-window", 5, 0, 1001));
        if (window > 1 && window % 2 == 0)
            throw UsageError("--median-window must be odd (or 0 or 1 for none), not " + std::to_string(window));
        options.median_window = window;
    }
    options.analysis = analysis_options(args);
    return options;
}

AnnotateJob parse_annotate(const Args& args) {
    if (args.positionals().size() != 1) throw UsageError("expected exactly one VIDEO (see --help)");
    AnnotateJob job;
    job.video = args.positionals().front();
    const auto output = args.value("--output");
    if (!output) throw UsageError("-o OUT.eaf is required");
    job.output = *output;
    job.csv = args.value("--csv");
    job.merge = args.value("--merge");
    job.timeline = args.value("--timeline");
    job.truth = args.value("--truth");
    job.overlay = args.value("--overlay");
    job.timeseries = !args.flag("--no-timeseries");
    job.document.occlusion = !args.flag("--no-occlusion");
    job.force = args.flag("--force");
    job.replace_ours = args.flag("--replace-ours");
    if (job.truth && !job.timeline) throw UsageError("--truth draws under the timeline: give --timeline OUT.png too");
    if (job.replace_ours && !job.merge) throw UsageError("--replace-ours goes with --merge");
    job.options = analyzer_options(args);
    // The state models, resolved here as AnalyzerOptions documents it and handed to the analyzer
    // by path, so that the tiers checked against --merge are the tiers the run writes.
    if (job.options.state_models.empty()) {
        const std::string shipped =
            (job.options.models_dir.empty() ? default_models_dir() : job.options.models_dir) + "/states.txt";
        std::error_code ec;
        job.options.state_models = std::filesystem::exists(shipped, ec) ? shipped : "none";
    }
    return job;
}

// The output slots of one run (indices into its OutputSet).
struct AnnotateOutputs {
    std::size_t eaf = 0;
    std::string series_path, tsconf_path;
    std::optional<std::size_t> series, tsconf, csv, timeline, overlay;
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
    if (job.csv) out.csv = files.add_output(*job.csv, "the --csv file");
    if (job.timeline) out.timeline = files.add_output(*job.timeline, "the --timeline file");
    if (job.overlay) out.overlay = files.add_output(*job.overlay, "the --overlay file");
    return out;
}

// The progress line on stderr: one line redrawn on a terminal, a line now and then elsewhere.
ProgressCallback progress_printer(const std::string& video) {
    struct State {
        std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
        double last_drawn = -1e9;
        std::int64_t drawn_frames = -1;
    };
    auto state = std::make_shared<State>();
    const bool redraw = stderr_is_terminal();
    return [state, redraw, video](const Progress& p) {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - state->started).count();
        const bool last = p.frames_total > 0 && p.frames_done >= p.frames_total;
        if (p.frames_done == state->drawn_frames) return true;  // the end is reported twice
        if (!last && elapsed - state->last_drawn < (redraw ? 0.25 : 10.0)) return true;
        state->last_drawn = elapsed;
        state->drawn_frames = p.frames_done;
        const double fps = elapsed > 0 ? p.frames_done / elapsed : 0.0;
        const char* end = redraw ? "   \r" : "\n";
        if (p.frames_total > 0) {
            const double eta = fps > 0 ? (p.frames_total - p.frames_done) / fps : 0.0;
            std::fprintf(stderr, "%s: frame %lld/%lld (%3.0f%%)  %.0f fps  %s left%s", video.c_str(),
                         (long long)p.frames_done, (long long)p.frames_total,
                         100.0 * double(p.frames_done) / double(p.frames_total), fps, clock_text(eta).c_str(), end);
        } else {
            std::fprintf(stderr, "%s: frame %lld  %.0f fps%s", video.c_str(), (long long)p.frames_done, fps, end);
        }
        std::fflush(stderr);
        return true;
    };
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
    if (out.csv) files.write(*out.csv, [&](const std::string& tmp) { write_frames_csv(track, tmp, true); });
    if (out.timeline)
        files.write(*out.timeline, [&](const std::string& tmp) {
            write_timeline_png(track_timeline(track, truth_eaf ? &*truth_eaf : nullptr), tmp, {}, true);
        });
    if (out.overlay)
        files.write_interruptible(*out.overlay, overlay_scratch_path(files.temporary_path(*out.overlay)),
                                  [&](const std::string& tmp) { write_overlay_video(job.video, track, tmp, {}, true); });
    return doc;
}

void print_summary(const AnnotateJob& job, const Track& track, const EafDocument& doc, const MergeResult& merged,
                   bool have_states, const std::string& backup) {
    std::size_t annotations = 0;
    for (const auto& t : doc.tiers) annotations += t.segments.size();
    const double found = track.frames.empty() ? 0.0 : 100.0 * double(track.faces_found()) / double(track.frames.size());
    // Frames decoded, against the container's count when it gives one.
    const std::string of_container =
        track.video.container_frames > 0 ? " of " + std::to_string(track.video.container_frames) + " in the container" : "";
    std::printf("%s: %zu frames decoded%s, face found in %zu (%.1f%%)\n", job.video.c_str(), track.frames.size(),
                of_container.c_str(), track.faces_found(), found);
    if (!have_states) std::printf("no facial-state models (see --states): the state tiers are left out\n");
    if (job.merge) {
        std::printf("wrote %s: %s with %zu tiers added (%zu annotations)%s\n", job.output.c_str(), job.merge->c_str(),
                    merged.added_tiers.size() + merged.replaced_tiers.size(), annotations,
                    backup.empty() ? "" : (", original kept as " + backup).c_str());
    } else {
        std::printf("wrote %s (%zu tiers, %zu annotations)\n", job.output.c_str(), doc.tiers.size(), annotations);
    }
    for (const auto& lf : doc.linked_files) std::printf("wrote %s\n", lf.path.c_str());
    for (const auto& p : {job.csv, job.timeline, job.overlay})
        if (p) std::printf("wrote %s\n", p->c_str());
    // A truncated or damaged video is still a result (exit 0), but it says so (issue 9).
    if (track.video.ended_early) {
        std::fflush(stdout);
        std::fprintf(stderr, "warning: %s: the video ended after %zu of %lld frames (damaged or truncated file)\n",
                     job.video.c_str(), track.frames.size(), (long long)track.video.container_frames);
    }
}
}  // namespace

int cmd_annotate(const std::vector<std::string>& argv) {
    const Args args(argv,
                    {"--output", "--csv", "--pose", "--yaw-threshold", "--pitch-threshold", "--roll-threshold",
                     "--hysteresis", "--min-duration", "--cutoff", "--verify-interval", "--redetect-interval",
                     "--max-frames", "--models", "--shape-predictor", "--merge", "--timeline", "--truth", "--overlay",
                     "--states", "--landmarks", "--nod-swing", "--shake-swing", "--min-swings", "--tilt-threshold",
                     "--turn-threshold", "--min-hold", "--min-blink", "--max-blink", "--median-window"},
                    {"--force", "--no-smoothing", "--progress", "--quiet", "--help", "--replace-ours", "--no-timeseries",
                     "--no-occlusion"},
                    {{"-o", "--output"}, {"-h", "--help"}, {"-f", "--force"}, {"-q", "--quiet"}});
    if (args.flag("--help")) {
        std::cout << annotate_help;
        return 0;
    }
    const AnnotateJob job = parse_annotate(args);
    std::optional<StateClassifier> state_models;
    if (job.options.state_models != "none") state_models = StateClassifier::load(job.options.state_models);

    OutputSet files(job.force);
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

    const bool show_progress = args.flag("--progress") || (!args.flag("--quiet") && stderr_is_terminal());
    VideoAnalyzer analyzer(job.options);
    const Track track = analyzer.analyze(job.video, show_progress ? progress_printer(job.video) : ProgressCallback());
    if (show_progress && stderr_is_terminal()) std::fprintf(stderr, "\n");

    MergeResult merged;
    const EafDocument doc = write_outputs(job, track, truth_eaf, merge_options, files, out, merged);
    files.commit();
    print_summary(job, track, doc, merged, analyzer.state_models() != nullptr, files.backup_path(out.eaf));
    return 0;
}

}  // namespace slface::cli
