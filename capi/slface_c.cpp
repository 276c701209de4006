// The C ABI (capi/include/slface/slface.h) over the C++ API. Every entry point catches every
// exception and turns it into a status code plus this thread's last-error message; out-params
// are written only once nothing can fail any more.
#include "slface/slface.h"

#include <optional>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "slface/core/types.hpp"
#include "slface/ensemble/landmark_ensemble.hpp"
#include "slface/features/features.hpp"
#include "slface/headpose/head_pose.hpp"
#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "slface/states/state_classifier.hpp"

struct slface_analyzer {
    explicit slface_analyzer(const slface::AnalyzerOptions& options) : analyzer(options) {}
    slface::VideoAnalyzer analyzer;
    std::vector<slface_face> faces;  // the results of the last successful slface_analyze_image
};

struct slface_track {
    explicit slface_track(slface::Track t) : track(std::move(t)) {}
    slface::Track track;
};

struct slface_head_pose {
    std::unique_ptr<slface::HeadPoseEstimator> estimator;
    std::string method;
};

struct slface_landmark_ensemble {
    explicit slface_landmark_ensemble(slface::LandmarkMethod m) : ensemble(slface::LandmarkEnsembleOptions{m, slface::default_ensemble_table()}) {}
    slface::LandmarkEnsemble ensemble;
};

struct slface_state_classifier {
    explicit slface_state_classifier(slface::StateClassifier c) : classifier(std::move(c)) {}
    slface::StateClassifier classifier;
};

// The frames of a stream that are final so far live in `partial`, which slface_stream_track
// hands out; finish() completes it into the caller's track.
struct slface_stream {
    slface_stream(slface_analyzer& a, std::string media, double frames_per_second)
        : analyzer(a), fps(frames_per_second), partial(slface::Track{}) {
        partial.track.video.path = std::move(media);
        partial.track.video.fps = fps;
        // A long stream's frames go to a temporary file past the limit, as analyze()'s do.
        const slface::AnalyzerOptions& o = analyzer.analyzer.options();
        partial.track.frames.spill_after(o.spill_after_frames, o.spill_dir);
        stream = std::make_unique<slface::FrameStream>(
            analyzer.analyzer, [this](const slface::FrameResult& f) { partial.track.frames.push_back(slface::track_frame(f)); });
    }
    slface_analyzer& analyzer;
    double fps;
    slface_track partial;
    std::unique_ptr<slface::FrameStream> stream;
    double last_time_ms = -std::numeric_limits<double>::infinity();
    bool finished = false;
    // The frames a result waits for: the smoothing's half width, as FrameStream holds them back.
    int latency = int(slface::zero_phase_kernel(analyzer.analyzer.options().smoothing).size() / 2);
};

