// The pipelined FrameStream (AnalyzerOptions::threads) against the serial one, and one
// VideoAnalyzer shared by several threads: every TrackFrame field exactly the same.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <cstring>
#include <map>
#include <sstream>
#include <thread>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "slface/pipeline/analyzer.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

AnalyzerOptions with_threads(int threads) {
    AnalyzerOptions o;
    o.threads = threads;
    return o;
}

// Exactly equal, bit for bit (NaN equals NaN, 0 and -0 differ).
template <class T>
bool same_bits(const T& a, const T& b) {
    static_assert(std::is_trivially_copyable_v<T>);
    return std::memcmp(&a, &b, sizeof(T)) == 0;
}
bool same(const Box& a, const Box& b) { return a.x == b.x && a.y == b.y && a.width == b.width && a.height == b.height; }
bool same(const HeadPose& a, const HeadPose& b) {
    return same_bits(a.yaw, b.yaw) && same_bits(a.pitch, b.pitch) && same_bits(a.roll, b.roll);
}
template <std::size_t N>
bool same(const std::array<Point2, N>& a, const std::array<Point2, N>& b) {
    for (std::size_t i = 0; i < N; ++i)
        if (!same_bits(a[i].x, b[i].x) || !same_bits(a[i].y, b[i].y)) return false;
    return true;
}
bool same(const FacialFeatures& a, const FacialFeatures& b) {
    for (int i = 0; i < facial_feature_count; ++i)
        if (!same_bits(a.value[std::size_t(i)], b.value[std::size_t(i)]) || a.measured[std::size_t(i)] != b.measured[std::size_t(i)])
            return false;
    return true;
}
bool same(const Visibility& a, const Visibility& b) {
    for (int i = 0; i < face_region_count; ++i)
        if (!same_bits(a[std::size_t(i)].visible, b[std::size_t(i)].visible)) return false;
    return true;
}
template <class T>
bool same(const std::optional<T>& a, const std::optional<T>& b) {
    return a.has_value() == b.has_value() && (!a || same(*a, *b));
}

// The first field of two TrackFrames that differs; "" when every field is the same.
std::string difference(const TrackFrame& a, const TrackFrame& b) {
    if (a.index != b.index) return "index";
    if (!same_bits(a.time_ms, b.time_ms)) return "time_ms";
    if (!same(a.box, b.box)) return "box";
    if (a.face_source != b.face_source) return "face_source";
    if (!same(a.shape, b.shape)) return "shape";
    if (!same(a.extended, b.extended)) return "extended";
    if (a.point_source != b.point_source) return "point_source";
    if (!same(a.pose, b.pose)) return "pose";
    for (std::size_t k = 0; k < 2; ++k)
        if (!same(a.pose_without_eye[k], b.pose_without_eye[k])) return "pose_without_eye";
    if (!same(a.smoothed, b.smoothed)) return "smoothed";
    if (!same(a.features, b.features)) return "features";
    if (!same(a.visibility, b.visibility)) return "visibility";
    if (!same_bits(a.pose_confidence, b.pose_confidence)) return "pose_confidence";
    for (int e = 0; e < facial_element_count; ++e) {
        const StatePrediction &x = a.states[std::size_t(e)], &y = b.states[std::size_t(e)];
        if (x.state != y.state || !same_bits(x.confidence, y.confidence)) return "states";
    }
    return "";
}

// Every frame of two tracks (and the whole-video analysis made from them) the same; reports
// the first frame that differs.
void require_same(const Track& a, const Track& b) {
    REQUIRE(a.frames.size() == b.frames.size());
    for (std::size_t i = 0; i < a.frames.size(); ++i) {
        const std::string field = difference(a.frames[i], b.frames[i]);
        INFO("frame " << i << ": " << field);
        REQUIRE(field.empty());
    }
    CHECK(a.video.frame_count == b.video.frame_count);
    CHECK(a.duration_ms == b.duration_ms);
    CHECK(a.head_events.size() == b.head_events.size());
    CHECK(a.blinks.size() == b.blinks.size());
    CHECK(a.occlusions.size() == b.occlusions.size());
    for (std::size_t k = 0; k < 3; ++k) CHECK(a.directions[k].size() == b.directions[k].size());
    CHECK(same(a.head_baseline, b.head_baseline));
}

