// The C ABI (capi/include/slface/slface.h) over the C++ API. Every entry point catches every
// exception and turns it into a status code plus this thread's last-error message; out-params
// are written only once nothing can fail any more.
#include "slface/slface.h"

#include <optional>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/core/types.hpp"
#include "slface/pipeline/analyzer.hpp"

struct slface_analyzer {
    explicit slface_analyzer(const slface::AnalyzerOptions& options) : analyzer(options) {}
    slface::VideoAnalyzer analyzer;
    std::vector<slface_face> faces;  // the results of the last successful slface_analyze_image
};

struct slface_track {
    explicit slface_track(slface::Track t) : track(std::move(t)) {}
    slface::Track track;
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
            if (opts->shape_predictor_path && *opts->shape_predictor_path)
                options.shape_predictor_path = opts->shape_predictor_path;
            if (opts->models_dir && *opts->models_dir) options.models_dir = opts->models_dir;
            if (opts->pose_method && *opts->pose_method) options.pose_method = opts->pose_method;
            if (opts->smoothing != 0 && opts->smoothing != 1)
                return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": opts->smoothing must be 0 or 1, not " +
                                                           std::to_string(opts->smoothing));
            options.smoothing.enabled = opts->smoothing == 1;
            if (opts->verify_interval < -1)
                return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) +
                                                           ": opts->verify_interval must be >= 0 or -1 (default), not " +
                                                           std::to_string(opts->verify_interval));
            if (opts->redetect_interval < -1)
                return fail(SLFACE_E_INVALID_ARGUMENT,
                            std::string(fn) + ": opts->redetect_interval must be >= 0 or -1 (default), not " +
                                std::to_string(opts->redetect_interval));
            if (opts->verify_interval >= 0) options.tracker.verify_interval = opts->verify_interval;
            if (opts->redetect_interval >= 0) options.tracker.redetect_interval = opts->redetect_interval;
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
        if (width <= 0 || height <= 0)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": width and height must be > 0, not " +
                                                       std::to_string(width) + " x " + std::to_string(height));
        const int channels = channels_of(format);
        if (channels == 0)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": unknown pixel format " + std::to_string(format) +
                                                       " (an slface_pixel_format is 0.." +
                                                       std::to_string(int(SLFACE_PIXEL_BGRA32)) + ")");
        // The library's pixel limit; below it width * height * channels fits easily in size_t.
        slface::check_pixel_limit(fn, width, height, slface::ErrorCode::invalid_argument);
        const size_t row_bytes = static_cast<size_t>(width) * static_cast<size_t>(channels);
        if (stride < row_bytes)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": stride " + std::to_string(stride) +
                                                       " is smaller than width * " + std::to_string(channels) +
                                                       " = " + std::to_string(row_bytes) + " bytes");
        // The rows span (height - 1) * stride + row_bytes bytes; that must be addressable.
        const size_t rows_after_first = static_cast<size_t>(height) - 1;
        if (rows_after_first > 0 && stride > (std::numeric_limits<size_t>::max() - row_bytes) / rows_after_first)
            return fail(SLFACE_E_INVALID_ARGUMENT, std::string(fn) + ": stride " + std::to_string(stride) + " x height " +
                                                       std::to_string(height) + " overflows the address space");

        // A header over the caller's pixels (no copy); the analyzer only reads it.
        const cv::Mat wrapped(height, width, CV_8UC(channels), const_cast<uint8_t*>(data), stride);
        cv::Mat image;
        switch (format) {
        case SLFACE_PIXEL_RGB24: cv::cvtColor(wrapped, image, cv::COLOR_RGB2BGR); break;
        case SLFACE_PIXEL_RGBA32: cv::cvtColor(wrapped, image, cv::COLOR_RGBA2BGR); break;
        case SLFACE_PIXEL_BGRA32: cv::cvtColor(wrapped, image, cv::COLOR_BGRA2BGR); break;
        default: image = wrapped; break;  // GRAY8, BGR24 (checked above)
        }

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
        const slface::EafDocument doc = slface::track_document(*source, slface::TrackDocumentOptions{});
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