namespace {

static_assert(SLFACE_E_INVALID_ARGUMENT == static_cast<int>(slface::ErrorCode::invalid_argument), "");
static_assert(SLFACE_E_IO == static_cast<int>(slface::ErrorCode::io), "");
static_assert(SLFACE_E_DECODE == static_cast<int>(slface::ErrorCode::decode), "");
static_assert(SLFACE_E_MODEL == static_cast<int>(slface::ErrorCode::model), "");
static_assert(SLFACE_E_EXISTS == static_cast<int>(slface::ErrorCode::exists), "");
static_assert(SLFACE_E_CANCELLED == static_cast<int>(slface::ErrorCode::cancelled), "");
static_assert(SLFACE_E_INTERNAL == static_cast<int>(slface::ErrorCode::internal), "");
static_assert(SLFACE_SHAPE_POINT_COUNT == slface::shape_point_count, "");
static_assert(SLFACE_BASE_POINT_COUNT == slface::base_point_count, "");
static_assert(SLFACE_EXTENDED_POINT_COUNT == slface::ext_point_count, "");
constexpr bool same(int c_value, int cpp_value) { return c_value == cpp_value; }
static_assert(same(SLFACE_BASE_FACE_CENTRE, slface::base_face_centre) &&
                  same(SLFACE_BASE_LEFT_EYE_INNER, slface::base_left_eye_inner) &&
                  same(SLFACE_BASE_RIGHT_EYE_INNER, slface::base_right_eye_inner) &&
                  same(SLFACE_BASE_MOUTH_LEFT, slface::base_mouth_left) &&
                  same(SLFACE_BASE_MOUTH_RIGHT, slface::base_mouth_right) &&
                  same(SLFACE_BASE_LEFT_EYE_OUTER, slface::base_left_eye_outer) &&
                  same(SLFACE_BASE_RIGHT_EYE_OUTER, slface::base_right_eye_outer) &&
                  same(SLFACE_BASE_NOSE, slface::base_nose),
              "enum slface_base_point must follow slface::BasePoint");
static_assert(same(SLFACE_EXT_LEFT_BROW, slface::ext_left_brow) && same(SLFACE_EXT_RIGHT_BROW, slface::ext_right_brow) &&
                  same(SLFACE_EXT_LEFT_EYE, slface::ext_left_eye) && same(SLFACE_EXT_RIGHT_EYE, slface::ext_right_eye) &&
                  same(SLFACE_EXT_MOUTH, slface::ext_mouth),
              "enum slface_extended_point must follow slface::ExtendedPoint");
static_assert(SLFACE_MAX_IMAGE_PIXELS == slface::max_image_pixels, "");
// slface_analyze_image's format became an int; the old enum parameter must be passed the same.
static_assert(sizeof(slface_pixel_format) == sizeof(int), "slface_pixel_format must have the size of an int");
static_assert(sizeof(slface_point) == sizeof(slface::Point2) && sizeof(slface_box) == sizeof(slface::Box), "");

// This thread's last error. When even the message cannot be stored (out of memory), a static
// text takes its place.
thread_local std::string last_message;
thread_local const char* last_static_message = nullptr;

int fail(int status, const char* message) noexcept {
    try {
        last_message.assign(message);
        last_static_message = nullptr;
    } catch (...) {
        last_static_message = status == SLFACE_E_NOMEM ? "out of memory" : "error (the message could not be stored)";
    }
    return status;
}

int fail(int status, const std::string& message) noexcept { return fail(status, message.c_str()); }

int status_of(slface::ErrorCode code) noexcept {
    switch (code) {
    case slface::ErrorCode::invalid_argument: return SLFACE_E_INVALID_ARGUMENT;
    case slface::ErrorCode::io: return SLFACE_E_IO;
    case slface::ErrorCode::decode: return SLFACE_E_DECODE;
    case slface::ErrorCode::model: return SLFACE_E_MODEL;
    case slface::ErrorCode::exists: return SLFACE_E_EXISTS;
    case slface::ErrorCode::cancelled: return SLFACE_E_CANCELLED;
    case slface::ErrorCode::internal: return SLFACE_E_INTERNAL;
    }
    return SLFACE_E_INTERNAL;
}

// Runs `body` (which returns a status) and maps whatever it throws.
template <class Body>
int guarded(const char* function, Body&& body) noexcept {
    try {
        return body();
    } catch (const slface::Error& e) {
        return fail(status_of(e.code()), e.what());
    } catch (const std::bad_alloc&) {
        return fail(SLFACE_E_NOMEM, std::string(function) + ": out of memory");
    } catch (const std::exception& e) {
        return fail(SLFACE_E_INTERNAL, std::string(function) + ": internal error: " + e.what());
    } catch (...) {
        return fail(SLFACE_E_INTERNAL, std::string(function) + ": internal error (unknown exception)");
    }
}

int null_argument(const char* function, const char* argument) {
    return fail(SLFACE_E_INVALID_ARGUMENT, std::string(function) + ": " + argument + " is NULL");
}

int unknown_version(const char* fn, const char* what, unsigned int version, unsigned int known) {
    return fail(SLFACE_E_VERSION, std::string(fn) + ": unknown " + what + " " + std::to_string(version) +
                                      " (this library knows " + std::to_string(known) + ")");
}

// The options slface_analyzer_options and slface_analyzer_options2 share (the same fields);
// throws Error(invalid_argument) for a bad value.
template <class Options>
void apply_common_options(const char* fn, const Options& opts, slface::AnalyzerOptions& options) {
    const auto refuse = [fn](const std::string& what) {
        throw slface::Error(slface::ErrorCode::invalid_argument, std::string(fn) + ": " + what);
    };
    if (opts.shape_predictor_path && *opts.shape_predictor_path) options.shape_predictor_path = opts.shape_predictor_path;
    if (opts.models_dir && *opts.models_dir) options.models_dir = opts.models_dir;
    if (opts.pose_method && *opts.pose_method) options.pose_method = opts.pose_method;
    if (opts.smoothing != 0 && opts.smoothing != 1)
        refuse("opts->smoothing must be 0 or 1, not " + std::to_string(opts.smoothing));
    options.smoothing.enabled = opts.smoothing == 1;
    if (opts.verify_interval < -1)
        refuse("opts->verify_interval must be >= 0 or -1 (default), not " + std::to_string(opts.verify_interval));
    if (opts.redetect_interval < -1)
        refuse("opts->redetect_interval must be >= 0 or -1 (default), not " + std::to_string(opts.redetect_interval));
    if (opts.verify_interval >= 0) options.tracker.verify_interval = opts.verify_interval;
    if (opts.redetect_interval >= 0) options.tracker.redetect_interval = opts.redetect_interval;
}

// The whole-video analysis of slface_analyzer_options2 (as `slface annotate` maps its options:
// the hysteresis is that of the direction tiers). Throws Error(invalid_argument) naming a bad value.
template <class Options>
slface::TrackAnalysisOptions analysis_options(const char* fn, const Options& o) {
    const struct {
        const char* name;
        double value;
    } checks[] = {{"yaw_threshold_deg", o.yaw_threshold_deg},   {"pitch_threshold_deg", o.pitch_threshold_deg},
                  {"roll_threshold_deg", o.roll_threshold_deg}, {"hysteresis_deg", o.hysteresis_deg},
                  {"min_duration_ms", o.min_duration_ms},       {"nod_swing_deg", o.nod_swing_deg},
                  {"shake_swing_deg", o.shake_swing_deg},       {"tilt_threshold_deg", o.tilt_threshold_deg},
                  {"turn_threshold_deg", o.turn_threshold_deg}, {"min_hold_ms", o.min_hold_ms},
                  {"min_blink_ms", o.min_blink_ms},             {"max_blink_ms", o.max_blink_ms}};
    for (const auto& c : checks)
        if (!(c.value >= 0.0) || !std::isfinite(c.value))
            throw slface::Error(slface::ErrorCode::invalid_argument, std::string(fn) + ": opts->" + c.name +
                                                                         " must be a finite number >= 0, not " +
                                                                         std::to_string(c.value));
    if (o.min_swings < 1)
        throw slface::Error(slface::ErrorCode::invalid_argument,
                            std::string(fn) + ": opts->min_swings must be >= 1, not " + std::to_string(o.min_swings));
    if (o.min_blink_ms > o.max_blink_ms)
        throw slface::Error(slface::ErrorCode::invalid_argument,
                            std::string(fn) + ": opts->min_blink_ms must not exceed opts->max_blink_ms");
    slface::TrackAnalysisOptions a;
    a.directions[std::size_t(slface::Angle::yaw)] = {o.yaw_threshold_deg, o.hysteresis_deg, o.min_duration_ms};
    a.directions[std::size_t(slface::Angle::pitch)] = {o.pitch_threshold_deg, o.hysteresis_deg, o.min_duration_ms};
    a.directions[std::size_t(slface::Angle::roll)] = {o.roll_threshold_deg, o.hysteresis_deg, o.min_duration_ms};
    a.head_events.nod_swing_deg = o.nod_swing_deg;
    a.head_events.shake_swing_deg = o.shake_swing_deg;
    a.head_events.min_swings = o.min_swings;
    a.head_events.tilt_deg = o.tilt_threshold_deg;
    a.head_events.turn_deg = o.turn_threshold_deg;
    a.head_events.min_hold_ms = o.min_hold_ms;
    a.blinks.min_blink_ms = o.min_blink_ms;
    a.blinks.max_blink_ms = o.max_blink_ms;
    return a;
}

slface_point to_c(const slface::Point2& p) { return {p.x, p.y}; }
slface_box to_c(const slface::Box& b) { return {b.x, b.y, b.width, b.height}; }

slface_face to_c(const slface::FaceObservation& face) {
    slface_face out;
    std::memset(&out, 0, sizeof out);
    out.box = to_c(face.box);
    out.score = face.score;
    out.yaw = face.pose.yaw;
    out.pitch = face.pose.pitch;
    out.roll = face.pose.roll;
    for (int i = 0; i < SLFACE_SHAPE_POINT_COUNT; ++i) out.shape[i] = to_c(face.landmarks.shape[i]);
    for (int i = 0; i < SLFACE_BASE_POINT_COUNT; ++i) out.base[i] = to_c(face.landmarks.base[i]);
    for (int i = 0; i < SLFACE_EXTENDED_POINT_COUNT; ++i) out.extended[i] = to_c(face.landmarks.extended[i]);
    return out;
}

// Bytes per pixel of a pixel format given as an int (any value may arrive: loading an
// out-of-range value as the enum type would be undefined behaviour); 0 for an unknown one.
int channels_of(int format) {
    switch (format) {
    case SLFACE_PIXEL_GRAY8: return 1;
    case SLFACE_PIXEL_RGB24:
    case SLFACE_PIXEL_BGR24: return 3;
    case SLFACE_PIXEL_RGBA32:
    case SLFACE_PIXEL_BGRA32: return 4;
    default: return 0;
    }
}

// The caller's pixels as the C++ API takes them: BGR (RGB, RGBA and BGRA converted; BGR24 wrapped
// without a copy) or grey (wrapped). Throws Error(invalid_argument) naming what is wrong; the
// messages are those slface_analyze_image has always given.
cv::Mat image_of(const char* fn, const uint8_t* data, int width, int height, size_t stride, int format) {
    const auto refuse = [fn](const std::string& what) { throw slface::Error(slface::ErrorCode::invalid_argument, std::string(fn) + ": " + what); };
    if (width <= 0 || height <= 0)
        refuse("width and height must be > 0, not " + std::to_string(width) + " x " + std::to_string(height));
    const int channels = channels_of(format);
    if (channels == 0)
        refuse("unknown pixel format " + std::to_string(format) + " (an slface_pixel_format is 0.." +
               std::to_string(int(SLFACE_PIXEL_BGRA32)) + ")");
    // The library's pixel limit; below it width * height * channels fits easily in size_t.
    slface::check_pixel_limit(fn, width, height, slface::ErrorCode::invalid_argument);
    const size_t row_bytes = static_cast<size_t>(width) * static_cast<size_t>(channels);
    if (stride < row_bytes)
        refuse("stride " + std::to_string(stride) + " is smaller than width * " + std::to_string(channels) + " = " +
               std::to_string(row_bytes) + " bytes");
    // The rows span (height - 1) * stride + row_bytes bytes; that must be addressable.
    const size_t rows_after_first = static_cast<size_t>(height) - 1;
    if (rows_after_first > 0 && stride > (std::numeric_limits<size_t>::max() - row_bytes) / rows_after_first)
        refuse("stride " + std::to_string(stride) + " x height " + std::to_string(height) +
               " overflows the address space");

    // A header over the caller's pixels (no copy); the library only reads it.
    const cv::Mat wrapped(height, width, CV_8UC(channels), const_cast<uint8_t*>(data), stride);
    cv::Mat image;
    switch (format) {
    case SLFACE_PIXEL_RGB24: cv::cvtColor(wrapped, image, cv::COLOR_RGB2BGR); break;
    case SLFACE_PIXEL_RGBA32: cv::cvtColor(wrapped, image, cv::COLOR_RGBA2BGR); break;
    case SLFACE_PIXEL_BGRA32: cv::cvtColor(wrapped, image, cv::COLOR_BGRA2BGR); break;
    default: image = wrapped; break;  // GRAY8, BGR24 (checked above)
    }
    return image;
}

// The whole-video analysis fields of slface_analyzer_options2 and slface_analyzer_options3 (the
// same names), from the C++ defaults.
template <class Options>
void set_analysis_defaults(Options& r) {
    const slface::TrackAnalysisOptions a;
    const auto& yaw = a.directions[std::size_t(slface::Angle::yaw)];
    r.yaw_threshold_deg = yaw.threshold_deg;
    r.pitch_threshold_deg = a.directions[std::size_t(slface::Angle::pitch)].threshold_deg;
    r.roll_threshold_deg = a.directions[std::size_t(slface::Angle::roll)].threshold_deg;
    r.hysteresis_deg = yaw.hysteresis_deg;
    r.min_duration_ms = yaw.min_duration_ms;
    r.nod_swing_deg = a.head_events.nod_swing_deg;
    r.shake_swing_deg = a.head_events.shake_swing_deg;
    r.min_swings = a.head_events.min_swings;
    r.tilt_threshold_deg = a.head_events.tilt_deg;
    r.turn_threshold_deg = a.head_events.turn_deg;
    r.min_hold_ms = a.head_events.min_hold_ms;
    r.min_blink_ms = a.blinks.min_blink_ms;
    r.max_blink_ms = a.blinks.max_blink_ms;
}

// The fields slface_analyzer_options2 and slface_analyzer_options3 share (the same names);
// throws Error(invalid_argument) naming a bad value.
template <class Options>
void apply_options2(const char* fn, const Options& opts, slface::AnalyzerOptions& options) {
    const auto refuse = [fn](const std::string& what) {
        throw slface::Error(slface::ErrorCode::invalid_argument, std::string(fn) + ": " + what);
    };
    apply_common_options(fn, opts, options);
    if (opts.landmark_method && *opts.landmark_method) {
        options.landmark_method = opts.landmark_method;
        slface::parse_landmark_method(options.landmark_method);  // names the three choices
    }
    if (opts.state_models && *opts.state_models) options.state_models = opts.state_models;
    if (opts.median_window != -1) {
        if (opts.median_window < 0 || (opts.median_window > 1 && opts.median_window % 2 == 0))
            refuse("opts->median_window must be odd, 0 (none) or -1 (default), not " + std::to_string(opts.median_window));
        options.median_window = opts.median_window;
    }
    if (opts.smoothing_cutoff != 0.0) {
        if (!(opts.smoothing_cutoff > 0.0 && opts.smoothing_cutoff < 0.5))
            refuse("opts->smoothing_cutoff must be in (0, 0.5) or 0 (default), not " + std::to_string(opts.smoothing_cutoff));
        options.smoothing.cutoff = opts.smoothing_cutoff;
    }
    options.analysis = analysis_options(fn, opts);
}

}  // namespace

