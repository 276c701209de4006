// slface bench: the tracker pipeline against the baseline of running dlib's HOG detector and
// the 68-point predictor on every frame, on the same video, in the same process.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>


#include "args.hpp"
#include "../src/core/video_decoder.hpp"
#include "../src/face/shape_regressor.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "slface/core/video_reader.hpp"

namespace slface::cli {

namespace {
const char* bench_help =
    "usage: slface bench VIDEO [--max-frames N] [--baseline-every N] [--verify-interval N]\n"
    "                          [--redetect-interval N] [--threads N] [--models DIR]\n"
    "                          [--shape-predictor FILE] [--decoder-threads N]\n"
    "\n"
    "Times, in this one process and one after the other on the same file, end to end (decoding\n"
    "included, on its own thread ahead of the work, as annotate decodes):\n"
    "  decode    decoding alone, FFmpeg's decoder on one thread per core (the ceiling of any\n"
    "            pipeline);\n"
    "  baseline  the naive pipeline: dlib's own HOG face detector on every frame, then dlib's own\n"
    "            68-point predictor and solvePnP (the head pose) on the face it found; the\n"
    "            decoder on one thread per core, as OpenCV's VideoCapture runs it;\n"
    "  slface    the annotate pipeline (tracking with dlib's detector model and landmarks with\n"
    "            dlib's shape model, both by libslface's own kernels; visibility, head pose, the\n"
    "            22 points, features, smoothing) as VideoAnalyzer::run runs it, with its\n"
    "            decoder threads (VideoReader: 1 up to 720x576, else one per core);\n"
    "  plain     the same pipeline without the occlusion model (every region counted visible:\n"
    "            AnalyzerOptions::detect_occlusion = false), to tell what it costs: twice, then\n"
    "            slface once more (with, without, without, with; the sums are compared).\n"
    "Prints the frames per second of each, the speed-up (baseline time / slface time), slface's\n"
    "share of the decoding speed, the occlusion model's share of slface's time (slface against\n"
    "plain), the share of frames with a face for each, and how far slface's landmarks lie from\n"
    "the baseline's (mean distance over the 68 points / the outer eye-corner distance).\n"
    "--baseline-every N times the baseline on every N-th frame only (its cost per\n"
    "frame does not depend on the frames before: the time is scaled to all frames; for large\n"
    "videos, where it takes long). --threads N: slface's threads per video, as annotate takes\n"
    "them (default 0: automatic).\n"
    "\n"
    "Then where each pipeline's time goes, timed stage by stage (ms per frame and share of that\n"
    "pipeline's time; FrameStream::timings for slface):\n"
    "  baseline  the HOG detector; the 68-point predictor; solvePnP; the rest (waiting for the\n"
    "            decoder);\n"
    "  slface    the tracker (FaceTracker::next and update), and within it the frontal detector\n"
    "            on the whole frame, around the face, and the profile cascade (with their runs);\n"
    "            the 68-point predictor (fits: one per frame with a box, two on a refit); the\n"
    "            visibility model; the head pose, the 22 points and the features; the smoothing\n"
    "            and the frame callback; the rest (conversions, copies, waiting for the decoder).\n"
    "\n"
    "  --max-frames N           time only the first N frames\n"
    "  --baseline-every N       time the baseline on every N-th frame (default 1)\n"
    "  --verify-interval N      slface's tracker: check the face with the detector every N frames\n"
    "  --redetect-interval N    slface's tracker: the full-frame detector every N frames\n"
    "  --threads N              slface's threads per video (default 0: automatic)\n"
    "  --decoder-threads N      slface's decoder threads (default 0: automatic)\n"
    "  --models DIR             folder of the shipped models\n"
    "  --shape-predictor FILE   dlib's 68-point model (both pipelines)\n";

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

// The baseline's time, by stage.
struct BaselineTimes {
    double detector = 0, landmarks = 0, pose = 0;
};

// Where each pipeline's time went: ms per frame and share of the pipeline's time.
void print_stages(const BaselineTimes& base, double base_total, const StreamTimings& t, double slface_seconds, std::size_t frames) {
    const double n = double(frames);
    auto row = [&](const char* pipeline, const char* stage, double seconds, double total, const std::string& note) {
        std::printf("  %-9s %-26s %6.3f %5.1f%%%s\n", pipeline, stage, 1000 * seconds / n, 100 * seconds / std::max(1e-12, total),
                    note.empty() ? "" : ("  " + note).c_str());
    };
    auto runs = [](std::int64_t k) { return std::to_string(k) + " runs"; };
    std::printf("where the time goes (ms/frame, share of the pipeline's time):\n");
    row("baseline", "HOG detector", base.detector, base_total, "");
    row("", "68-point predictor", base.landmarks, base_total, "");
    row("", "solvePnP", base.pose, base_total, "");
    row("", "the rest", std::max(0.0, base_total - base.detector - base.landmarks - base.pose), base_total, "");
    row("slface", "tracker", t.tracker, slface_seconds, "");
    row("", "  detector, whole frame", t.full_detection, slface_seconds, runs(t.full_detections));
    row("", "  detector, around face", t.region_detection, slface_seconds, runs(t.region_detections));
    row("", "  profile cascade", t.profile_detection, slface_seconds, runs(t.profile_detections));
    row("", "68-point predictor", t.landmarks, slface_seconds, std::to_string(t.fits) + " fits");
    row("", "visibility model", t.visibility, slface_seconds, std::to_string(t.fits) + " calls");
    row("", "pose, 22 points, features", t.observation, slface_seconds, "");
    row("", "smoothing, callback", t.output, slface_seconds, "");
    const double staged = t.tracker + t.landmarks + t.visibility + t.observation + t.output;
    row("", "the rest", std::max(0.0, slface_seconds - staged), slface_seconds, "");
}
AnalyzerOptions bench_options(const Args& args) {
    AnalyzerOptions options;
    options.max_frames = args.integer("--max-frames", 0, 0, 1L << 40);
    options.tracker.verify_interval = int(args.integer("--verify-interval", options.tracker.verify_interval, 0, 100000));
    options.tracker.redetect_interval = int(args.integer("--redetect-interval", options.tracker.redetect_interval, 0, 100000));
    options.shape_predictor_path = args.value_or("--shape-predictor", "");
    options.models_dir = args.value_or("--models", "");
    options.threads = int(args.integer("--threads", 0, 0, 64));
    return options;
}

// Decoding alone: frames and seconds.
std::pair<std::size_t, double> decode_pass(const std::string& video, std::int64_t max_frames, int decoder_threads) {
    const auto t0 = clock_type::now();
    VideoReader reader(video, true, max_frames, decoder_threads);
    DecodedFrame frame;
    std::size_t frames = 0;
    while (reader.read(frame)) ++frames;
    return {frames, seconds_since(t0)};
}

// The naive pipeline on every `every`-th frame, its stage times scaled to all frames; the
// landmarks it found by frame.
struct BaselineRun {
    BaselineTimes times;
    double seconds = 0;  // end to end, decoding included, scaled
    std::size_t frames = 0, timed = 0, found = 0;
    std::map<std::int64_t, FaceLandmarks> landmarks;
};
// dlib's own 68-point predictor, as a naive pipeline uses it (libslface runs its own kernels on
// the same model: LandmarkDetector).
FaceLandmarks dlib_landmarks(const detail::DlibShapePredictor& predictor, const cv::Mat& gray, const Box& box) {
    const detail::ShapeRect rect{long(box.x + 0.5f), long(box.y + 0.5f), long(box.x + box.width - 0.5f),
                                 long(box.y + box.height - 0.5f)};
    std::vector<long> xy;
    predictor.predict_points(gray, rect, xy);
    FaceLandmarks lm;
    for (int i = 0; i < shape_point_count; ++i) lm.shape[i] = {float(xy[std::size_t(2 * i)]), float(xy[std::size_t(2 * i + 1)])};
    lm.derive_from_shape();
    return lm;
}

BaselineRun baseline_pass(const std::string& video, const AnalyzerOptions& options, const VideoAnalyzer& analyzer, long every,
                          int decoder_threads) {
    BaselineRun run;
    FaceDetector detector(options.tracker);
    detector.use_dlib_kernels(true);  // dlib's own HOG code, as a naive pipeline runs it
    const detail::DlibShapePredictor predictor(
        options.shape_predictor_path.empty() ? LandmarkDetector::default_model_path() : options.shape_predictor_path);
    const auto t_all = clock_type::now();
    VideoReader reader(video, true, options.max_frames, decoder_threads);
    DecodedFrame frame;
    double decode_wait = 0;
    for (auto t = clock_type::now(); reader.read(frame); t = clock_type::now()) {
        decode_wait += seconds_since(t);
        if (run.frames++ % std::size_t(every) != 0) continue;
        ++run.timed;
        auto t0 = clock_type::now();
        const auto face = pick_signer(detector.detect(frame.gray), frame.gray.cols, frame.gray.rows);
        run.times.detector += seconds_since(t0);
        if (!face) continue;
        t0 = clock_type::now();
        const FaceLandmarks lm = dlib_landmarks(predictor, frame.gray, face->box);
        run.times.landmarks += seconds_since(t0);
        t0 = clock_type::now();
        (void)analyzer.pose_estimator().estimate(frame.bgr, lm, face->box);
        run.times.pose += seconds_since(t0);
        ++run.found;
        run.landmarks.emplace(frame.index, lm);
    }
    const double scale = double(run.frames) / double(std::max<std::size_t>(1, run.timed));
    const double work = run.times.detector + run.times.landmarks + run.times.pose;
    run.times = {run.times.detector * scale, run.times.landmarks * scale, run.times.pose * scale};
    // Every-frame time: the work scaled, plus what it waited for the decoder (at most the decoding).
    run.seconds = every == 1 ? seconds_since(t_all) : work * scale + std::min(decode_wait, seconds_since(t_all) - work);
    return run;
}
// The annotate pipeline, end to end, as VideoAnalyzer::run runs it (decoding included).
struct SlfaceRun {
    double seconds = 0;
    std::size_t frames = 0;
    StreamTimings timings;
    bool ended_early = false;
    long long container_frames = 0;
    int decoder_threads = 0;
};

SlfaceRun slface_pass(const std::string& video, VideoAnalyzer& analyzer, const AnalyzerOptions& options,
                      int decoder_threads, const FrameCallback& on_frame) {
    SlfaceRun run;
    FrameStream stream(analyzer, on_frame, options.threads);
    const auto t0 = clock_type::now();
    VideoReader reader(video, true, options.max_frames, decoder_threads);
    DecodedFrame frame;
    while (reader.read(frame)) {
        ++run.frames;
        stream.push(frame.bgr, frame.time_ms, frame.gray);
    }
    stream.finish();
    run.seconds = seconds_since(t0);
    run.timings = stream.timings();
    run.ended_early = reader.info().ended_early;
    run.container_frames = (long long)reader.info().container_frames;
    run.decoder_threads = reader.decoder_threads();
    return run;
}
}  // namespace

int cmd_bench(const std::vector<std::string>& argv) {
    const Args args(argv, {"--max-frames", "--verify-interval", "--redetect-interval", "--shape-predictor", "--models",
                           "--baseline-every", "--threads", "--decoder-threads"},
                    {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << bench_help;
        return 0;
    }
    if (args.positionals().size() != 1) throw UsageError("expected exactly one VIDEO (see --help)");
    const std::string video = args.positionals().front();
    const long every = args.integer("--baseline-every", 1, 1, 100000);
    const int decoder_threads = int(args.integer("--decoder-threads", 0, 0, 64));
    const int per_core = detail::online_processors();  // OpenCV's choice
    AnalyzerOptions options = bench_options(args);
    const VideoInfo info = probe_video(video);
    VideoAnalyzer analyzer(options);

    const auto [decoded, decode_seconds] = decode_pass(video, options.max_frames, per_core);
    const BaselineRun base = baseline_pass(video, options, analyzer, every, per_core);

    std::size_t slface_found = 0, compared = 0;
    double error_sum = 0.0;
    const SlfaceRun run = slface_pass(video, analyzer, options, decoder_threads, [&](const FrameResult& f) {
        if (!f.face) return;
        ++slface_found;
        const auto it = base.landmarks.find(f.index);
        if (it == base.landmarks.end() || !f.face->fitted) return;  // a profile frame has no points to compare
        const auto& ref = it->second.shape;
        const double iod = std::hypot(ref[45].x - ref[36].x, ref[45].y - ref[36].y);
        double sum = 0.0;
        for (int k = 0; k < shape_point_count; ++k)
            sum += std::hypot(f.face->landmarks.shape[k].x - ref[k].x, f.face->landmarks.shape[k].y - ref[k].y);
        error_sum += sum / shape_point_count / std::max(1.0, iod);
        ++compared;
    });
    const double slface_seconds = run.seconds;
    const std::size_t frames = run.frames;
    if (frames == 0) throw Error(ErrorCode::decode, video + ": no frame could be decoded");
    if (run.ended_early)
        std::fprintf(stderr, "warning: %s: the video ended after %zu of %lld frames (damaged or truncated file)\n",
                     video.c_str(), frames, run.container_frames);
    // The same pipeline without the occlusion model (AnalyzerOptions::detect_occlusion), twice,
    // and the whole pipeline once more after them (with, without, without, with: a machine
    // that slows down or speeds up steadily meanwhile weighs on both alike).
    AnalyzerOptions plain_options = options;
    plain_options.detect_occlusion = false;
    VideoAnalyzer plain_analyzer(plain_options);
    const SlfaceRun plain1 = slface_pass(video, plain_analyzer, plain_options, decoder_threads, {});
    const SlfaceRun plain2 = slface_pass(video, plain_analyzer, plain_options, decoder_threads, {});
    const SlfaceRun again = slface_pass(video, analyzer, options, decoder_threads, {});
    const double with_seconds = slface_seconds + again.seconds, without_seconds = plain1.seconds + plain2.seconds;

    const auto pct = [&](std::size_t n, std::size_t of) { return 100.0 * double(n) / double(std::max<std::size_t>(1, of)); };
    const double n = double(frames);
    std::printf("video:    %s, %dx%d, %.2f fps, %zu frames\n", video.c_str(), info.width, info.height, info.fps, frames);
    std::printf("decode:   %.2f ms/frame (%.1f fps), %d decoder threads (slface: %d, baseline: %d)\n",
                1000 * decode_seconds / double(decoded), double(decoded) / decode_seconds, per_core, run.decoder_threads,
                per_core);
    std::printf("baseline: %.2f ms/frame (%.1f fps), face in %zu of %zu timed frames (%.1f%%)%s\n", 1000 * base.seconds / n,
                n / base.seconds, base.found, base.timed, pct(base.found, base.timed),
                every > 1 ? (", every " + std::to_string(every) + "th frame timed").c_str() : "");
    std::printf("slface:   %.2f ms/frame (%.1f fps), face in %zu (%.1f%%)\n", 1000 * slface_seconds / n, n / slface_seconds,
                slface_found, pct(slface_found, frames));
    std::printf("speed-up: %.2fx (baseline time / slface time)\n", base.seconds / slface_seconds);
    std::printf("of decoding: %.1f%% (slface fps / decode fps)\n", 100.0 * (n / slface_seconds) / (double(decoded) / decode_seconds));
    std::printf("occlusion model: %.1f%% of slface's time (slface %.2f and %.2f ms/frame with it, %.2f and %.2f "
                "without; fps without / with: %.3f)\n",
                100.0 * (with_seconds - without_seconds) / with_seconds, 1000 * slface_seconds / n, 1000 * again.seconds / n,
                1000 * plain1.seconds / n, 1000 * plain2.seconds / n, with_seconds / without_seconds);
    std::printf("landmarks vs baseline: mean %.4f of the outer eye-corner distance over %zu frames\n",
                compared ? error_sum / double(compared) : 0.0, compared);
    print_stages(base.times, base.seconds, run.timings, slface_seconds, frames);
    return 0;
}

}  // namespace slface::cli
