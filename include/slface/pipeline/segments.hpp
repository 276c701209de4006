// Quantising an angle track into segments of direction (for the ELAN head-pose tiers).
#pragma once

#include <string>
#include <vector>

#include "slface/core/export.hpp"


namespace slface {
inline namespace v1 {

struct Track;  // slface/pipeline/track.hpp

/// A labelled span of time, [start_ms, end_ms).
struct Segment {
    double start_ms = 0.0;
    double end_ms = 0.0;
    std::string value;
};

enum class Angle { yaw, pitch, roll };

struct QuantiseOptions {
    double threshold_deg = 10.0;   ///< |angle| below this is the neutral label
    double hysteresis_deg = 2.0;   ///< a label changes only once the angle is this far past the threshold
    double min_duration_ms = 200;  ///< shorter runs are merged into their neighbours
};

inline bool operator==(const QuantiseOptions& a, const QuantiseOptions& b) {
    return a.threshold_deg == b.threshold_deg && a.hysteresis_deg == b.hysteresis_deg &&
           a.min_duration_ms == b.min_duration_ms;
}
inline bool operator!=(const QuantiseOptions& a, const QuantiseOptions& b) { return !(a == b); }

/// The labels for angle < -threshold, |angle| < threshold, angle > threshold.
struct DirectionLabels {
    std::string negative, neutral, positive;
};

/// Image-relative default labels: yaw left / frontal / right (where the nose points), pitch
/// down / level / up, roll right / upright / left (toward which side of the image the top of
/// the head leans; roll > 0 is counter-clockwise, so it leans left).
SLFACE_API DirectionLabels default_labels(Angle angle);

/// The smoothed `angle` of each frame of `track` quantised with `options`, as segments that
/// are ordered, non-overlapping and at least min_duration_ms long where the track allows.
/// A frame covers [its time, the next frame's time); frames without a face break segments.
/// An empty label yields no segment (leave `neutral` empty to annotate only the turns), and a
/// stretch of face frames between two gaps that is shorter than min_duration_ms as a whole
/// yields none either. The full rule is described at the top of src/pipeline/segments.cpp.
SLFACE_API std::vector<Segment> segment_angle(const Track& track, Angle angle,
                                              const QuantiseOptions& options,
                                              const DirectionLabels& labels);

}  // namespace v1
}  // namespace slface