extern "C" {

// ------------------------------------------------------------------------------------ version

const char* slface_version(void) { return SLFACE_VERSION_STRING; }

unsigned int slface_version_number(void) { return SLFACE_VERSION_NUMBER; }

// ------------------------------------------------------------------------------------- errors

const char* slface_last_error(void) {
    return last_static_message ? last_static_message : last_message.c_str();
}

void slface_clear_error(void) {
    last_message.clear();
    last_static_message = nullptr;
}

const char* slface_status_name(int status) {
    switch (status) {
    case SLFACE_OK: return "SLFACE_OK";
    case SLFACE_E_INVALID_ARGUMENT: return "SLFACE_E_INVALID_ARGUMENT";
    case SLFACE_E_IO: return "SLFACE_E_IO";
    case SLFACE_E_DECODE: return "SLFACE_E_DECODE";
    case SLFACE_E_MODEL: return "SLFACE_E_MODEL";
    case SLFACE_E_EXISTS: return "SLFACE_E_EXISTS";
    case SLFACE_E_CANCELLED: return "SLFACE_E_CANCELLED";
    case SLFACE_E_VERSION: return "SLFACE_E_VERSION";
    case SLFACE_E_NOMEM: return "SLFACE_E_NOMEM";
    case SLFACE_E_INTERNAL: return "SLFACE_E_INTERNAL";
    default: return "SLFACE_E_UNKNOWN";
    }
}

// ----------------------------------------------------------------------------------- analyzer

int slface_analyzer_options_init(slface_analyzer_options* opts, unsigned int version) {
    static const char* const fn = "slface_analyzer_options_init";
    return guarded(fn, [&]() -> int {
        if (!opts) return null_argument(fn, "opts");
        if (version < 1 || version > SLFACE_ANALYZER_OPTIONS_VERSION)
            return fail(SLFACE_E_VERSION, std::string(fn) + ": unknown options version " + std::to_string(version) +
                                              " (this library knows 1.." +
                                              std::to_string(SLFACE_ANALYZER_OPTIONS_VERSION) + ")");
        // Version 1 is the whole struct; later versions will fill only their own prefix.
        const slface_analyzer_options defaults = SLFACE_ANALYZER_OPTIONS_INIT;
        *opts = defaults;
        opts->version = version;
        return SLFACE_OK;
    });
}

int slface_analyzer_create(slface_analyzer** out, const slface_analyzer_options* opts) {
    static const char* const fn = "slface_analyzer_create";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        slface::AnalyzerOptions options;
        if (opts) {
            if (opts->version < 1 || opts->version > SLFACE_ANALYZER_OPTIONS_VERSION)
                return fail(SLFACE_E_VERSION, std::string(fn) + ": unknown opts->version " +
                                                  std::to_string(opts->version) + " (this library knows 1.." +
                                                  std::to_string(SLFACE_ANALYZER_OPTIONS_VERSION) + ")");
            apply_common_options(fn, *opts, options);
        }
        auto analyzer = std::make_unique<slface_analyzer>(options);
        *out = analyzer.release();
        return SLFACE_OK;
    });
}

