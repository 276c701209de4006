// The facial states of a whole Track: the per-video baseline, the element models, the median
// filter (paper 4.2-4.3); and the blinks, which follow from the eye states. A Track-level step because the baseline and the filter look at many
// frames; per-frame analysis stops at the features.
#include <vector>

#include "slface/pipeline/events.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface {
inline namespace v1 {

void estimate_states(Track& track, const StateModelSet& models, int median_window) {
    // The baseline over the frames with a face, in time order (unmeasured features are skipped
    // by FeatureBaseline itself).
    std::vector<FacialFeatures> measured;
    measured.reserve(track.frames.size());
    for (const TrackFrame& f : track.frames)
        if (f.features) measured.push_back(*f.features);
    const FeatureBaseline baseline = FeatureBaseline::compute(measured, models.baseline());

    std::array<std::vector<StatePrediction>, facial_element_count> per_element;
    for (auto& v : per_element) v.reserve(track.frames.size());
    for (const TrackFrame& f : track.frames) {
        std::array<StatePrediction, facial_element_count> p{};
        if (f.features) p = models.predict(baseline.apply(*f.features));
        for (int e = 0; e < facial_element_count; ++e) per_element[std::size_t(e)].push_back(p[std::size_t(e)]);
    }
    for (int e = 0; e < facial_element_count; ++e) {
        const ElementModel* model = models.get(FacialElement(e));
        track.state_labels[std::size_t(e)] = model ? std::optional<LabelSet>(model->labels()) : std::nullopt;
        const std::vector<StatePrediction> filtered = median_filter_states(per_element[std::size_t(e)], median_window);
        for (std::size_t i = 0; i < track.frames.size(); ++i) track.frames[i].states[std::size_t(e)] = filtered[i];
    }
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