// The serial analysis of a sample video, made once.
const Track& serial_track(const std::string& name) {
    static VideoAnalyzer serial(with_threads(1));
    static std::map<std::string, Track> done;
    auto it = done.find(name);
    if (it == done.end()) it = done.emplace(name, serial.analyze(slface_test::media(name))).first;
    return it->second;
}

std::size_t fitted_frames(const Track& t) {
    std::size_t n = 0;
    for (const auto& f : t.frames) n += f.shape.has_value();
    return n;
}

}  // namespace

// The first test case of this file: nothing else has started a thread in the process yet.
TEST_CASE("an analyzer leaves no thread running once made, so a process may fork right after", "[pipeline]") {
    const auto threads = [] {
        std::size_t n = 0;
        for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) n += e.is_directory() ? 1 : 0;
        return n;
    };
    const std::size_t before = threads();
    AnalyzerOptions o;
    o.threads = 2;  // the first stream's tracker is built on a second thread meanwhile
    VideoAnalyzer analyzer(o);
    CHECK(threads() == before);
    // A child forked at once analyses a photo (it would hang on a lock a thread it lacks held).
    const cv::Mat photo = cv::imread(slface_test::grace_hopper());
    REQUIRE(!photo.empty());
    std::fflush(nullptr);
    const pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        alarm(60);
        int code = 2;
        try {
            code = analyzer.analyze_image(photo).size() == 1 ? 0 : 1;
        } catch (...) {
        }
        _exit(code);
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    // The tracker built ahead still serves the first stream.
    FrameStream stream(analyzer, [](const FrameResult&) {}, 2);
    stream.push(photo, 0.0);
    stream.finish();
    CHECK(stream.frames() == 1);
}

TEST_CASE("threads: negative is refused (AnalyzerOptions before any model loads, FrameStream)", "[pipeline]") {
    CHECK_THROWS_AS(VideoAnalyzer(with_threads(-1)), Error);
    try {
        VideoAnalyzer bad(with_threads(-2));
        FAIL("no exception");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::invalid_argument);
    }
    VideoAnalyzer analyzer(with_threads(1));
    try {
        FrameStream bad(analyzer, {}, -1);
        FAIL("no exception");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::invalid_argument);
    }
    CHECK(FrameStream(analyzer, {}).timings().workers == 0);  // serial unless asked
    CHECK(FrameStream(analyzer, {}, 1).timings().workers == 0);
    CHECK(FrameStream(analyzer, {}, 2).timings().workers == 1);
    CHECK(FrameStream(analyzer, {}, 3).timings().workers == 2);
    CHECK(FrameStream(analyzer, {}, 0).timings().workers == (std::thread::hardware_concurrency() >= 2 ? 1 : 0));
}

TEST_CASE("the pipelined stream gives the serial results, every field of every frame", "[pipeline]") {
    for (const char* name : {"franck.mp4", "cap13_edit2.mp4"}) {
        INFO(name);
        const Track& serial = serial_track(name);
        // The whole videos: franck.mp4 4800 frames, cap13_edit2.mp4 765 (occlusions, far turns).
        CHECK(serial.frames.size() >= (std::string(name) == "franck.mp4" ? 4800u : 765u));
        CHECK(fitted_frames(serial) > serial.frames.size() / 2);
        VideoAnalyzer pipelined(with_threads(2));
        std::vector<TrackFrame> frames;
        FrameStream stream(pipelined, [&](const FrameResult& f) { frames.push_back(track_frame(f)); }, 2);
        VideoReader reader(slface_test::media(name));
        DecodedFrame frame;
        while (reader.read(frame)) stream.push(frame.bgr, frame.time_ms, frame.gray);
        stream.finish();
        require_same(serial, pipelined.finish_track(serial.video, std::move(frames)));
        require_same(serial, pipelined.analyze(slface_test::media(name)));
        // Most fits are made ahead, on the box the tracker then gives (all but the frames where a
        // detector ran or something was covered); a drift of BoxGuess from the tracker's
        // calibration would show here (and only cost time).
        const StreamTimings t = stream.timings();
        CHECK(t.workers == 1);
        CHECK(t.speculative_hits <= t.speculative_fits);
        CHECK(t.speculative_hits > t.fits * 3 / 4);
        CHECK(t.landmarks_ahead > 0);
        CHECK(t.landmarks_ahead < t.landmarks);
        WARN(name << ": " << t.speculative_hits << " of " << t.fits << " fits made ahead (" << t.speculative_fits
                  << " tried)");
    }
    // Two workers finish out of order; the frames still come out in order and the same.
    VideoAnalyzer three(with_threads(3));
    require_same(serial_track("cap13_edit2.mp4"), three.analyze(slface_test::media("cap13_edit2.mp4")));
}