int slface_analyzer_options2_init(slface_analyzer_options2* opts, unsigned int version) {
    static const char* const fn = "slface_analyzer_options2_init";
    return guarded(fn, [&]() -> int {
        if (!opts) return null_argument(fn, "opts");
        if (version != SLFACE_ANALYZER_OPTIONS2_VERSION) return unknown_version(fn, "options version", version, 1);
        // The C++ defaults are the reference; SLFACE_ANALYZER_OPTIONS2_INIT repeats them (tests compare).
        slface_analyzer_options2 r = SLFACE_ANALYZER_OPTIONS2_INIT;
        set_analysis_defaults(r);
        *opts = r;
        return SLFACE_OK;
    });
}

int slface_analyzer_create2(slface_analyzer** out, const slface_analyzer_options2* opts) {
    static const char* const fn = "slface_analyzer_create2";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        slface::AnalyzerOptions options;
        if (opts) {
            if (opts->version != SLFACE_ANALYZER_OPTIONS2_VERSION)
                return unknown_version(fn, "opts->version", opts->version, SLFACE_ANALYZER_OPTIONS2_VERSION);
            apply_options2(fn, *opts, options);
        }
        auto analyzer = std::make_unique<slface_analyzer>(options);
        *out = analyzer.release();
        return SLFACE_OK;
    });
}

int slface_analyzer_options3_init(slface_analyzer_options3* opts, unsigned int version) {
    static const char* const fn = "slface_analyzer_options3_init";
    return guarded(fn, [&]() -> int {
        if (!opts) return null_argument(fn, "opts");
        if (version != SLFACE_ANALYZER_OPTIONS3_VERSION)
            return unknown_version(fn, "options version", version, SLFACE_ANALYZER_OPTIONS3_VERSION);
        // SLFACE_ANALYZER_OPTIONS3_INIT, then the whole-video analysis's fields from the C++
        // defaults as slface_analyzer_options2_init sets them, then the C++ defaults of the new
        // ones (the macro repeats them all; tests compare with options2_init and the macro).
        slface_analyzer_options3 r = SLFACE_ANALYZER_OPTIONS3_INIT;
        set_analysis_defaults(r);
        const slface::AnalyzerOptions a;
        r.detect_occlusion = a.detect_occlusion ? 1 : 0;
        r.threads = a.threads;
        r.max_frames = a.max_frames;
        r.spill_after_frames = -1;
        r.spill_dir = nullptr;
        *opts = r;
        return SLFACE_OK;
    });
}

int slface_analyzer_create3(slface_analyzer** out, const slface_analyzer_options3* opts) {
    static const char* const fn = "slface_analyzer_create3";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        slface::AnalyzerOptions options;
        if (opts) {
            if (opts->version != SLFACE_ANALYZER_OPTIONS3_VERSION)
                return unknown_version(fn, "opts->version", opts->version, SLFACE_ANALYZER_OPTIONS3_VERSION);
            apply_options2(fn, *opts, options);
            const auto refuse = [](const std::string& what) {
                return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": " + what);
            };
            if (opts->detect_occlusion != 0 && opts->detect_occlusion != 1)
                return refuse("opts->detect_occlusion must be 0 or 1, not " + std::to_string(opts->detect_occlusion));
            if (opts->threads < 0) return refuse("opts->threads must be >= 0 (0 = automatic), not " + std::to_string(opts->threads));
            if (opts->max_frames < 0)
                return refuse("opts->max_frames must be >= 0 (0 = all), not " + std::to_string(opts->max_frames));
            if (opts->spill_after_frames < -1)
                return refuse("opts->spill_after_frames must be >= 0 or -1 (default), not " +
                              std::to_string(opts->spill_after_frames));
            options.detect_occlusion = opts->detect_occlusion == 1;
            options.threads = opts->threads;
            options.max_frames = opts->max_frames;
            if (opts->spill_after_frames >= 0) options.spill_after_frames = std::size_t(opts->spill_after_frames);
            if (opts->spill_dir && *opts->spill_dir) options.spill_dir = opts->spill_dir;
        }
        auto analyzer = std::make_unique<slface_analyzer>(options);
        *out = analyzer.release();
        return SLFACE_OK;
    });
}

void slface_analyzer_destroy(slface_analyzer* analyzer) {
    // Destructors of the C++ components do not throw; delete is noexcept.
    delete analyzer;
}

int slface_analyze_image(slface_analyzer* analyzer, const uint8_t* data, int width, int height, size_t stride,
                         int format, const slface_face** faces, size_t* count) {
    static const char* const fn = "slface_analyze_image";
    return guarded(fn, [&]() -> int {
        if (!analyzer) return null_argument(fn, "analyzer");
        if (!data) return null_argument(fn, "data");
        if (!faces) return null_argument(fn, "faces");
        if (!count) return null_argument(fn, "count");
        const cv::Mat image = image_of(fn, data, width, height, stride, format);
        const std::vector<slface::FaceObservation> found = analyzer->analyzer.analyze_image(image);
        std::vector<slface_face> converted;
        converted.reserve(found.size());
        for (const auto& face : found) converted.push_back(to_c(face));

        analyzer->faces.swap(converted);  // no throw from here on
        *faces = analyzer->faces.empty() ? nullptr : analyzer->faces.data();
        *count = analyzer->faces.size();
        return SLFACE_OK;
    });
}

// ------------------------------------------------------------------------------------- tracks

int slface_analyze_video(slface_analyzer* analyzer, const char* path, slface_progress_fn progress, void* user,
                         slface_track** out) {
    static const char* const fn = "slface_analyze_video";
    return guarded(fn, [&]() -> int {
        if (!analyzer) return null_argument(fn, "analyzer");
        if (!path) return null_argument(fn, "path");
        if (!out) return null_argument(fn, "out");
        slface::ProgressCallback on_progress;
        if (progress)
            on_progress = [progress, user](const slface::Progress& p) {
                return progress(p.frames_done, p.frames_total, user) == 0;
            };
        auto track = std::make_unique<slface_track>(analyzer->analyzer.analyze(path, on_progress));
        *out = track.release();
        return SLFACE_OK;
    });
}

void slface_track_destroy(slface_track* track) { delete track; }

size_t slface_track_frame_count(const slface_track* track) { return track ? track->track.frames.size() : 0; }

size_t slface_track_faces_found(const slface_track* track) {
    if (!track) return 0;
    size_t n = 0;
    for (const auto& frame : track->track.frames)
        if (frame.box) ++n;
    return n;
}

int slface_track_frame(const slface_track* track, size_t i, slface_frame* out) {
    static const char* const fn = "slface_track_frame";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!out) return null_argument(fn, "out");
        const auto& frames = track->track.frames;
        if (i >= frames.size())
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": frame " + std::to_string(i) +
                                                       " is past the track's " + std::to_string(frames.size()) +
                                                       " frames");
        const slface::TrackFrame& f = frames[i];
        const double nan = std::numeric_limits<double>::quiet_NaN();
        slface_frame r;
        std::memset(&r, 0, sizeof r);
        r.index = f.index;
        r.time_ms = f.time_ms;
        r.has_face = f.box ? 1 : 0;
        if (f.box) r.box = to_c(*f.box);
        r.yaw = f.pose ? f.pose->yaw : nan;
        r.pitch = f.pose ? f.pose->pitch : nan;
        r.roll = f.pose ? f.pose->roll : nan;
        r.smoothed_yaw = f.smoothed ? f.smoothed->yaw : nan;
        r.smoothed_pitch = f.smoothed ? f.smoothed->pitch : nan;
        r.smoothed_roll = f.smoothed ? f.smoothed->roll : nan;
        *out = r;
        return SLFACE_OK;
    });
}

