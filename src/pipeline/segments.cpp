// Quantising an angle track into labelled segments.
//
// The rule, in three steps (each chosen so that the tiers read like a linguist's own, without
// flicker, and without ever claiming a direction where no face was seen):
//
// 1. Labels per frame, with hysteresis (a Schmitt trigger on both sides of neutral). With
//    threshold T and hysteresis H, a frame's state moves
//      to positive  when angle >  T + H,
//      to negative  when angle < -(T + H),
//      to neutral   from positive when angle <  T - H, from negative when angle > -(T - H),
//    and otherwise keeps the previous frame's state. The first frame after a gap (or at the
//    start) has no previous state and takes the plain threshold: positive above T, negative
//    below -T, neutral otherwise. Jitter of less than ±H around a threshold therefore never
//    changes the label.
// 2. Runs. A frame covers [its time, the next frame's time); the last frame covers 1000 / fps
//    (or the median frame spacing when the frame rate is unknown, or up to Track::duration_ms
//    as a last resort). A frame without a face (no smoothed pose, or a non-finite angle) is a
//    gap: runs never span it, and the state restarts after it. The face frames between two gaps
//    form an "island".
// 3. Minimum duration. Within an island, the shortest run that is shorter than
//    min_duration_ms is merged into a neighbour, repeatedly, until every run is long enough or
//    the island is a single run. The neighbour chosen is the one whose label is closer on the
//    scale negative < neutral < positive (a brief "right" between "frontal" and "left" is a
//    passage through frontal, not a turn); on a tie the longer neighbour; then the earlier one.
//    Runs that end up with equal labels side by side are joined. An island that is shorter than
//    min_duration_ms as a whole (a face glimpsed between two gaps) yields no segment: it is too
//    short to call a direction, and most often a false detection.
//
// An empty label yields no segment (the merging still treats it as a state), so a caller can
// leave `neutral` empty to annotate only the turns.
#include "slface/pipeline/segments.hpp"
#include "slface/pipeline/track.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <utility>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {
namespace {

struct Run {
    double start = 0.0;
    double end = 0.0;
    int state = 0;  // -1 negative, 0 neutral, +1 positive
    double length() const { return end - start; }
};

std::optional<double> angle_of(const std::optional<HeadPose>& pose, Angle angle) {
    if (!pose) return std::nullopt;
    double value = 0.0;
    switch (angle) {
        case Angle::yaw: value = pose->yaw; break;
        case Angle::pitch: value = pose->pitch; break;
        case Angle::roll: value = pose->roll; break;
    }
    if (!std::isfinite(value)) return std::nullopt;
    return value;
}

int initial_state(double a, double threshold) {
    if (a > threshold) return 1;
    if (a < -threshold) return -1;
    return 0;
}

int next_state(int state, double a, double threshold, double hysteresis) {
    const double enter = threshold + hysteresis;
    const double leave = threshold - hysteresis;
    if (a > enter) return 1;
    if (a < -enter) return -1;
    if (state == 1 && a < leave) return 0;
    if (state == -1 && a > -leave) return 0;
    return state;
}

// How long the last frame lasts: the nominal frame period when the container knows it,
// otherwise the typical spacing of the frames seen, otherwise up to the track's end.
double last_frame_length(const Track& track) {
    if (std::isfinite(track.video.fps) && track.video.fps > 0.0) return 1000.0 / track.video.fps;
    std::vector<double> steps;
    for (std::size_t i = 1; i < track.frames.size(); ++i) {
        const double d = track.frames[i].time_ms - track.frames[i - 1].time_ms;
        if (std::isfinite(d) && d > 0.0) steps.push_back(d);
    }
    if (!steps.empty()) {
        auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
        std::nth_element(steps.begin(), mid, steps.end());
        return *mid;
    }
    if (!track.frames.empty()) {
        const double d = track.duration_ms - track.frames.back().time_ms;
        if (std::isfinite(d) && d > 0.0) return d;
    }
    return 0.0;
}

// Merges the short runs of one island in place (step 3). A doubly linked list over the runs
// and an ordered set of (length, position) keep it O(n log n) for hour-long videos.
std::vector<Run> merge_short_runs(const std::vector<Run>& runs, double min_duration) {
    const std::size_t n = runs.size();
    if (n <= 1 || min_duration <= 0.0) return runs;

    std::vector<Run> r = runs;
    constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
    std::vector<std::size_t> prev(n), next(n);
    std::vector<bool> alive(n, true);
    for (std::size_t i = 0; i < n; ++i) {
        prev[i] = i == 0 ? none : i - 1;
        next[i] = i + 1 == n ? none : i + 1;
    }
    std::set<std::pair<double, std::size_t>> short_runs;
    for (std::size_t i = 0; i < n; ++i)
        if (r[i].length() < min_duration) short_runs.insert({r[i].length(), i});
    std::size_t count = n;

    auto remove_from_set = [&](std::size_t i) { short_runs.erase({r[i].length(), i}); };
    auto add_to_set = [&](std::size_t i) {
        if (r[i].length() < min_duration) short_runs.insert({r[i].length(), i});
    };
    // Absorbs run `victim` into its neighbour `keeper` (adjacent in the list).
    auto absorb = [&](std::size_t keeper, std::size_t victim) {
        remove_from_set(keeper);
        remove_from_set(victim);
        r[keeper].start = std::min(r[keeper].start, r[victim].start);
        r[keeper].end = std::max(r[keeper].end, r[victim].end);
        alive[victim] = false;
        const std::size_t p = prev[victim], q = next[victim];
        if (p != none) next[p] = q;
        if (q != none) prev[q] = p;
        --count;
        add_to_set(keeper);
    };

    while (count > 1 && !short_runs.empty()) {
        const std::size_t i = short_runs.begin()->second;
        const std::size_t p = prev[i], q = next[i];
        std::size_t target;
        if (p == none) {
            target = q;
        } else if (q == none) {
            target = p;
        } else {
            const int dp = std::abs(r[p].state - r[i].state);
            const int dq = std::abs(r[q].state - r[i].state);
            if (dp != dq) target = dp < dq ? p : q;
            else target = r[q].length() > r[p].length() ? q : p;
        }
        absorb(target, i);
        // The keeper may now touch a run with its own label: they are one run.
        const std::size_t before = prev[target], after = next[target];
        if (after != none && r[after].state == r[target].state) absorb(target, after);
        if (before != none && r[before].state == r[target].state) absorb(target, before);
    }

    std::vector<Run> out;
    out.reserve(count);
    for (std::size_t i = 0; i < n; ++i)
        if (alive[i]) out.push_back(r[i]);
    std::sort(out.begin(), out.end(), [](const Run& a, const Run& b) { return a.start < b.start; });
    return out;
}

}  // namespace

