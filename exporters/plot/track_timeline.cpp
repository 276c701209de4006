// The timeline figure of a Track (paper Figure 5): estimated states, head movements, blinks and
// occlusions, and optionally the annotated states of an .eaf below.
#include "slface/io/track_eaf.hpp"
#include "slface/views/track_views.hpp"

namespace slface {
inline namespace v1 {
namespace {

const char* row_name(FacialElement e) {
    switch (e) {
        case FacialElement::eyebrow: return "Eyebrow";
        case FacialElement::eye: return "Eye";
        case FacialElement::vertical_mouth: return "V mouth";
        case FacialElement::horizontal_mouth: return "H mouth";
    }
    return "?";
}

// Table 7 names "lowered" what Table 4 calls "down".
std::vector<std::string> plot_names(FacialElement e, LabelSet labels) {
    std::vector<std::string> names;
    for (int s = 0; s < state_count(e, labels); ++s) {
        std::string n = state_name(e, labels, s);
        if (e == FacialElement::eyebrow && n == "down") n = "lowered";
        names.push_back(n);
    }
    return names;
}

// Colours for the absolute set: the first state white (neutral / closed mouth), the other
// green, eyes closed red.
std::vector<Rgb> colours_for(FacialElement e, LabelSet labels) {
    const std::vector<std::string> names = plot_names(e, labels);
    if (labels == LabelSet::progressive) return table7_colours(row_name(e), names);
    if (e == FacialElement::eye) return {Rgb{220, 40, 40}, Rgb{245, 245, 245}};
    return {Rgb{245, 245, 245}, Rgb{40, 180, 60}};
}

}  // namespace

TimelinePlot track_timeline(const Track& track, const EafContents* truth, const FacialStateLabelOptions& tiers) {
    TimelinePlot plot;
    for (const auto& f : track.frames) plot.times_ms.push_back(f.time_ms);
    if (!track.frames.empty() && track.duration_ms > track.frames.back().time_ms)
        plot.frame_ms = track.duration_ms - track.frames.back().time_ms;
    plot.title = track.video.path;
    plot.rows_label = "estimated";
    for (int e = 0; e < facial_element_count; ++e) {
        const auto el = FacialElement(e);
        const auto& labels = track.state_labels[std::size_t(e)];
        if (!labels) continue;
        TimelineRow row;
        row.name = row_name(el);
        row.state_names = plot_names(el, *labels);
        row.colours = colours_for(el, *labels);
        for (const auto& f : track.frames) row.states.push_back(f.states[std::size_t(e)].state);
        plot.rows.push_back(std::move(row));
    }
    if (truth) {
        FacialStateLabelOptions o = tiers;
        o.last_frame_end_ms = track.duration_ms;
        o.unknown_is_error = false;
        const FacialStateLabels gt = facial_state_labels(*truth, plot.times_ms, o);
        plot.reference_label = "annotated (" + truth->path + ")";
        for (int e = 0; e < facial_element_count; ++e) {
            if (!gt.tier_found[std::size_t(e)]) continue;
            const auto el = FacialElement(e);
            const LabelSet labels = track.state_labels[std::size_t(e)].value_or(LabelSet::progressive);
            TimelineRow row;
            row.name = row_name(el);
            row.state_names = plot_names(el, labels);
            row.colours = colours_for(el, labels);
            for (const auto& v : gt.labels[std::size_t(e)])
                row.states.push_back(!v ? unknown_state : labels == LabelSet::absolute ? absolute_state(el, *v) : *v);
            plot.reference_rows.push_back(std::move(row));
        }
    }
    TimelineSegmentRow head{"Head", head_event_segments(track.head_events, true), {}};
    TimelineSegmentRow blink{"Blink", track.blinks, {}};
    TimelineSegmentRow occlusion{"Occlusion", track.occlusions, {}};
    plot.segment_rows = {head, blink, occlusion};
    return plot;
}

}  // namespace v1
}  // namespace slface