int slface_track_video_info(const slface_track* track, int* width, int* height, double* fps, double* duration_ms) {
    static const char* const fn = "slface_track_video_info";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (width) *width = track->track.video.width;
        if (height) *height = track->track.video.height;
        if (fps) *fps = track->track.video.fps;
        if (duration_ms) *duration_ms = track->track.duration_ms;
        return SLFACE_OK;
    });
}

int slface_track_decode_info(const slface_track* track, int64_t* frames_decoded, int64_t* container_frames,
                             int* ended_early) {
    static const char* const fn = "slface_track_decode_info";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (frames_decoded) *frames_decoded = static_cast<int64_t>(track->track.frames.size());
        if (container_frames) *container_frames = track->track.video.container_frames;
        if (ended_early) *ended_early = track->track.video.ended_early ? 1 : 0;
        return SLFACE_OK;
    });
}

// ---------------------------------------------------------------------------------------- EAF

int slface_eaf_options_init(slface_eaf_options* opts, unsigned int version) {
    static const char* const fn = "slface_eaf_options_init";
    return guarded(fn, [&]() -> int {
        if (!opts) return null_argument(fn, "opts");
        if (version < 1 || version > SLFACE_EAF_OPTIONS_VERSION)
            return fail(SLFACE_E_VERSION, std::string(fn) + ": unknown options version " + std::to_string(version) +
                                              " (this library knows 1.." +
                                              std::to_string(SLFACE_EAF_OPTIONS_VERSION) + ")");
        // The C++ defaults are the reference; SLFACE_EAF_OPTIONS_INIT repeats them (tests compare).
        const slface::TrackAnalysisOptions defaults;
        slface_eaf_options r;
        std::memset(&r, 0, sizeof r);
        r.version = version;
        r.overwrite = 0;
        r.yaw_threshold_deg = defaults.directions[std::size_t(slface::Angle::yaw)].threshold_deg;
        r.pitch_threshold_deg = defaults.directions[std::size_t(slface::Angle::pitch)].threshold_deg;
        r.roll_threshold_deg = defaults.directions[std::size_t(slface::Angle::roll)].threshold_deg;
        r.min_duration_ms = defaults.directions[std::size_t(slface::Angle::yaw)].min_duration_ms;
        *opts = r;
        return SLFACE_OK;
    });
}

int slface_track_write_eaf(const slface_track* track, const char* eaf_path, const slface_eaf_options* opts) {
    static const char* const fn = "slface_track_write_eaf";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!eaf_path) return null_argument(fn, "eaf_path");
        if (!*eaf_path) return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": eaf_path is empty");
        slface::TrackAnalysisOptions analysis = track->track.analysis;
        auto& tiers = analysis.directions;
        bool overwrite = false;
        if (opts) {
            if (opts->version < 1 || opts->version > SLFACE_EAF_OPTIONS_VERSION)
                return fail(SLFACE_E_VERSION, std::string(fn) + ": unknown opts->version " +
                                                  std::to_string(opts->version) + " (this library knows 1.." +
                                                  std::to_string(SLFACE_EAF_OPTIONS_VERSION) + ")");
            const struct {
                const char* name;
                double value;
            } checks[] = {{"opts->yaw_threshold_deg", opts->yaw_threshold_deg},
                          {"opts->pitch_threshold_deg", opts->pitch_threshold_deg},
                          {"opts->roll_threshold_deg", opts->roll_threshold_deg},
                          {"opts->min_duration_ms", opts->min_duration_ms}};
            for (const auto& c : checks)
                if (!(c.value >= 0.0) || !std::isfinite(c.value))
                    return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": " + c.name +
                                                               " must be a finite number >= 0, not " +
                                                               std::to_string(c.value));
            overwrite = opts->overwrite != 0;
            tiers[std::size_t(slface::Angle::yaw)].threshold_deg = opts->yaw_threshold_deg;
            tiers[std::size_t(slface::Angle::pitch)].threshold_deg = opts->pitch_threshold_deg;
            tiers[std::size_t(slface::Angle::roll)].threshold_deg = opts->roll_threshold_deg;
            tiers[std::size_t(slface::Angle::yaw)].min_duration_ms = opts->min_duration_ms;
            tiers[std::size_t(slface::Angle::pitch)].min_duration_ms = opts->min_duration_ms;
            tiers[std::size_t(slface::Angle::roll)].min_duration_ms = opts->min_duration_ms;
        }
        // The head-pose thresholds are analysis options: other values than the track's mean
        // the direction segments of a copy analysed with them (the pipeline's analyze_track).
        const slface::Track* source = &track->track;
        std::optional<slface::Track> reanalysed;
        if (analysis.directions != track->track.analysis.directions) {
            reanalysed = track->track;
            slface::analyze_track(*reanalysed, analysis);
            source = &*reanalysed;
        }
        // The tiers this function has written since 0.1 (the Occlusion tier came in 0.3, with
        // slface_track_write_eaf2).
        slface::TrackDocumentOptions document;
        document.occlusion = false;
        const slface::EafDocument doc = slface::track_document(*source, document);
        slface::write_eaf(doc, eaf_path, overwrite);
        return SLFACE_OK;
    });
}

int slface_track_state(const slface_track* track, size_t i, int element, int* state, double* confidence) {
    static const char* const fn = "slface_track_state";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!state) return null_argument(fn, "state");
        if (i >= track->track.frames.size())
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": frame " + std::to_string(i) + " is beyond the " +
                                                       std::to_string(track->track.frames.size()) + " frames");
        if (element < 0 || element >= SLFACE_ELEMENT_COUNT)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": element " + std::to_string(element) + " is not 0..3");
        const slface::StatePrediction& p = track->track.frames[i].states[std::size_t(element)];
        *state = p.known() ? p.state : -1;
        if (confidence) *confidence = p.known() ? p.confidence : 0.0;
        return SLFACE_OK;
    });
}

const char* slface_track_state_name(const slface_track* track, int element, int state) {
    if (!track || element < 0 || element >= SLFACE_ELEMENT_COUNT) return nullptr;
    const auto& labels = track->track.state_labels[std::size_t(element)];
    if (!labels) return nullptr;
    const auto e = slface::FacialElement(element);
    if (state == -1) return "unknown";
    if (state < 0 || state >= slface::state_count(e, *labels)) return nullptr;
    return slface::state_name(e, *labels, state);
}

}  // extern "C"

// ================================================================= added in 0.2 (see the header)

namespace {

void refuse(const char* fn, const std::string& what) {
    throw slface::Error(slface::ErrorCode::invalid_argument, std::string(fn) + ": " + what);
}

// `count` points, each finite (a NaN would reach OpenCV's solvers as garbage).
void check_points(const char* fn, const char* name, const slface_point* points, int count) {
    for (int i = 0; i < count; ++i)
        if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y))
            refuse(fn, std::string(name) + "[" + std::to_string(i) + "] is not a finite point");
}

// The FaceLandmarks of 68 points, with the base and extended points derived from them (as the
// landmark detector hands them to the pipeline).
slface::FaceLandmarks landmarks_of(const char* fn, const slface_point* shape) {
    check_points(fn, "shape", shape, SLFACE_SHAPE_POINT_COUNT);
    slface::FaceLandmarks lm;
    for (int i = 0; i < SLFACE_SHAPE_POINT_COUNT; ++i) lm.shape[std::size_t(i)] = {shape[i].x, shape[i].y};
    lm.derive_from_shape();
    return lm;
}

std::string text_or(const char* text, const char* fallback) { return text && *text ? text : fallback; }