DirectionLabels default_labels(Angle angle) {
    switch (angle) {
        case Angle::yaw: return {"left", "frontal", "right"};
        case Angle::pitch: return {"down", "level", "up"};
        case Angle::roll: return {"right", "upright", "left"};
    }
    throw Error(ErrorCode::invalid_argument, "default_labels: unknown angle");
}

std::vector<Segment> segment_angle(const Track& track, Angle angle, const QuantiseOptions& options,
                                   const DirectionLabels& labels) {
    const double threshold = options.threshold_deg;
    const double hysteresis = options.hysteresis_deg;
    const double min_duration = options.min_duration_ms;
    if (!std::isfinite(threshold) || threshold < 0.0)
        throw Error(ErrorCode::invalid_argument, "segment_angle: threshold_deg must be >= 0");
    if (!std::isfinite(hysteresis) || hysteresis < 0.0)
        throw Error(ErrorCode::invalid_argument, "segment_angle: hysteresis_deg must be >= 0");
    if (!std::isfinite(min_duration) || min_duration < 0.0)
        throw Error(ErrorCode::invalid_argument, "segment_angle: min_duration_ms must be >= 0");

    const auto& frames = track.frames;
    const double last_length = last_frame_length(track);
    const std::vector<std::optional<HeadPose>> poses = trusted_poses(track);

    std::vector<std::vector<Run>> islands;
    std::vector<Run> island;
    int state = 0;
    bool in_island = false;
    double covered_until = -std::numeric_limits<double>::infinity();
    auto close_island = [&]() {
        if (!island.empty()) islands.push_back(std::move(island));
        island.clear();
        in_island = false;
    };

    for (std::size_t i = 0; i < frames.size(); ++i) {
        const auto a = angle_of(poses[i], angle);
        if (!a) {
            close_island();
            continue;
        }
        state = in_island ? next_state(state, *a, threshold, hysteresis) : initial_state(*a, threshold);
        in_island = true;
        const double own = frames[i].time_ms;
        const double end = i + 1 < frames.size() ? frames[i + 1].time_ms : own + last_length;
        // Frames out of time order or sharing a time stamp cover nothing (they still set the
        // state); starting at the end of what is covered keeps the output from overlapping.
        const double start = std::max(own, covered_until);
        if (!std::isfinite(start) || !std::isfinite(end) || !(end > start)) continue;
        covered_until = end;
        if (!island.empty() && island.back().state == state && island.back().end == start) {
            island.back().end = end;
        } else {
            island.push_back({start, end, state});
        }
    }
    close_island();

    const std::string* label_of[3] = {&labels.negative, &labels.neutral, &labels.positive};
    std::vector<Segment> segments;
    for (const auto& runs : islands) {
        const double length = runs.back().end - runs.front().start;
        if (length < min_duration) continue;
        for (const Run& run : merge_short_runs(runs, min_duration)) {
            const std::string& value = *label_of[run.state + 1];
            if (value.empty() || !(run.end > run.start)) continue;
            segments.push_back({run.start, run.end, value});
        }
    }
    return segments;
}

}  // namespace v1
}  // namespace slface
