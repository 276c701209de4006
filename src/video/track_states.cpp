// The facial states of a whole Track: the per-video baseline, the element models, the median
// filter (paper 4.2-4.3). A Track-level step because the baseline and the filter look at many
// frames; per-frame analysis stops at the features.
#include <vector>

#include "slface/video.hpp"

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

}  // namespace v1
}  // namespace slface