// min(capacity, facial_feature_count) values of `f`, NaN where unmeasured.
void write_features(const slface::FacialFeatures* f, double* values, size_t capacity, size_t* count) {
    const size_t n = std::min(capacity, size_t(slface::facial_feature_count));
    for (size_t i = 0; i < n; ++i)
        values[i] = f && f->measured[i] ? f->value[i] : std::numeric_limits<double>::quiet_NaN();
    if (count) *count = n;
}

const slface::TrackFrame& frame_at(const char* fn, const slface_track& track, size_t i) {
    const auto& frames = track.track.frames;
    if (i >= frames.size())
        refuse(fn, "frame " + std::to_string(i) + " is past the track's " + std::to_string(frames.size()) + " frames");
    return frames[i];
}

void check_median_window(const char* fn, int window) {
    if (window < -1 || (window > 1 && window % 2 == 0))
        refuse(fn, "median_window must be odd, 0 (none) or -1 (default), not " + std::to_string(window));
}

}  // namespace

extern "C" {

// ---------------------------------------------------------------------------------- head pose

int slface_head_pose_create(slface_head_pose** out, const char* method, const char* model_path,
                            const char* models_dir) {
    static const char* const fn = "slface_head_pose_create";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        auto pose = std::make_unique<slface_head_pose>();
        pose->method = text_or(method, "pnp");
        if (pose->method != "pnp" && pose->method != "svr")
            return fail(SLFACE_E_INVALID_ARGUMENT,
                        std::string(fn) + ": unknown head-pose method '" + pose->method + "' (expected: pnp, svr)");
        if (model_path && *model_path) {
            if (pose->method == "pnp")
                pose->estimator = std::make_unique<slface::PnpHeadPose>(model_path);
            else
                pose->estimator = std::make_unique<slface::SvrHeadPose>(model_path);
        } else {
            pose->estimator = slface::make_head_pose_estimator(pose->method, text_or(models_dir, ""));
        }
        *out = pose.release();
        return SLFACE_OK;
    });
}

void slface_head_pose_destroy(slface_head_pose* pose) { delete pose; }

const char* slface_head_pose_method(const slface_head_pose* pose) { return pose ? pose->method.c_str() : nullptr; }

int slface_head_pose_estimate(const slface_head_pose* pose, const uint8_t* data, int width, int height, size_t stride,
                              int format, const slface_point* shape, const slface_box* box, double* yaw, double* pitch,
                              double* roll) {
    static const char* const fn = "slface_head_pose_estimate";
    return guarded(fn, [&]() -> int {
        if (!pose) return null_argument(fn, "pose");
        if (!data) return null_argument(fn, "data");
        if (!shape) return null_argument(fn, "shape");
        if (!yaw) return null_argument(fn, "yaw");
        if (!pitch) return null_argument(fn, "pitch");
        if (!roll) return null_argument(fn, "roll");
        const cv::Mat image = image_of(fn, data, width, height, stride, format);
        const slface::FaceLandmarks lm = landmarks_of(fn, shape);
        slface::Box b = lm.shape_bounds();
        if (box) {
            if (!std::isfinite(box->x) || !std::isfinite(box->y) || !(box->width > 0) || !(box->height > 0) ||
                !std::isfinite(box->width) || !std::isfinite(box->height))
                return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": box must be finite with width and height > 0");
            b = {box->x, box->y, box->width, box->height};
        }
        const slface::HeadPose p = pose->estimator->estimate(image, lm, b);
        *yaw = p.yaw;
        *pitch = p.pitch;
        *roll = p.roll;
        return SLFACE_OK;
    });
}

// --------------------------------------------------------------------------- landmark ensemble

int slface_landmark_ensemble_create(slface_landmark_ensemble** out, const char* method) {
    static const char* const fn = "slface_landmark_ensemble_create";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        const slface::LandmarkMethod m = slface::parse_landmark_method(text_or(method, "ensemble"));
        *out = std::make_unique<slface_landmark_ensemble>(m).release();
        return SLFACE_OK;
    });
}

void slface_landmark_ensemble_destroy(slface_landmark_ensemble* ensemble) { delete ensemble; }

const char* slface_landmark_ensemble_method(const slface_landmark_ensemble* ensemble) {
    return ensemble ? slface::landmark_method_name(ensemble->ensemble.options().method) : nullptr;
}

int slface_landmark_ensemble_locate(const slface_landmark_ensemble* ensemble, const uint8_t* data, int width,
                                    int height, size_t stride, int format, const slface_point* shape,
                                    slface_point* extended, int* source) {
    static const char* const fn = "slface_landmark_ensemble_locate";
    return guarded(fn, [&]() -> int {
        if (!ensemble) return null_argument(fn, "ensemble");
        if (!data) return null_argument(fn, "data");
        if (!shape) return null_argument(fn, "shape");
        if (!extended) return null_argument(fn, "extended");
        const cv::Mat image = image_of(fn, data, width, height, stride, format);
        const slface::EnsembleLandmarks r = ensemble->ensemble.locate(image, landmarks_of(fn, shape));
        for (int i = 0; i < SLFACE_EXTENDED_POINT_COUNT; ++i) {
            extended[i] = to_c(r.points[std::size_t(i)]);
            if (source) source[i] = static_cast<int>(r.source[std::size_t(i)]);
        }
        return SLFACE_OK;
    });
}

// ----------------------------------------------------------------------------------- features

size_t slface_feature_count(void) { return size_t(slface::facial_feature_count); }

const char* slface_feature_name(size_t i) {
    return i < size_t(slface::facial_feature_count) ? slface::feature_name(int(i)) : nullptr;
}

int slface_facial_features(const slface_point* extended, const slface_point* shape, double* values, size_t capacity,
                           size_t* count) {
    static const char* const fn = "slface_facial_features";
    return guarded(fn, [&]() -> int {
        if (!extended) return null_argument(fn, "extended");
        if (!values && capacity > 0) return null_argument(fn, "values");
        slface::FaceLandmarks lm;  // extended as given; shape only when given (not derived)
        for (int i = 0; i < SLFACE_EXTENDED_POINT_COUNT; ++i) lm.extended[std::size_t(i)] = {extended[i].x, extended[i].y};
        slface::FacialFeatures f;
        if (shape) {
            for (int i = 0; i < SLFACE_SHAPE_POINT_COUNT; ++i) lm.shape[std::size_t(i)] = {shape[i].x, shape[i].y};
            f = slface::compute_facial_features(lm);
        } else {
            f = slface::compute_facial_features(lm.extended);
        }
        write_features(&f, values, capacity, count);
        return SLFACE_OK;
    });
}

// ----------------------------------------------------------------------------- state classifier

int slface_state_classifier_load(slface_state_classifier** out, const char* path) {
    static const char* const fn = "slface_state_classifier_load";
    return guarded(fn, [&]() -> int {
        if (!out) return null_argument(fn, "out");
        const std::string file = path && *path ? std::string(path) : slface::default_models_dir() + "/states.txt";
        *out = std::make_unique<slface_state_classifier>(slface::StateClassifier::load(file)).release();
        return SLFACE_OK;
    });
}

void slface_state_classifier_destroy(slface_state_classifier* classifier) { delete classifier; }

int slface_state_classifier_has_element(const slface_state_classifier* classifier, int element) {
    if (!classifier || element < 0 || element >= SLFACE_ELEMENT_COUNT) return 0;
    return classifier->classifier.labels()[std::size_t(element)] ? 1 : 0;
}

