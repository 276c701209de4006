// The facial states of a whole Track, a mapping of its frames through StateClassifier::classify
// (a Track-level step because the baseline and the median filter look at many frames;
// per-frame analysis stops at the features); and the blinks, which follow from the eye states.
#include <vector>

#include "slface/pipeline/events.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface {
inline namespace v1 {

std::optional<FacialFeatures> classified_features(const TrackFrame& f) {
    if (!f.features || !f.visibility) return f.features;
    FacialFeatures x = *f.features;
    const int side[2] = {feat_eye_openness, feat_eye_openness + 1};
    const bool covered[2] = {(*f.visibility)[std::size_t(FaceRegion::left_eye)].covered(),
                             (*f.visibility)[std::size_t(FaceRegion::right_eye)].covered()};
    for (int s = 0; s < 2; ++s) {
        const int own = side[s], other = side[1 - s];
        if (covered[s] && !covered[1 - s] && !x.measured[std::size_t(own)] && x.measured[std::size_t(other)]) {
            x.value[std::size_t(own)] = x.value[std::size_t(other)];
            x.measured[std::size_t(own)] = true;
        }
    }
    return x;
}

void estimate_states(Track& track, const StateClassifier& classifier, std::optional<int> median_window) {
    // Frame by frame (StateClassifier's streaming classify), so that a long video's frames,
    // kept in a file (TrackFrames), are never all in memory at once.
    std::optional<FacialFeatures> current;
    classifier.classify(
        track.frames.size(),
        [&](std::size_t i) -> const FacialFeatures* {
            current = classified_features(track.frames[i]);
            return current ? &*current : nullptr;
        },
        [&](std::size_t i, const FrameStates& states) { track.frames[i].states = states; }, median_window);
    track.state_labels = classifier.labels();
}

std::vector<Segment> track_blinks(const Track& track, const BlinkOptions& options) {
    std::vector<double> times;
    times.reserve(track.frames.size());
    for (const auto& f : track.frames) times.push_back(f.time_ms);
    BlinkOptions o = options;
    if (o.frame_ms <= 0.0 && !track.frames.empty() && track.duration_ms > track.frames.back().time_ms)
        o.frame_ms = track.duration_ms - track.frames.back().time_ms;
    const auto eye = std::size_t(FacialElement::eye);
    if (track.state_labels[eye]) {
        std::vector<int> states;
        states.reserve(track.frames.size());
        for (const auto& f : track.frames) states.push_back(f.states[eye].state);
        return blink_events(times, states, 0, o);
    }
    std::vector<std::optional<double>> openness;
    openness.reserve(track.frames.size());
    for (const auto& f : track.frames) {
        if (f.features && f.features->measured[feat_eye_openness] && f.features->measured[feat_eye_openness + 1])
            openness.push_back(0.5 * (f.features->value[feat_eye_openness] + f.features->value[feat_eye_openness + 1]));
        else
            openness.push_back(std::nullopt);
    }
    return blink_events_from_openness(times, openness, {}, o);
}

}  // namespace v1
}  // namespace slface
