// The head-pose tiers: one per angle, each with a closed vocabulary whose descriptions say in
// image terms what a value means, so that a linguist never has to guess whose "left" it is.
#include <cstdio>
#include <string>

#include "slface/io/eaf.hpp"
#include "slface/core/version.hpp"

namespace slface {
inline namespace v1 {
namespace {

std::string degrees(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

// The band where the label is "about to change": e.g. "10 degrees (hysteresis 2)".
std::string band(const QuantiseOptions& o) {
    return degrees(o.threshold_deg) + " degrees (a label changes once the angle is " +
           degrees(o.hysteresis_deg) + " degrees past it)";
}

ControlledVocabulary yaw_vocabulary(const QuantiseOptions& o) {
    const DirectionLabels l = default_labels(Angle::yaw);
    return {"HeadYawDirection",
            "Where the nose points, left or right, in the video image (the signer faces the camera, "
            "so the image's left is the signer's right). Threshold " + band(o) +
                "; runs shorter than " + degrees(o.min_duration_ms) + " ms are merged into their neighbours.",
            {{l.negative, "nose turned toward the image's left (the signer's right)"},
             {l.neutral, "face toward the camera: turned less than the threshold either way"},
             {l.positive, "nose turned toward the image's right (the signer's left)"}}};
}

ControlledVocabulary pitch_vocabulary(const QuantiseOptions& o) {
    const DirectionLabels l = default_labels(Angle::pitch);
    return {"HeadPitchDirection",
            "Whether the face tilts up or down in the video image. Threshold " + band(o) +
                "; runs shorter than " + degrees(o.min_duration_ms) + " ms are merged into their neighbours.",
            {{l.negative, "face tilted down: the nose moves down in the image (chin lowered)"},
             {l.neutral, "head level: tilted less than the threshold up or down"},
             {l.positive, "face tilted up: the nose moves up in the image (chin raised)"}}};
}

ControlledVocabulary roll_vocabulary(const QuantiseOptions& o) {
    const DirectionLabels l = default_labels(Angle::roll);
    return {"HeadRollDirection",
            "Toward which side of the video image the top of the head leans (the head tilts "
            "sideways, the eye line leaves the horizontal). Threshold " + band(o) +
                "; runs shorter than " + degrees(o.min_duration_ms) + " ms are merged into their neighbours.",
            {{l.negative, "head tilted clockwise in the image: the top of the head leans toward the "
                          "image's right (the signer's left shoulder); the eye on the image's left is higher"},
             {l.neutral, "head upright: the eye line within the threshold of horizontal"},
             {l.positive, "head tilted counter-clockwise in the image: the top of the head leans toward "
                          "the image's left (the signer's right shoulder); the eye on the image's right is higher"}}};
}

}  // namespace

EafDocument head_pose_document(const Track& track) {
    const auto& o = track.analysis.directions;
    EafDocument doc;
    doc.media_path = track.video.path;
    doc.author = "libslface " + version();
    doc.vocabularies = {yaw_vocabulary(o[std::size_t(Angle::yaw)]), pitch_vocabulary(o[std::size_t(Angle::pitch)]),
                        roll_vocabulary(o[std::size_t(Angle::roll)])};
    doc.tiers = {
        {"HeadYaw", "HeadYawDirection", track.directions[std::size_t(Angle::yaw)]},
        {"HeadPitch", "HeadPitchDirection", track.directions[std::size_t(Angle::pitch)]},
        {"HeadRoll", "HeadRollDirection", track.directions[std::size_t(Angle::roll)]},
    };
    return doc;
}

}  // namespace v1
}  // namespace slface