const char* slface_state_classifier_state_name(const slface_state_classifier* classifier, int element, int state) {
    if (!slface_state_classifier_has_element(classifier, element)) return nullptr;
    const auto e = slface::FacialElement(element);
    const slface::LabelSet labels = *classifier->classifier.labels()[std::size_t(element)];
    if (state == -1) return "unknown";
    if (state < 0 || state >= slface::state_count(e, labels)) return nullptr;
    return slface::state_name(e, labels, state);
}

int slface_state_classifier_classify(const slface_state_classifier* classifier, const double* features, size_t frames,
                                     size_t columns, size_t row_stride, const uint8_t* has_face, int median_window,
                                     slface_state_prediction* out) {
    static const char* const fn = "slface_state_classifier_classify";
    return guarded(fn, [&]() -> int {
        if (!classifier) return null_argument(fn, "classifier");
        if (frames > 0 && !features) return null_argument(fn, "features");
        if (frames > 0 && !out) return null_argument(fn, "out");
        if (columns < 1 || columns > size_t(slface::facial_feature_count))
            refuse(fn, "columns must be 1.." + std::to_string(slface::facial_feature_count) + ", not " +
                           std::to_string(columns));
        if (row_stride < columns)
            refuse(fn, "row_stride " + std::to_string(row_stride) + " is smaller than columns " + std::to_string(columns));
        check_median_window(fn, median_window);
        // One video's frames: features where a face is (NaN as unmeasured), nullopt elsewhere.
        std::vector<std::optional<slface::FacialFeatures>> video(frames);
        for (size_t r = 0; r < frames; ++r) {
            if (has_face && !has_face[r]) continue;
            slface::FacialFeatures f;
            const double* row = features + r * row_stride;
            for (size_t c = 0; c < columns; ++c) {
                f.measured[c] = std::isfinite(row[c]);
                f.value[c] = f.measured[c] ? row[c] : 0.0;
            }
            video[r] = f;
        }
        const std::vector<slface::FrameStates> states = classifier->classifier.classify(
            video, median_window == -1 ? std::nullopt : std::optional<int>(median_window));
        for (size_t r = 0; r < frames; ++r)
            for (int e = 0; e < SLFACE_ELEMENT_COUNT; ++e) {
                const slface::StatePrediction& p = states[r][std::size_t(e)];
                out[r * SLFACE_ELEMENT_COUNT + size_t(e)] = {p.known() ? p.state : -1, p.known() ? p.confidence : 0.0};
            }
        return SLFACE_OK;
    });
}

// ------------------------------------------------------------------------------------- stream

int slface_stream_create(slface_analyzer* analyzer, const char* media_path, double fps, int64_t container_frames,
                         slface_stream** out) {
    static const char* const fn = "slface_stream_create";
    return guarded(fn, [&]() -> int {
        if (!analyzer) return null_argument(fn, "analyzer");
        if (!out) return null_argument(fn, "out");
        if (!std::isfinite(fps) || fps < 0)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": fps must be finite and >= 0, not " + std::to_string(fps));
        if (container_frames < 0)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": container_frames must be >= 0, not " +
                                                       std::to_string(container_frames));
        auto stream = std::make_unique<slface_stream>(*analyzer, text_or(media_path, ""), fps);
        stream->partial.track.video.container_frames = container_frames;
        *out = stream.release();
        return SLFACE_OK;
    });
}

void slface_stream_destroy(slface_stream* stream) { delete stream; }

int slface_stream_push(slface_stream* stream, const uint8_t* data, int width, int height, size_t stride, int format,
                       double time_ms) {
    static const char* const fn = "slface_stream_push";
    return guarded(fn, [&]() -> int {
        if (!stream) return null_argument(fn, "stream");
        if (!data) return null_argument(fn, "data");
        if (stream->finished) return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": the stream is finished");
        if (!std::isfinite(time_ms) || !(time_ms > stream->last_time_ms))
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": time_ms " + std::to_string(time_ms) +
                                                       " is not finite and after the previous frame's " +
                                                       std::to_string(stream->last_time_ms));
        const cv::Mat image = image_of(fn, data, width, height, stride, format);
        if (stream->stream->frames() == 0) {
            stream->partial.track.video.width = width;
            stream->partial.track.video.height = height;
        }
        stream->stream->push(image, time_ms);
        stream->last_time_ms = time_ms;
        return SLFACE_OK;
    });
}

int slface_stream_latency(const slface_stream* stream) {
    if (!stream) return -1;
    return stream->latency;
}

const slface_track* slface_stream_track(const slface_stream* stream) { return stream ? &stream->partial : nullptr; }

int slface_stream_finish(slface_stream* stream, slface_track** out) {
    static const char* const fn = "slface_stream_finish";
    return guarded(fn, [&]() -> int {
        if (!stream) return null_argument(fn, "stream");
        if (!out) return null_argument(fn, "out");
        if (stream->finished) return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": the stream is finished");
        if (stream->stream->frames() == 0)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": no frame was pushed");
        stream->stream->finish();  // the last frames into `partial`
        slface::VideoInfo video = stream->partial.track.video;
        video.frame_count = std::int64_t(stream->partial.track.frames.size());
        const std::int64_t container = video.container_frames;  // as VideoReader flags a short file
        video.ended_early = container > 0 && container - video.frame_count > slface::ended_early_tolerance(container);
        // The frames go to the whole-video steps, not a copy of them (a long stream's are in a
        // spill file: a copy would be a second file as large). From here the stream is
        // finished, whether those steps succeed or not.
        stream->finished = true;
        slface::Track track = stream->analyzer.analyzer.finish_track(video, std::move(stream->partial.track.frames));
        auto result = std::make_unique<slface_track>(std::move(track));
        *out = result.release();
        return SLFACE_OK;
    });
}

// ------------------------------------------------------------------------- points and features

int slface_track_points(const slface_track* track, size_t i, slface_point* shape, slface_point* extended, int* source,
                        int* has_face) {
    static const char* const fn = "slface_track_points";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        const slface::TrackFrame& f = frame_at(fn, *track, i);
        if (shape)
            for (int k = 0; k < SLFACE_SHAPE_POINT_COUNT; ++k)
                shape[k] = f.shape ? to_c((*f.shape)[std::size_t(k)]) : slface_point{0.0f, 0.0f};
        for (int k = 0; k < SLFACE_EXTENDED_POINT_COUNT; ++k) {
            if (extended) extended[k] = f.extended ? to_c((*f.extended)[std::size_t(k)]) : slface_point{0.0f, 0.0f};
            if (source) source[k] = f.extended ? static_cast<int>(f.point_source[std::size_t(k)]) : SLFACE_SOURCE_DLIB;
        }
        if (has_face) *has_face = f.box ? 1 : 0;
        return SLFACE_OK;
    });
}

int slface_track_features(const slface_track* track, size_t i, double* values, size_t capacity, size_t* count) {
    static const char* const fn = "slface_track_features";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!values && capacity > 0) return null_argument(fn, "values");
        const slface::TrackFrame& f = frame_at(fn, *track, i);
        write_features(f.features ? &*f.features : nullptr, values, capacity, count);
        return SLFACE_OK;
    });
}

}  // extern "C"

// ------------------------------------------------------------------------------ the EAF, v2

