// slface bench: the tracker pipeline against the baseline of running dlib's HOG detector and
// the 68-point predictor on every frame, on the same video, in the same process.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>


#include "args.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {
const char* bench_help =
    "usage: slface bench VIDEO [--max-frames N] [--verify-interval N] [--redetect-interval N]\n"
    "\n"
    "Runs two pipelines on the same decoded frames, in this one process, frame by frame in turn\n"
    "(so that both see the machine in the same state):\n"
    "  baseline  dlib's HOG face detector on every frame, then the 68-point predictor;\n"
    "  slface    the annotate pipeline (tracking, landmarks, visibility, head pose, smoothing).\n"
    "Decoding is done ahead on another thread and counted in neither. Prints the time per frame\n"
    "of each, the speed-up ratio, the share of frames with a face for each, and how far the\n"
    "tracked landmarks lie from the baseline's (mean distance over the 68 points / the outer\n"
    "eye-corner distance).\n"
    "\n"
    "Then where each pipeline's time goes, timed stage by stage in the same run (ms per frame\n"
    "and share of that pipeline's time; FrameStream::timings for slface):\n"
    "  baseline  the HOG detector; the 68-point predictor;\n"
    "  slface    the tracker (FaceTracker::next and update), and within it the frontal detector\n"
    "            on the whole frame, around the face, and the profile cascade (with their runs);\n"
    "            the 68-point predictor (fits: one per frame with a box, two on a refit); the\n"
    "            visibility model; the head pose, the 22 points and the features; the smoothing\n"
    "            and the frame callback (the comparison above); the rest (conversions, copies).\n";

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

// The baseline's time, by stage.
struct BaselineTimes {
    double detector = 0, landmarks = 0;
};

// Where each pipeline's time went: ms per frame and share of the pipeline's time.
void print_stages(const BaselineTimes& base, const StreamTimings& t, double slface_seconds, std::size_t frames) {
    const double n = double(frames), base_total = base.detector + base.landmarks;
    auto row = [&](const char* pipeline, const char* stage, double seconds, double total, const std::string& note) {
        std::printf("  %-9s %-26s %6.3f %5.1f%%%s\n", pipeline, stage, 1000 * seconds / n, 100 * seconds / std::max(1e-12, total),
                    note.empty() ? "" : ("  " + note).c_str());
    };
    auto runs = [](std::int64_t k) { return std::to_string(k) + " runs"; };
    std::printf("where the time goes (ms/frame, share of the pipeline's time):\n");
    row("baseline", "HOG detector", base.detector, base_total, "");
    row("", "68-point predictor", base.landmarks, base_total, "");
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
    return options;
}
}  // namespace

int cmd_bench(const std::vector<std::string>& argv) {
    const Args args(argv, {"--max-frames", "--verify-interval", "--redetect-interval", "--shape-predictor", "--models"},
                    {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << bench_help;
        return 0;
    }
    if (args.positionals().size() != 1) throw UsageError("expected exactly one VIDEO (see --help)");
    const std::string video = args.positionals().front();

    const AnalyzerOptions options = bench_options(args);
    const VideoInfo info = probe_video(video);
    VideoAnalyzer analyzer(options);
    const LandmarkDetector& landmarks = analyzer.landmark_detector();
    FaceDetector detector(options.tracker);
    std::map<std::int64_t, FaceLandmarks> pending;  // baseline landmarks awaiting the pipeline's frame

    std::optional<FaceLandmarks> reference;  // the baseline's landmarks of the current frame
    std::size_t frames = 0, baseline_found = 0, slface_found = 0, compared = 0;
    double error_sum = 0.0;
    FrameStream stream(analyzer, [&](const FrameResult& f) {
        // Called inside push(), a few frames late: compare with the baseline of that frame.
        if (!f.face) return;
        ++slface_found;
        const auto it = pending.find(f.index);
        if (it == pending.end() || !f.face->fitted) return;  // a profile frame has no points to compare
        const auto& ref = it->second.shape;
        const double iod = std::hypot(ref[45].x - ref[36].x, ref[45].y - ref[36].y);
        double sum = 0.0;
        for (int k = 0; k < shape_point_count; ++k)
            sum += std::hypot(f.face->landmarks.shape[k].x - ref[k].x, f.face->landmarks.shape[k].y - ref[k].y);
        error_sum += sum / shape_point_count / std::max(1.0, iod);
        ++compared;
        pending.erase(it);
    });

    VideoReader reader(video, true, options.max_frames);
    DecodedFrame frame;
    double slface_seconds = 0.0;
    BaselineTimes base;
    while (reader.read(frame)) {
        ++frames;
        auto t0 = clock_type::now();
        const auto face = pick_signer(detector.detect(frame.gray), frame.gray.cols, frame.gray.rows);
        base.detector += seconds_since(t0);
        t0 = clock_type::now();
        reference = face ? std::optional<FaceLandmarks>(landmarks.detect(frame.gray, face->box)) : std::nullopt;
        base.landmarks += seconds_since(t0);
        if (reference) {
            ++baseline_found;
            pending.emplace(frame.index, *reference);
        }
        t0 = clock_type::now();
        stream.push(frame.bgr, frame.time_ms, frame.gray);
        slface_seconds += seconds_since(t0);
    }
    const auto t0 = clock_type::now();
    stream.finish();
    slface_seconds += seconds_since(t0);
    if (frames == 0) throw Error(ErrorCode::decode, video + ": no frame could be decoded");
    if (reader.info().ended_early)
        std::fprintf(stderr, "warning: %s: the video ended after %zu of %lld frames (damaged or truncated file)\n",
                     video.c_str(), frames, (long long)reader.info().container_frames);

    const double baseline_seconds = base.detector + base.landmarks;
    const auto pct = [&](std::size_t n) { return 100.0 * double(n) / double(frames); };
    std::printf("video:    %s, %dx%d, %.2f fps, %zu frames\n", video.c_str(), info.width, info.height, info.fps, frames);
    std::printf("baseline: %.2f ms/frame (%.1f fps), face in %zu (%.1f%%)\n", 1000 * baseline_seconds / frames,
                frames / baseline_seconds, baseline_found, pct(baseline_found));
    std::printf("slface:   %.2f ms/frame (%.1f fps), face in %zu (%.1f%%)\n", 1000 * slface_seconds / frames,
                frames / slface_seconds, slface_found, pct(slface_found));
    std::printf("speed-up: %.2fx (baseline time / slface time)\n", baseline_seconds / slface_seconds);
    std::printf("landmarks vs baseline: mean %.4f of the outer eye-corner distance over %zu frames\n",
                compared ? error_sum / compared : 0.0, compared);
    print_stages(base, stream.timings(), slface_seconds, frames);
    return 0;
}

}  // namespace slface::cli
