// The whole-video analysis of a Track, done once by the pipeline (analyze_track): direction
// segments, head movements, blinks and state runs. The exporters map these; none recomputes them.
#include <algorithm>

#include "slface/pipeline/track.hpp"

namespace slface {
inline namespace v1 {

std::size_t Track::faces_found() const {
    return std::size_t(std::count_if(frames.begin(), frames.end(), [](const TrackFrame& f) { return f.box.has_value(); }));
}

std::vector<Segment> state_runs(const Track& track, FacialElement element) {
    std::vector<Segment> out;
    const auto e = std::size_t(element);
    if (!track.state_labels[e]) return out;
    const LabelSet labels = *track.state_labels[e];
    const auto& frames = track.frames;
    std::size_t i = 0;
    while (i < frames.size()) {
        const int s = frames[i].states[e].state;
        if (s == unknown_state) {
            ++i;
            continue;
        }
        std::size_t j = i + 1;
        while (j < frames.size() && frames[j].states[e].state == s) ++j;
        const double end = j < frames.size() ? frames[j].time_ms : std::max(track.duration_ms, frames[j - 1].time_ms + 1.0);
        if (end > frames[i].time_ms) out.push_back({frames[i].time_ms, end, state_name(element, labels, s)});
        i = j;
    }
    return out;
}

namespace {
double median_of(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}
// Trusted frames with a fit without the eye needed for its offset (the analyzer makes them on
// every 4th frame: 25 are 4 s of trusted frames at 25 fps).
constexpr std::size_t min_offset_frames = 25;
// Whether either eye is called covered (a frame can be trusted with an eye just below 0.5).
bool an_eye_covered(const TrackFrame& f) {
    return f.visibility && ((*f.visibility)[std::size_t(FaceRegion::left_eye)].covered() ||
                            (*f.visibility)[std::size_t(FaceRegion::right_eye)].covered());
}
// Which eye alone is covered (0 left, 1 right), with the mouth and the face seen; -1 otherwise.
int one_covered_eye(const TrackFrame& f) {
    if (!f.visibility) return -1;
    const Visibility& v = *f.visibility;
    const bool l = v[std::size_t(FaceRegion::left_eye)].covered(), r = v[std::size_t(FaceRegion::right_eye)].covered();
    if (l == r || v[std::size_t(FaceRegion::mouth)].covered() || v[std::size_t(FaceRegion::face)].covered()) return -1;
    return l ? 0 : 1;
}
}  // namespace

std::vector<std::optional<HeadPose>> trusted_poses(const Track& track, double bridge_ms) {
    const auto& frames = track.frames;
    std::vector<std::optional<HeadPose>> out(frames.size());
    // One covered eye alone: the pose fitted without that eye's points (FaceObservation::
    // pose_without_eye), less its median difference from the full fit over the video's trusted
    // frames (leaving an eye out moves the fit by a few degrees: docs/RESULTS.md).
    std::array<std::optional<HeadPose>, 2> offset;
    for (std::size_t k = 0; k < 2; ++k) {
        std::array<std::vector<double>, 3> d;
        for (const TrackFrame& f : frames) {
            if (!f.pose || f.pose_confidence < pose_trusted || !f.pose_without_eye[k] || an_eye_covered(f)) continue;
            d[0].push_back(f.pose->yaw - f.pose_without_eye[k]->yaw);
            d[1].push_back(f.pose->pitch - f.pose_without_eye[k]->pitch);
            d[2].push_back(f.pose->roll - f.pose_without_eye[k]->roll);
        }
        if (d[0].size() >= min_offset_frames) offset[k] = HeadPose{median_of(d[0]), median_of(d[1]), median_of(d[2])};
    }
    auto corrected = [&](std::size_t i) -> std::optional<HeadPose> {
        const int k = one_covered_eye(frames[i]);
        if (k < 0 || !offset[std::size_t(k)] || !frames[i].pose_without_eye[std::size_t(k)]) return std::nullopt;
        const HeadPose& r = *frames[i].pose_without_eye[std::size_t(k)];
        const HeadPose& o = *offset[std::size_t(k)];
        return HeadPose{r.yaw + o.yaw, r.pitch + o.pitch, r.roll + o.roll};
    };
    auto trusted = [&](std::size_t i) { return frames[i].smoothed && frames[i].pose_confidence >= pose_trusted; };
    std::size_t last = 0;  // the last trusted frame before i, when has_last
    bool has_last = false;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        if (trusted(i)) {
            out[i] = frames[i].smoothed;
            last = i;
            has_last = true;
            continue;
        }
        if (!frames[i].smoothed) {
            has_last = false;  // no bridge across frames without a face
            continue;
        }
        if (!has_last) continue;
        std::size_t j = i + 1;  // the next trusted frame, across flagged ones only
        while (j < frames.size() && frames[j].smoothed && !trusted(j)) ++j;
        if (j >= frames.size() || !trusted(j) || !(frames[j].time_ms - frames[last].time_ms <= bridge_ms)) {
            i = j - 1;  // the whole flagged run stays a gap
            continue;
        }
        const HeadPose& a = *frames[last].smoothed;
        const HeadPose& b = *frames[j].smoothed;
        const double span = frames[j].time_ms - frames[last].time_ms;
        for (std::size_t k = i; k < j; ++k) {
            const double t = span > 0.0 ? (frames[k].time_ms - frames[last].time_ms) / span : 0.5;
            HeadPose p;
            p.yaw = a.yaw + t * (b.yaw - a.yaw);
            p.pitch = a.pitch + t * (b.pitch - a.pitch);
            p.roll = a.roll + t * (b.roll - a.roll);
            // One covered eye: the yaw and the roll measured, the pitch bridged (the fit's pitch
            // without an eye made a nod of a hand's passing on cap13_edit2: docs/RESULTS.md).
            if (const auto c = corrected(k)) {
                p.yaw = c->yaw;
                p.roll = c->roll;
            }
            out[k] = p;
        }
        i = j - 1;
    }
    return out;
}

std::vector<Segment> occlusion_runs(const Track& track) {
    std::vector<Segment> out;
    const auto& frames = track.frames;
    auto label = [&](std::size_t i) { return frames[i].visibility ? occlusion_label(*frames[i].visibility) : std::string(); };
    std::size_t i = 0;
    while (i < frames.size()) {
        const std::string value = label(i);
        std::size_t j = i + 1;
        while (j < frames.size() && label(j) == value) ++j;
        const double end = j < frames.size() ? frames[j].time_ms : std::max(track.duration_ms, frames[j - 1].time_ms + 1.0);
        if (!value.empty() && end > frames[i].time_ms) out.push_back({frames[i].time_ms, end, value});
        i = j;
    }
    return out;
}

void analyze_track(Track& track, const TrackAnalysisOptions& options) {
    track.analysis = options;
    for (int a = 0; a < 3; ++a)
        track.directions[std::size_t(a)] =
            segment_angle(track, Angle(a), options.directions[std::size_t(a)], default_labels(Angle(a)));
    track.head_baseline = options.head_events.baseline ? options.head_events.baseline : head_baseline(track);
    HeadEventOptions events = options.head_events;
    events.baseline = track.head_baseline;
    track.head_events = head_movement_events(track, events);
    track.blinks = track_blinks(track, options.blinks);
    for (int e = 0; e < facial_element_count; ++e)
        track.state_segments[std::size_t(e)] = state_runs(track, FacialElement(e));
    track.occlusions = occlusion_runs(track);
}

}  // namespace v1
}  // namespace slface