TEST_CASE("a long video's frames in a file (spill_after_frames) give the same track", "[pipeline]") {
    // cap13_edit2.mp4's 765 frames past a limit of 200: the analysis and the whole-video steps
    // (states in slices, events, runs) read them from the file.
    AnalyzerOptions options = with_threads(1);
    options.spill_after_frames = 200;
    options.spill_dir = slface_test::scratch_dir("pipeline_spill").string();
    VideoAnalyzer analyzer(options);
    const Track spilled = analyzer.analyze(slface_test::media("cap13_edit2.mp4"));
    CHECK(spilled.frames.spilled());
    const Track& memory = serial_track("cap13_edit2.mp4");
    CHECK_FALSE(memory.frames.spilled());
    require_same(memory, spilled);
    for (std::size_t e = 0; e < spilled.state_segments.size(); ++e) {
        REQUIRE(spilled.state_segments[e].size() == memory.state_segments[e].size());
        for (std::size_t k = 0; k < spilled.state_segments[e].size(); ++k) {
            CHECK(spilled.state_segments[e][k].start_ms == memory.state_segments[e][k].start_ms);
            CHECK(spilled.state_segments[e][k].value == memory.state_segments[e][k].value);
        }
    }
    require_same(memory, Track(spilled));  // a copy has its own file

    // A folder that cannot take the file fails at once (the container's count is past the
    // limit), in one line naming it, not after the video's frames have been analysed.
    options.spill_dir = "/nonexistent/spill";
    VideoAnalyzer unwritable(options);
    std::int64_t reported = -1;
    try {
        unwritable.analyze(slface_test::media("cap13_edit2.mp4"), [&](const Progress& p) {
            reported = p.frames_done;
            return true;
        });
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::io);
        CHECK(std::string(e.what()).find("/nonexistent/spill") != std::string::npos);
    }
    CHECK(reported < 0);  // refused before the first progress report reached the caller
}

namespace {

// The common OpenCV loop: every frame decoded into the same Mat; here also blanked as soon as
// push() returns. Its results and run()'s (through a VideoReader, whose frames are never
// overwritten) must be `serial`'s.
void push_reused_buffer(const AnalyzerOptions& options, const Track& serial) {
    VideoAnalyzer analyzer(options);
    cv::VideoCapture cap(slface_test::media("cap13_edit2.mp4"), cv::CAP_FFMPEG);
    REQUIRE(cap.isOpened());
    std::vector<TrackFrame> frames;
    const std::thread::id caller = std::this_thread::get_id();
    bool on_caller = true;
    FrameStream stream(
        analyzer,
        [&](const FrameResult& f) {
            on_caller = on_caller && std::this_thread::get_id() == caller;
            frames.push_back(track_frame(f));
        },
        options.threads);
    cv::Mat frame;
    const uchar* buffer = nullptr;
    bool reused = true;
    while (cap.read(frame)) {
        if (buffer && frame.data != buffer) reused = false;
        buffer = frame.data;
        stream.push(frame, cap.get(cv::CAP_PROP_POS_MSEC));
        frame.setTo(cv::Scalar::all(0));  // at once, while a worker may be at it
    }
    stream.finish();
    CHECK(reused);  // the test does what it says
    CHECK(on_caller);
    REQUIRE(frames.size() == serial.frames.size());
    // The time stamps were this loop's own; the rest (the states too) must be run()'s.
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].time_ms = serial.frames[i].time_ms;
    require_same(serial, analyzer.finish_track(serial.video, std::move(frames)));
    require_same(serial, analyzer.analyze(slface_test::media("cap13_edit2.mp4")));
}

}  // namespace

