#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <unistd.h>

#include "args.hpp"
#include "annotate_job.hpp"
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
    "--timeline, --overlay, --pose-file) may be an input (VIDEO, the --merge file unless\n"
    "merged in place, --truth, the state models, the files in --models, the shape predictor)\n"
    "or another output, under any name (a symbolic or hard link): that is refused, --force or\n"
    "not. An existing file at an output path is refused unless --force. The outputs are\n"
    "written to temporary files beside them and renamed into place together at the end: a run\n"
    "that fails or is interrupted (Ctrl-C, SIGTERM, SIGHUP) leaves none of them (only SIGKILL,\n"
    "which no program can catch, leaves hidden .slface-tmp-* files). These refusals, a missing\n"
    "or read-only output folder, and a --merge file the merge would refuse (not EAF, a tier\n"
    "name it has) come before the analysis.\n"
    "\n"
    "  -o, --output OUT.eaf     the ELAN file to write (required; not '-': its time-series\n"
    "                           files go beside it)\n"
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
    "                           the occlusion as the .eaf has them); '-': to standard output\n"
    "                           (the summary then goes to standard error)\n"
    "  --format FORMAT          the --csv layout: slface (default, above) or openface: OpenFace\n"
    "                           2.2's CSV as FeatureExtraction -pose -2Dfp writes it (frame,\n"
    "                           face_id, timestamp, confidence, success, pose_Tx..pose_Rz in\n"
    "                           radians, x_0..x_67, y_0..y_67; \", \" between cells), then the\n"
    "                           slface columns from yaw on; no gaze, 3D points or action units\n"
    "  --pose-file OUT.pose     the points of every frame as a pose-format (v0.2) .pose file,\n"
    "                           confidence 0 where there is no face; '-': standard output\n"
    "  --pose-points N          the points of --pose-file: 68 (dlib's, default) or 22 (the\n"
    "                           extended points of the states)\n"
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
    "  --assume-visible         no occlusion detection: every part of the face counts as seen,\n"
    "                           so states are classified also under a hand (for video where\n"
    "                           nothing passes in front of the face; about a tenth faster)\n"
    "  --verify-interval N      check the tracked face with the detector every N frames (8)\n"
    "  --redetect-interval N    run the full-frame detector every N frames (96)\n"
    "  --max-frames N           analyse only the first N frames\n"
    "  --threads N              threads for the video (1: serial; default 0, automatic: 2 on a\n"
    "                           machine with 2 cores or more); the results are the same\n"
    "  --spill-dir DIR          where a long video's frame records go past 16384 frames\n"
    "                           (1.2 KB a frame, unlinked at once; default $TMPDIR, else /tmp)\n"
    "  --models DIR             folder of the shipped models\n"
    "  --shape-predictor FILE   dlib's 68-point model\n"
    "  --progress / --quiet     force / suppress the progress line (default: on a terminal)\n";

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
    job.pose_file = args.value("--pose-file");
    if (const auto format = args.value("--format")) {
        if (!job.csv) throw UsageError("--format is the layout of --csv: give --csv FILE too");
        const auto parsed = parse_csv_format(*format);
        if (!parsed) throw UsageError("--format must be slface or openface, not '" + *format + "'");
        job.csv_format = *parsed;
    }
    if (const auto points = args.value("--pose-points")) {
        if (!job.pose_file) throw UsageError("--pose-points goes with --pose-file");
        const auto parsed = parse_pose_points(*points);
        if (!parsed) throw UsageError("--pose-points must be 68 or 22, not '" + *points + "'");
        job.pose_points = *parsed;
    }
    check_stdout_outputs(job);
    job.options = analyzer_options(args);
    return job;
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

}  // namespace

int cmd_annotate(const std::vector<std::string>& argv) {
    std::set<std::string> valued = analysis_valued_options(), flags = analysis_flag_options();
    valued.insert({"--output", "--csv", "--merge", "--timeline", "--truth", "--overlay", "--format", "--pose-file",
                   "--pose-points"});
    flags.insert({"--force", "--progress", "--quiet", "--help", "--replace-ours", "--no-timeseries", "--no-occlusion"});
    const Args args(argv, valued, flags, {{"-o", "--output"}, {"-h", "--help"}, {"-f", "--force"}, {"-q", "--quiet"}});
    if (args.flag("--help")) {
        std::cout << annotate_help;
        return 0;
    }
    const AnnotateJob job = parse_annotate(args);
    const bool show_progress = args.flag("--progress") || (!args.flag("--quiet") && stderr_is_terminal());
    OutputSet files(job.force);
    std::optional<VideoAnalyzer> analyzer;  // the models are loaded after the refusals
    const AnnotateResult result = run_annotate(
        job, [&]() -> VideoAnalyzer& { return analyzer.emplace(job.options); }, files,
        show_progress ? progress_printer(job.video) : ProgressCallback());
    if (show_progress && stderr_is_terminal()) std::fprintf(stderr, "\n");
    print_annotate_summary(job, result);
    return 0;
}

}  // namespace slface::cli