namespace {

// The outputs of one slface_track_write_eaf2 call, as `slface annotate` names them.
struct EafOutputs {
    std::string eaf, series, tsconf;
    bool in_place = false;  // merging into eaf itself
};

bool same_file(const std::string& a, const std::string& b) {
    namespace fs = std::filesystem;
    std::error_code ec;
    return fs::weakly_canonical(fs::absolute(a), ec) == fs::weakly_canonical(fs::absolute(b), ec);
}

// Every refusal before anything is written: an existing output without overwrite, a merge the
// existing file would refuse.
void check_outputs(const char* fn, const EafOutputs& out, const slface_eaf_options2& o, const slface::EafDocument& doc,
                   const slface::MergeOptions& merge) {
    std::vector<std::string> paths;
    if (!out.in_place) paths.push_back(out.eaf);
    if (o.time_series) paths.insert(paths.end(), {out.series, out.tsconf});
    std::error_code ec;
    if (!o.overwrite)
        for (const auto& p : paths)
            if (std::filesystem::exists(p, ec))
                throw slface::Error(slface::ErrorCode::exists,
                                    std::string(fn) + ": " + p + " exists (set opts->overwrite to replace it)");
    if (o.merge_into && *o.merge_into) {
        std::vector<std::string> ids;
        for (const auto& t : doc.tiers) ids.push_back(t.id);
        slface::check_merge(o.merge_into, ids, merge);
    }
}

}  // namespace

extern "C" {

int slface_eaf_options2_init(slface_eaf_options2* opts, unsigned int version) {
    static const char* const fn = "slface_eaf_options2_init";
    return guarded(fn, [&]() -> int {
        if (!opts) return null_argument(fn, "opts");
        if (version != SLFACE_EAF_OPTIONS2_VERSION) return unknown_version(fn, "options version", version, 1);
        const slface_eaf_options2 r = SLFACE_EAF_OPTIONS2_INIT;
        *opts = r;
        return SLFACE_OK;
    });
}

int slface_track_write_eaf2(const slface_track* track, const char* eaf_path, const slface_eaf_options2* opts) {
    static const char* const fn = "slface_track_write_eaf2";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!eaf_path) return null_argument(fn, "eaf_path");
        if (!*eaf_path) return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": eaf_path is empty");
        slface_eaf_options2 o = SLFACE_EAF_OPTIONS2_INIT;
        if (opts) {
            if (opts->version != SLFACE_EAF_OPTIONS2_VERSION)
                return unknown_version(fn, "opts->version", opts->version, SLFACE_EAF_OPTIONS2_VERSION);
            o = *opts;
        }
        const bool merging = o.merge_into && *o.merge_into;
        slface::EafDocument doc = slface::track_document(track->track, slface::TrackDocumentOptions{});
        EafOutputs out;
        out.eaf = eaf_path;
        out.tsconf = slface::tsconf_path_for(out.eaf);
        out.series = out.tsconf.substr(0, out.tsconf.size() - std::string("_tsconf.xml").size()) + "_timeseries.csv";
        out.in_place = merging && same_file(o.merge_into, out.eaf);
        slface::MergeOptions merge;
        merge.on_clash = o.replace_ours ? slface::TierClash::replace_ours : slface::TierClash::refuse;
        merge.overwrite = o.overwrite != 0;
        check_outputs(fn, out, o, doc, merge);

        if (o.time_series)
            doc.linked_files = slface::write_time_series_files(slface::track_time_series(track->track), out.eaf, true);
        try {
            if (merging)
                slface::merge_eaf(o.merge_into, doc, out.eaf, merge);
            else
                slface::write_eaf(doc, out.eaf, o.overwrite != 0);
        } catch (...) {
            if (o.time_series) {  // no half export: the pair goes with the .eaf that failed
                std::remove(out.series.c_str());
                std::remove(out.tsconf.c_str());
            }
            throw;
        }
        return SLFACE_OK;
    });
}

}  // extern "C"

// ================================================================= added in 0.3 (see the header)

static_assert(SLFACE_FACE_SOURCE_NONE == int(slface::TrackSource::none) &&
                  SLFACE_FACE_SOURCE_DETECTED == int(slface::TrackSource::detected) &&
                  SLFACE_FACE_SOURCE_TRACKED == int(slface::TrackSource::tracked) &&
                  SLFACE_FACE_SOURCE_HELD == int(slface::TrackSource::held) &&
                  SLFACE_FACE_SOURCE_PROFILE == int(slface::TrackSource::profile),
              "slface_face_source is slface::TrackSource");
static_assert(SLFACE_REGION_COUNT == slface::face_region_count && SLFACE_REGION_MOUTH == int(slface::FaceRegion::mouth) &&
                  SLFACE_REGION_LEFT_EYE == int(slface::FaceRegion::left_eye) &&
                  SLFACE_REGION_RIGHT_EYE == int(slface::FaceRegion::right_eye) &&
                  SLFACE_REGION_LEFT_BROW == int(slface::FaceRegion::left_brow) &&
                  SLFACE_REGION_RIGHT_BROW == int(slface::FaceRegion::right_brow) &&
                  SLFACE_REGION_FACE == int(slface::FaceRegion::face),
              "slface_region is slface::FaceRegion");
static_assert(SLFACE_POSE_TRUSTED == slface::pose_trusted, "");

extern "C" {

int slface_track_face_source(const slface_track* track, size_t i, int* source) {
    static const char* const fn = "slface_track_face_source";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!source) return null_argument(fn, "source");
        *source = static_cast<int>(frame_at(fn, *track, i).face_source);
        return SLFACE_OK;
    });
}

int slface_track_pose_confidence(const slface_track* track, size_t i, double* confidence) {
    static const char* const fn = "slface_track_pose_confidence";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!confidence) return null_argument(fn, "confidence");
        const slface::TrackFrame& f = frame_at(fn, *track, i);
        *confidence = f.pose ? f.pose_confidence : 0.0;
        return SLFACE_OK;
    });
}

int slface_track_visibility(const slface_track* track, size_t i, float* visible, int* has) {
    static const char* const fn = "slface_track_visibility";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!visible) return null_argument(fn, "visible");
        const slface::TrackFrame& f = frame_at(fn, *track, i);
        for (int r = 0; r < SLFACE_REGION_COUNT; ++r)
            visible[r] = f.visibility ? (*f.visibility)[std::size_t(r)].visible : std::numeric_limits<float>::quiet_NaN();
        if (has) *has = f.visibility ? 1 : 0;
        return SLFACE_OK;
    });
}

size_t slface_track_occlusion_count(const slface_track* track) { return track ? track->track.occlusions.size() : 0; }

int slface_track_occlusion(const slface_track* track, size_t k, slface_segment* out) {
    static const char* const fn = "slface_track_occlusion";
    return guarded(fn, [&]() -> int {
        if (!track) return null_argument(fn, "track");
        if (!out) return null_argument(fn, "out");
        const auto& segments = track->track.occlusions;
        if (k >= segments.size())
            refuse(fn, "segment " + std::to_string(k) + " is past the track's " + std::to_string(segments.size()) +
                           " occlusion segments");
        const slface::Segment& s = segments[k];
        *out = slface_segment{s.start_ms, s.end_ms, s.value.c_str()};
        return SLFACE_OK;
    });
}

const char* slface_occlusion_vocabulary(size_t k) {
    try {
        const auto& values = slface::occlusion_vocabulary();
        return k < values.size() ? values[k].c_str() : nullptr;
    } catch (...) {
        return nullptr;
    }
}

}  // extern "C"