TEST_CASE("FrameStream::push keeps a copy of what it reads later: a reused frame buffer gives run()'s results",
          "[pipeline]") {
    SECTION("the defaults (\"pnp\" and the ensemble's dlib points: the visibility and the tracker read the frame)") {
        push_reused_buffer(with_threads(2), serial_track("cap13_edit2.mp4"));
    }
    SECTION("the LEM's points and the SVR pose, which read the pixels too") {
        AnalyzerOptions o = with_threads(1);
        o.landmark_method = "lem";
        o.pose_method = "svr";
        const Track serial = VideoAnalyzer(o).analyze(slface_test::media("cap13_edit2.mp4"));
        std::size_t from_lem = 0;
        for (const auto& f : serial.frames)
            from_lem += std::count(f.point_source.begin(), f.point_source.end(), PointSource::lem);
        CHECK(from_lem > serial.frames.size());
        o.threads = 2;
        push_reused_buffer(o, serial);
    }
}

TEST_CASE("frame i comes out at the push of frame i + latency(): the look-ahead, and one more with a worker",
          "[pipeline]") {
    VideoAnalyzer analyzer(with_threads(1));
    std::vector<std::int64_t> out_serial, out_pipelined;
    FrameStream s(analyzer, [&](const FrameResult& f) { out_serial.push_back(f.index); });
    FrameStream p(analyzer, [&](const FrameResult& f) { out_pipelined.push_back(f.index); }, 2);
    CHECK(s.latency() == 5);  // half the default smoothing kernel
    CHECK(p.latency() == 6);
    VideoReader reader(slface_test::media("cap13_edit2.mp4"), true, 200);
    DecodedFrame frame;
    bool serial_on_time = true, pipelined_on_time = true;
    auto expected = [](std::int64_t pushed, int latency) { return std::size_t(std::max<std::int64_t>(0, pushed - latency)); };
    while (reader.read(frame)) {
        s.push(frame.bgr, frame.time_ms, frame.gray);
        p.push(frame.bgr, frame.time_ms, frame.gray);
        serial_on_time = serial_on_time && out_serial.size() == expected(s.frames(), s.latency());
        pipelined_on_time = pipelined_on_time && out_pipelined.size() == expected(p.frames(), p.latency());
    }
    CHECK(serial_on_time);
    CHECK(pipelined_on_time);
    s.finish();
    p.finish();
    REQUIRE(out_pipelined.size() == 200);
    for (std::size_t i = 0; i < out_pipelined.size(); ++i) REQUIRE(out_pipelined[i] == std::int64_t(i));
    CHECK(out_serial == out_pipelined);
    const StreamTimings t = p.timings();
    CHECK(t.workers == 1);
    CHECK(t.frames == 200);
    CHECK(t.observation > 0);
    CHECK(t.waiting <= t.total);
    CHECK(s.timings().workers == 0);
    CHECK(s.timings().waiting == 0);
    CHECK(s.timings().speculative_fits == 0);
}

TEST_CASE("one analyzer, several threads at once: the results of one after the other", "[pipeline]") {
    // The default threads (pipelined on this machine's two cores): each run has its own
    // tracker, visibility model and worker; the models are shared.
    VideoAnalyzer shared;
    const cv::Mat still = cv::imread(slface_test::astronaut());
    REQUIRE(!still.empty());
    const std::vector<FaceObservation> still_alone = shared.analyze_image(still);
    REQUIRE(still_alone.size() == 1);

    Track a, b;
    std::vector<std::vector<FaceObservation>> stills(6);
    std::thread first([&] { a = shared.analyze(slface_test::media("franck.mp4")); });
    std::thread second([&] { b = shared.analyze(slface_test::media("cap13_edit2.mp4")); });
    std::thread third([&] {  // stills meanwhile, each call with a face detector of its own
        for (auto& s : stills) s = shared.analyze_image(still);
    });
    first.join();
    second.join();
    third.join();
    require_same(serial_track("franck.mp4"), a);
    require_same(serial_track("cap13_edit2.mp4"), b);
    for (const auto& s : stills) {
        REQUIRE(s.size() == still_alone.size());
        CHECK(same(s[0].box, still_alone[0].box));
        CHECK(same(s[0].landmarks.shape, still_alone[0].landmarks.shape));
        CHECK(same(s[0].landmarks.extended, still_alone[0].landmarks.extended));
        CHECK(same(s[0].pose, still_alone[0].pose));
        CHECK(same(s[0].features, still_alone[0].features));
    }
}
