// The facial-state tiers: one per element, values from paper Table 4 as a closed vocabulary.
#include <algorithm>
#include <string>

#include "slface/io/track_eaf.hpp"

namespace slface {
inline namespace v1 {
namespace {

const char* description(FacialElement e, LabelSet labels, int state) {
    const std::string name = state_name(e, labels, state);
    switch (e) {
        case FacialElement::eyebrow:
            if (name == "down") return "eyebrows lowered (frown) below the signer's rest position";
            if (name == "neutral") return "eyebrows at the signer's rest position";
            if (name == "raised") return "eyebrows raised above the signer's rest position";
            if (name == "shifted") return "eyebrows lowered or raised away from the rest position";
            break;
        case FacialElement::eye:
            if (name == "closed") return "eyelids closed (includes the closed phase of a blink)";
            if (name == "squint") return "eyes narrowed: lids partly closed";
            if (name == "open") return "eyes normally open";
            if (name == "wide") return "eyes wide open: more white above or below the iris than at rest";
            break;
        case FacialElement::vertical_mouth:
            if (name == "closed") return "lips together";
            if (name == "open") return "lips apart";
            if (name == "wide") return "mouth wide open: jaw lowered";
            break;
        case FacialElement::horizontal_mouth:
            if (name == "relaxed" || name == "neutral") return "mouth corners at rest";
            if (name == "narrow") return "lips rounded or pursed: mouth narrower than at rest";
            if (name == "wide") return "lips stretched or smiling: mouth wider than at rest";
            if (name == "shifted") return "mouth narrower or wider than at rest";
            break;
    }
    return "";
}

std::string tier_title(FacialElement e) {
    switch (e) {
        case FacialElement::eyebrow: return "Eyebrows";
        case FacialElement::eye: return "Eyes";
        case FacialElement::vertical_mouth: return "MouthVertical";
        case FacialElement::horizontal_mouth: return "MouthHorizontal";
    }
    return "State";
}

// pose_confidence and the visible probability of each FaceRegion (vis_mouth .. vis_face), as
// the frames CSV has them: no value without a pose / without visibility.
void add_confidence_columns(TimeSeries& series) {
    series.columns.push_back({"pose_confidence", {}, "", "how far the head pose can be trusted (below 0.5 it is flagged: "
                              "estimated under a hand or approximated in a far turn)", 0.0, 1.0, {90, 90, 90}});
    static const char* const what[face_region_count] = {"the mouth", "the eye on the image's left", "the eye on the image's right",
                                                        "the brow on the image's left", "the brow on the image's right",
                                                        "the whole face"};
    static const Rgb colours[face_region_count] = {{200, 40, 200}, {40, 160, 40}, {40, 200, 200},
                                                   {230, 140, 20}, {220, 200, 20}, {220, 40, 40}};
    for (int r = 0; r < face_region_count; ++r) {
        TimeSeriesColumn c;
        c.name = std::string("vis_") + region_name(FaceRegion(r));
        c.description = std::string("probability that ") + what[r] + " is visible (covered below 0.5: its states are then unknown)";
        c.min = 0.0;
        c.max = 1.0;
        c.colour = colours[r];
        series.columns.push_back(std::move(c));
    }
}

}  // namespace

ControlledVocabulary state_vocabulary(FacialElement element, LabelSet labels) {
    ControlledVocabulary cv;
    cv.id = tier_title(element) + (labels == LabelSet::progressive ? "Progressive" : "Absolute");
    cv.description = std::string("Paper Table 4, ") + label_set_name(labels) + " states of the " +
                     element_name(element) + ", estimated per frame by libslface and median-filtered.";
    for (int s = 0; s < state_count(element, labels); ++s)
        cv.entries.push_back({state_name(element, labels, s), description(element, labels, s)});
    return cv;
}

void add_state_tiers(EafDocument& doc, const Track& track, const StateTierNames& names) {
    for (int e = 0; e < facial_element_count; ++e) {
        const auto el = FacialElement(e);
        if (!track.state_labels[std::size_t(e)]) continue;
        ControlledVocabulary cv = state_vocabulary(el, *track.state_labels[std::size_t(e)]);
        const std::string cv_id = cv.id;
        if (std::none_of(doc.vocabularies.begin(), doc.vocabularies.end(),
                         [&](const ControlledVocabulary& v) { return v.id == cv_id; }))
            doc.vocabularies.push_back(std::move(cv));
        EafTier tier;
        tier.id = names.names[std::size_t(e)];
        tier.vocabulary_id = cv_id;
        tier.segments = track.state_segments[std::size_t(e)];
        doc.tiers.push_back(std::move(tier));
    }
}

ControlledVocabulary head_movement_vocabulary(bool with_directions) {
    ControlledVocabulary cv;
    cv.id = "HeadMovementEvent";
    cv.description =
        "Head movements found in the smoothed angle tracks by libslface: oscillations of pitch (nod) and yaw "
        "(shake), and roll or yaw held away from the signer's own usual pose (tilt, turn). Sides as seen in the "
        "video image.";
    cv.entries.push_back({"nod", "the head moves down and up (at least two alternating pitch swings)"});
    cv.entries.push_back({"shake", "the head turns from side to side (at least two alternating yaw swings)"});
    if (with_directions) {
        cv.entries.push_back({"tilt left", "the top of the head leans toward the image's left and stays there"});
        cv.entries.push_back({"tilt right", "the top of the head leans toward the image's right and stays there"});
        cv.entries.push_back({"turn left", "the nose turns toward the image's left and stays there"});
        cv.entries.push_back({"turn right", "the nose turns toward the image's right and stays there"});
    } else {
        cv.entries.push_back({"tilt", "the head leans sideways and stays there"});
        cv.entries.push_back({"turn", "the head turns to one side and stays there"});
    }
    return cv;
}

ControlledVocabulary occlusion_tier_vocabulary() {
    // The words of occlusion_label, each part of a value described; a part not listed here (a
    // value added to the vocabulary later) is described by its own words.
    static const std::pair<const char*, const char*> parts[] = {
        {"mouth", "the mouth"},
        {"eyes", "both eyes"},
        {"left eye", "the eye on the image's left (the signer's right; the eye state comes from the other eye)"},
        {"right eye", "the eye on the image's right (the signer's left; the eye state comes from the other eye)"},
        {"brows", "both brows"},
        {"left brow", "the brow on the image's left (the signer's right)"},
        {"right brow", "the brow on the image's right (the signer's left)"},
    };
    ControlledVocabulary cv;
    cv.id = "occlusion";
    cv.description =
        "What covers the signer's face (a hand, an arm, an object), frame by frame, as libslface's visibility model "
        "sees it. A covered element's state is unknown in the state tiers; with one eye covered the eye state comes "
        "from the other eye. Sides as seen in the video image.";
    for (const std::string& value : occlusion_vocabulary()) {
        if (value == "face") {
            cv.entries.push_back({value, "the whole face is covered: no element is seen, every state is unknown"});
            continue;
        }
        std::string text = "covered: ";
        for (std::size_t at = 0, n = 0; at <= value.size(); ++n) {
            const std::size_t end = std::min(value.find(" + ", at), value.size());
            const std::string part = value.substr(at, end - at);
            const auto it = std::find_if(std::begin(parts), std::end(parts), [&](const auto& p) { return part == p.first; });
            text += (n ? ", " : "") + (it != std::end(parts) ? std::string(it->second) : part);
            at = end + 3;
        }
        cv.entries.push_back({value, text + "; the states of what is covered are unknown"});
    }
    return cv;
}

TimeSeries track_time_series(const Track& track) {
    TimeSeries series = head_pose_time_series(track);
    struct Pick {
        int feature;
        const char* name;
        const char* description;
        double min, max;
        Rgb colour;
    };
    const Pick picks[] = {
        {feat_eye_openness, "eye_open_left", "eye openness h_e / w_e of the image-left eye (eq. 15)", 0.0, 0.6, {40, 160, 40}},
        {feat_eye_openness + 1, "eye_open_right", "eye openness of the image-right eye", 0.0, 0.6, {40, 200, 200}},
        {feat_brow_height, "brow_height_left", "brow above the eye centre, image-left side (eq. 14), / face scale", 0.0, 1.0, {230, 140, 20}},
        {feat_brow_height + feat_side1_offset, "brow_height_right", "the same, image-right side", 0.0, 1.0, {220, 200, 20}},
        {feat_mouth_width, "mouth_width", "mouth width / face scale (eq. 16 before the baseline)", 0.0, 2.0, {200, 40, 200}},
        {feat_mouth_upper, "lip_upper", "upper lip height / mouth width (eq. 17)", 0.0, 0.6, {200, 60, 60}},
        {feat_mouth_lower, "lip_lower", "lower lip height / mouth width (eq. 18)", 0.0, 0.8, {120, 60, 200}},
        {feat_mouth_inner_gap, "lip_gap", "gap between the inner lip contours / mouth width", 0.0, 0.6, {60, 120, 220}},
    };
    // Made on demand, frame by frame, like head_pose_time_series: the pose's three columns,
    // then the features', then the confidences' (add_confidence_columns).
    const std::size_t pose_columns = series.columns.size();
    std::vector<int> features;
    for (const Pick& p : picks) {
        TimeSeriesColumn c;
        c.name = p.name;
        c.description = p.description;
        c.min = p.min;
        c.max = p.max;
        c.colour = p.colour;
        series.columns.push_back(std::move(c));
        features.push_back(p.feature);
    }
    add_confidence_columns(series);
    const auto pose_sample = series.sample;
    series.sample = [&track, pose_sample, pose_columns, features](std::size_t i, double& time_ms, std::optional<double>* v) {
        pose_sample(i, time_ms, v);
        const TrackFrame& f = track.frames[i];
        v += pose_columns;
        for (const int feature : features)
            *v++ = f.features && f.features->measured[std::size_t(feature)]
                       ? std::optional<double>(f.features->value[std::size_t(feature)])
                       : std::nullopt;
        *v++ = f.pose ? std::optional<double>(f.pose_confidence) : std::nullopt;
        for (int r = 0; r < face_region_count; ++r)
            *v++ = f.visibility ? std::optional<double>((*f.visibility)[std::size_t(r)].visible) : std::nullopt;
    };
    return series;
}

EafDocument track_document(const Track& track, const TrackDocumentOptions& options) {
    EafDocument doc = head_pose_document(track);
    if (!options.head_pose) {
        doc.tiers.clear();
        doc.vocabularies.clear();
    }
    if (options.head_movements) {
        doc.vocabularies.push_back(head_movement_vocabulary(options.event_directions));
        doc.tiers.push_back({"HeadMovement", "HeadMovementEvent", head_event_segments(track.head_events, options.event_directions)});
    }
    if (options.states) add_state_tiers(doc, track, options.state_tiers);
    if (options.blinks) {
        const BlinkOptions& blink = track.analysis.blinks;
        ControlledVocabulary cv;
        cv.id = "BlinkEvent";
        cv.description = "Eye closures found by libslface: short ones are blinks, longer ones eyes closed.";
        cv.entries.push_back({blink.blink_label, "both eyes close and open again within " +
                                                     std::to_string(int(blink.max_blink_ms)) + " ms"});
        if (!blink.closed_label.empty())
            cv.entries.push_back({blink.closed_label, "the eyes stay closed longer than a blink"});
        doc.vocabularies.push_back(cv);
        doc.tiers.push_back({"Blink", "BlinkEvent", track.blinks});
    }
    if (options.occlusion) {
        ControlledVocabulary cv = occlusion_tier_vocabulary();
        doc.tiers.push_back({"Occlusion", cv.id, track.occlusions});
        doc.vocabularies.push_back(std::move(cv));
    }
    // How much of the video the tiers cover: a truncated or damaged file says so in the header.
    doc.properties["slface:frames-decoded"] = std::to_string(track.frames.size());
    if (track.video.container_frames > 0)
        doc.properties["slface:frames-in-container"] = std::to_string(track.video.container_frames);
    doc.properties["slface:ended-early"] = track.video.ended_early ? "true" : "false";
    return doc;
}

}  // namespace v1
}  // namespace slface
