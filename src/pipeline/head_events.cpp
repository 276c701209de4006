// Head movement events and blinks (include/slface/events.hpp).
//
// Oscillations (nod, shake). On each island of face frames (the frames between two gaps), the
// angle's turning points are found with a zig-zag of hysteresis A (the swing threshold): a
// running maximum becomes a peak once the angle has fallen A below it, a running minimum a
// trough once the angle has risen A above it; at the end of the island the extremum still
// pending is the last turning point. Consecutive turning points therefore alternate and differ
// by at least A, and jitter smaller than A never makes one. Around each turning point, the
// frames within settle_fraction * A of its extreme value are "at" it: the head arrives at the
// first of them and leaves at the last. A swing runs from leaving one turning point to arriving
// at the next; an oscillation is a run of swings, each at most max_swing_ms long, with at most
// max_dwell_ms between arriving at and leaving each inner turning point. A slow movement, or a
// hold at one end (out, stay, back: a turn), is no oscillation.
//
// Held positions (tilt, turn): the angle minus the baseline through the Schmitt trigger of
// segment_angle (enter beyond threshold + hysteresis, leave within threshold - hysteresis;
// the first frame of an island takes the plain threshold), runs of a non-neutral state at
// least min_hold_ms long.
//
// Frame times as in segments.cpp: a frame covers [its time, the next frame's time) and the
// last one frame_ms; a frame without a value is a gap that every event stops at.
#include "slface/pipeline/events.hpp"
#include "slface/pipeline/track.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

namespace slface {
inline namespace v1 {
namespace {

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorCode::invalid_argument, what); }

void require_finite_non_negative(double v, const char* name) {
    if (!std::isfinite(v) || v < 0.0) invalid(std::string("head_movement_events: ") + name + " must be finite and >= 0");
}

double median_of(std::vector<double> v) {
    const std::size_t n = v.size();
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(v.begin(), mid, v.end());
    const double upper = *mid;
    if (n % 2 == 1) return upper;
    const double lower = *std::max_element(v.begin(), mid);
    return (lower + upper) / 2.0;
}

// The length of the last frame: `frame_ms` when positive, else the median positive spacing.
double last_frame_length(const std::vector<double>& times, double frame_ms) {
    if (std::isfinite(frame_ms) && frame_ms > 0.0) return frame_ms;
    std::vector<double> steps;
    for (std::size_t i = 1; i < times.size(); ++i) {
        const double d = times[i] - times[i - 1];
        if (std::isfinite(d) && d > 0.0) steps.push_back(d);
    }
    return steps.empty() ? 0.0 : median_of(std::move(steps));
}

void require_times(const std::vector<double>& times, const char* who) {
    for (std::size_t i = 0; i < times.size(); ++i) {
        if (!std::isfinite(times[i])) invalid(std::string(who) + ": frame times must be finite");
        if (i > 0 && times[i] < times[i - 1]) invalid(std::string(who) + ": frame times must be ascending");
    }
}

// One angle of every frame, its frame spans, and its islands.
struct Series {
    std::vector<double> value;  // NaN = gap
    const std::vector<double>* times = nullptr;  // the frames' times, not copied (hours of frames)
    double last_length = 0.0;
    std::vector<std::pair<std::size_t, std::size_t>> islands;  // [first, last] frame indices
    // Frame i's span: its time to the next frame's (the last frame: last_length).
    double start(std::size_t i) const { return (*times)[i]; }
    double end(std::size_t i) const { return i + 1 < times->size() ? (*times)[i + 1] : (*times)[i] + last_length; }
};

Series make_series(const std::vector<double>& times, const std::vector<std::optional<HeadPose>>& poses,
                   double last_length, Angle angle, double baseline) {
    Series s;
    const std::size_t n = times.size();
    s.value.assign(n, std::numeric_limits<double>::quiet_NaN());
    s.times = &times;
    s.last_length = last_length;
    for (std::size_t i = 0; i < n; ++i) {
        if (!poses[i]) continue;
        double a = 0.0;
        switch (angle) {
            case Angle::yaw: a = poses[i]->yaw; break;
            case Angle::pitch: a = poses[i]->pitch; break;
            case Angle::roll: a = poses[i]->roll; break;
        }
        if (std::isfinite(a)) s.value[i] = a - baseline;
    }
    std::size_t i = 0;
    while (i < n) {
        if (std::isnan(s.value[i])) {
            ++i;
            continue;
        }
        std::size_t j = i;
        while (j + 1 < n && !std::isnan(s.value[j + 1])) ++j;
        s.islands.push_back({i, j});
        i = j + 1;
    }
    return s;
}

struct TurningPoint {
    std::size_t extreme = 0;  // the frame of the extreme value
    double value = 0.0;
    std::size_t arrive = 0, leave = 0;
};

// The turning points of frames [first, last] (all with values), with arrive / leave frames.
std::vector<TurningPoint> turning_points(const Series& s, std::size_t first, std::size_t last, double swing,
                                         double settle) {
    std::vector<TurningPoint> tps;
    int dir = 0;  // +1 rising (a peak pending), -1 falling (a trough pending), 0 not yet known
    std::size_t hi_i = first, lo_i = first;
    for (std::size_t i = first; i <= last; ++i) {
        const double v = s.value[i];
        if (v > s.value[hi_i]) hi_i = i;
        if (v < s.value[lo_i]) lo_i = i;
        if (dir >= 0 && s.value[hi_i] - v >= swing) {
            tps.push_back({hi_i, s.value[hi_i], 0, 0});
            dir = -1;
            lo_i = i;
        } else if (dir <= 0 && v - s.value[lo_i] >= swing) {
            tps.push_back({lo_i, s.value[lo_i], 0, 0});
            dir = 1;
            hi_i = i;
        }
    }
    if (dir == 1) tps.push_back({hi_i, s.value[hi_i], 0, 0});
    if (dir == -1) tps.push_back({lo_i, s.value[lo_i], 0, 0});

    for (std::size_t k = 0; k < tps.size(); ++k) {
        // Between the neighbouring turning points every value lies on this one's side, so
        // "near" is just the distance to the extreme value.
        const std::size_t lower = k == 0 ? first : tps[k - 1].extreme;
        const std::size_t upper = k + 1 == tps.size() ? last : tps[k + 1].extreme;
        const double ext = tps[k].value;
        std::size_t a = tps[k].extreme, l = tps[k].extreme;
        for (std::size_t i = lower; i <= tps[k].extreme; ++i)
            if (std::abs(s.value[i] - ext) <= settle) {
                a = i;
                break;
            }
        for (std::size_t i = upper + 1; i-- > tps[k].extreme;)
            if (std::abs(s.value[i] - ext) <= settle) {
                l = i;
                break;
            }
        tps[k].arrive = a;
        tps[k].leave = l;
    }
    return tps;
}

void find_oscillations(const Series& s, HeadEventKind kind, double swing, const HeadEventOptions& o,
                       std::vector<HeadEvent>& out) {
    const double settle = o.settle_fraction * swing;
    for (const auto& [first, last] : s.islands) {
        const auto tps = turning_points(s, first, last, swing, settle);
        std::size_t k = 0;
        while (k + 1 < tps.size()) {
            // Extend a run of swings from turning point k.
            std::size_t j = k;
            while (j + 1 < tps.size()) {
                const double swing_ms = s.start(tps[j + 1].arrive) - s.start(tps[j].leave);
                if (!(swing_ms <= o.max_swing_ms)) break;
                if (j > k) {
                    const double dwell = s.start(tps[j].leave) - s.start(tps[j].arrive);
                    if (!(dwell <= o.max_dwell_ms)) break;
                }
                ++j;
            }
            const int swings = static_cast<int>(j - k);
            if (swings >= o.min_swings && swings > 0) {
                double sum = 0.0;
                for (std::size_t m = k; m < j; ++m) sum += std::abs(tps[m + 1].value - tps[m].value);
                HeadEvent e;
                e.kind = kind;
                e.start_ms = s.start(tps[k].leave);
                e.end_ms = s.end(tps[j].arrive);
                e.direction = tps[k + 1].value > tps[k].value ? 1 : -1;
                e.amplitude_deg = sum / swings;
                e.swings = swings;
                if (e.end_ms > e.start_ms) out.push_back(e);
            }
            k = j > k ? j : k + 1;
        }
    }
}

void find_holds(const Series& s, HeadEventKind kind, double threshold, const HeadEventOptions& o,
                std::vector<HeadEvent>& out) {
    const double enter = threshold + o.hysteresis_deg;
    const double leave = std::max(0.0, threshold - o.hysteresis_deg);
    for (const auto& [first, last] : s.islands) {
        int state = 0;
        std::size_t run_first = first;
        auto close = [&](std::size_t run_last) {
            if (state == 0) return;
            HeadEvent e;
            e.kind = kind;
            e.start_ms = s.start(run_first);
            e.end_ms = s.end(run_last);
            e.direction = state;
            for (std::size_t i = run_first; i <= run_last; ++i)
                e.amplitude_deg = std::max(e.amplitude_deg, std::abs(s.value[i]));
            if (e.end_ms - e.start_ms >= o.min_hold_ms && e.end_ms > e.start_ms) out.push_back(e);
        };
        for (std::size_t i = first; i <= last; ++i) {
            const double d = s.value[i];
            int next;
            if (i == first) {
                next = d > threshold ? 1 : d < -threshold ? -1 : 0;
            } else if (d > enter) {
                next = 1;
            } else if (d < -enter) {
                next = -1;
            } else if ((state == 1 && d < leave) || (state == -1 && d > -leave)) {
                next = 0;
            } else {
                next = state;
            }
            if (i == first) {
                state = next;
                run_first = i;
            } else if (next != state) {
                close(i - 1);
                state = next;
                run_first = i;
            }
        }
        close(last);
    }
}

double threshold_of(HeadEventKind kind, const HeadEventOptions& o) {
    switch (kind) {
        case HeadEventKind::nod: return o.nod_swing_deg;
        case HeadEventKind::shake: return o.shake_swing_deg;
        case HeadEventKind::tilt: return o.tilt_deg;
        case HeadEventKind::turn: return o.turn_deg;
    }
    return 1.0;
}

bool is_oscillation(HeadEventKind kind) { return kind == HeadEventKind::nod || kind == HeadEventKind::shake; }

// The greedy placement described in events.hpp.
std::vector<HeadEvent> resolve(std::vector<HeadEvent> candidates, const HeadEventOptions& o, const Series& yaw,
                               const Series& roll) {
    auto score = [&](const HeadEvent& e) {
        const double t = threshold_of(e.kind, o);
        return t > 0.0 ? e.amplitude_deg / t : e.amplitude_deg;
    };
    std::stable_sort(candidates.begin(), candidates.end(), [&](const HeadEvent& a, const HeadEvent& b) {
        const bool oa = is_oscillation(a.kind), ob = is_oscillation(b.kind);
        if (oa != ob) return oa;
        const double sa = score(a), sb = score(b);
        if (sa != sb) return sa > sb;
        return a.start_ms < b.start_ms;
    });

    std::vector<HeadEvent> placed;
    auto overlaps = [](const HeadEvent& a, double s, double e) { return a.start_ms < e && s < a.end_ms; };
    for (const HeadEvent& c : candidates) {
        if (is_oscillation(c.kind)) {
            const bool clash = std::any_of(placed.begin(), placed.end(),
                                           [&](const HeadEvent& p) { return overlaps(p, c.start_ms, c.end_ms); });
            if (!clash) placed.push_back(c);
            continue;
        }
        // Cut the held position around what is placed.
        std::vector<std::pair<double, double>> blocked;
        for (const HeadEvent& p : placed)
            if (overlaps(p, c.start_ms, c.end_ms)) blocked.push_back({p.start_ms, p.end_ms});
        std::sort(blocked.begin(), blocked.end());
        std::vector<std::pair<double, double>> pieces;
        double from = c.start_ms;
        for (const auto& [bs, be] : blocked) {
            if (bs > from) pieces.push_back({from, std::min(bs, c.end_ms)});
            from = std::max(from, be);
        }
        if (from < c.end_ms) pieces.push_back({from, c.end_ms});
        const Series& s = c.kind == HeadEventKind::turn ? yaw : roll;
        for (const auto& [ps, pe] : pieces) {
            if (!(pe - ps >= o.min_hold_ms) || !(pe > ps)) continue;
            HeadEvent e = c;
            e.start_ms = ps;
            e.end_ms = pe;
            e.amplitude_deg = 0.0;
            for (std::size_t i = 0; i < s.value.size(); ++i)
                if (s.start(i) < pe && ps < s.end(i) && !std::isnan(s.value[i]) && (s.value[i] > 0) == (c.direction > 0))
                    e.amplitude_deg = std::max(e.amplitude_deg, std::abs(s.value[i]));
            placed.push_back(e);
        }
    }
    std::sort(placed.begin(), placed.end(), [](const HeadEvent& a, const HeadEvent& b) { return a.start_ms < b.start_ms; });
    return placed;
}

std::optional<double> median_angle(const std::vector<std::optional<HeadPose>>& poses, Angle angle) {
    std::vector<double> v;
    v.reserve(poses.size());
    for (const auto& p : poses) {
        if (!p) continue;
        const double a = angle == Angle::yaw ? p->yaw : angle == Angle::pitch ? p->pitch : p->roll;
        if (std::isfinite(a)) v.push_back(a);
    }
    if (v.empty()) return std::nullopt;
    return median_of(std::move(v));
}

std::optional<HeadPose> baseline_of(const std::vector<std::optional<HeadPose>>& poses) {
    const auto y = median_angle(poses, Angle::yaw);
    const auto p = median_angle(poses, Angle::pitch);
    const auto r = median_angle(poses, Angle::roll);
    if (!y && !p && !r) return std::nullopt;
    return HeadPose{y.value_or(0.0), p.value_or(0.0), r.value_or(0.0)};
}

}  // namespace

std::string to_string(HeadEventKind kind) {
    switch (kind) {
        case HeadEventKind::nod: return "nod";
        case HeadEventKind::shake: return "shake";
        case HeadEventKind::tilt: return "tilt";
        case HeadEventKind::turn: return "turn";
    }
    invalid("to_string: unknown HeadEventKind");
}

std::optional<HeadPose> head_baseline(const Track& track) { return baseline_of(trusted_poses(track)); }

std::vector<HeadEvent> head_movement_events(const std::vector<double>& times_ms,
                                            const std::vector<std::optional<HeadPose>>& poses, double frame_ms,
                                            const HeadEventOptions& o) {
    if (times_ms.size() != poses.size()) invalid("head_movement_events: times_ms and poses differ in size");
    require_finite_non_negative(o.nod_swing_deg, "nod_swing_deg");
    require_finite_non_negative(o.shake_swing_deg, "shake_swing_deg");
    require_finite_non_negative(o.max_swing_ms, "max_swing_ms");
    require_finite_non_negative(o.max_dwell_ms, "max_dwell_ms");
    require_finite_non_negative(o.settle_fraction, "settle_fraction");
    require_finite_non_negative(o.tilt_deg, "tilt_deg");
    require_finite_non_negative(o.turn_deg, "turn_deg");
    require_finite_non_negative(o.hysteresis_deg, "hysteresis_deg");
    require_finite_non_negative(o.min_hold_ms, "min_hold_ms");
    if (o.min_swings < 1) invalid("head_movement_events: min_swings must be >= 1");
    if (o.baseline && !(std::isfinite(o.baseline->yaw) && std::isfinite(o.baseline->pitch) &&
                        std::isfinite(o.baseline->roll)))
        invalid("head_movement_events: the baseline must be finite");
    require_times(times_ms, "head_movement_events");

    const std::optional<HeadPose> base = o.baseline ? o.baseline : baseline_of(poses);
    if (!base) return {};
    const double last_length = last_frame_length(times_ms, frame_ms);
    const Series yaw = make_series(times_ms, poses, last_length, Angle::yaw, base->yaw);
    const Series pitch = make_series(times_ms, poses, last_length, Angle::pitch, base->pitch);
    const Series roll = make_series(times_ms, poses, last_length, Angle::roll, base->roll);

    std::vector<HeadEvent> candidates;
    // A zero swing threshold would make every wiggle a swing: it turns the kind off instead.
    if (o.nod_swing_deg > 0.0) find_oscillations(pitch, HeadEventKind::nod, o.nod_swing_deg, o, candidates);
    if (o.shake_swing_deg > 0.0) find_oscillations(yaw, HeadEventKind::shake, o.shake_swing_deg, o, candidates);
    find_holds(roll, HeadEventKind::tilt, o.tilt_deg, o, candidates);
    find_holds(yaw, HeadEventKind::turn, o.turn_deg, o, candidates);

    if (o.resolve_overlaps) return resolve(std::move(candidates), o, yaw, roll);
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const HeadEvent& a, const HeadEvent& b) { return a.start_ms < b.start_ms; });
    return candidates;
}

std::vector<HeadEvent> head_movement_events(const Track& track, const HeadEventOptions& options) {
    std::vector<double> times;
    times.reserve(track.frames.size());
    for (const auto& f : track.frames) times.push_back(f.time_ms);
    const std::vector<std::optional<HeadPose>> poses = trusted_poses(track);
    const double frame_ms = std::isfinite(track.video.fps) && track.video.fps > 0.0 ? 1000.0 / track.video.fps : 0.0;
    return head_movement_events(times, poses, frame_ms, options);
}

std::vector<Segment> head_event_segments(const std::vector<HeadEvent>& events, bool with_direction) {
    std::vector<Segment> out;
    out.reserve(events.size());
    for (const auto& e : events) {
        std::string value = to_string(e.kind);
        if (with_direction && e.direction != 0) {
            if (e.kind == HeadEventKind::turn) {
                const auto l = default_labels(Angle::yaw);
                value += " " + (e.direction > 0 ? l.positive : l.negative);
            } else if (e.kind == HeadEventKind::tilt) {
                const auto l = default_labels(Angle::roll);
                value += " " + (e.direction > 0 ? l.positive : l.negative);
            }
        }
        out.push_back({e.start_ms, e.end_ms, std::move(value)});
    }
    return out;
}

// ------------------------------------------------------------------ blinks

std::vector<Segment> blink_events(const std::vector<double>& times_ms, const std::vector<int>& states, int closed_state,
                                  const BlinkOptions& o) {
    if (times_ms.size() != states.size()) invalid("blink_events: times_ms and states differ in size");
    if (!std::isfinite(o.min_blink_ms) || !std::isfinite(o.max_blink_ms) || o.min_blink_ms < 0.0 ||
        o.min_blink_ms > o.max_blink_ms)
        invalid("blink_events: need 0 <= min_blink_ms <= max_blink_ms");
    if (closed_state < 0) invalid("blink_events: closed_state must be a state index (>= 0)");
    require_times(times_ms, "blink_events");

    const std::size_t n = states.size();
    const double last_length = last_frame_length(times_ms, o.frame_ms);
    auto frame_end = [&](std::size_t i) { return i + 1 < n ? times_ms[i + 1] : times_ms[i] + last_length; };
    std::vector<Segment> out;
    std::size_t i = 0;
    while (i < n) {
        if (states[i] != closed_state) {
            ++i;
            continue;
        }
        std::size_t j = i;
        while (j + 1 < n && states[j + 1] == closed_state) ++j;
        // Observed whole: a known, non-closed frame on both sides.
        const bool bounded = i > 0 && states[i - 1] >= 0 && j + 1 < n && states[j + 1] >= 0;
        if (bounded) {
            const double start = times_ms[i], end = frame_end(j), d = end - start;
            if (d >= o.min_blink_ms && d <= o.max_blink_ms) {
                if (!o.blink_label.empty() && end > start) out.push_back({start, end, o.blink_label});
            } else if (d > o.max_blink_ms && !o.closed_label.empty()) {
                out.push_back({start, end, o.closed_label});
            }
        }
        i = j + 1;
    }
    return out;
}

std::vector<int> eye_states_from_openness(const std::vector<std::optional<double>>& openness, const OpennessOptions& o) {
    double close_at = 0.0, open_at = 0.0;
    std::vector<int> states(openness.size(), -1);
    if (o.close_below || o.open_above) {
        if (!o.close_below || !o.open_above || !std::isfinite(*o.close_below) || !std::isfinite(*o.open_above) ||
            *o.close_below > *o.open_above)
            invalid("eye_states_from_openness: close_below and open_above go together, close_below <= open_above");
        close_at = *o.close_below;
        open_at = *o.open_above;
    } else {
        if (!std::isfinite(o.close_fraction) || !std::isfinite(o.open_fraction) || !(o.close_fraction > 0.0) ||
            o.close_fraction > o.open_fraction)
            invalid("eye_states_from_openness: need 0 < close_fraction <= open_fraction");
        std::vector<double> known;
        for (const auto& v : openness)
            if (v && std::isfinite(*v)) known.push_back(*v);
        if (known.empty()) return states;
        const double median = median_of(std::move(known));
        if (!(median > 0.0)) return states;
        close_at = o.close_fraction * median;
        open_at = o.open_fraction * median;
    }
    int state = -1;
    for (std::size_t i = 0; i < openness.size(); ++i) {
        const auto& v = openness[i];
        if (!v || !std::isfinite(*v)) {
            state = -1;
        } else if (state == -1) {
            state = *v < close_at ? 1 : 0;
        } else if (*v < close_at) {
            state = 1;
        } else if (*v > open_at) {
            state = 0;
        }
        states[i] = state;
    }
    return states;
}

std::vector<Segment> blink_events_from_openness(const std::vector<double>& times_ms,
                                                const std::vector<std::optional<double>>& openness,
                                                const OpennessOptions& openness_options, const BlinkOptions& options) {
    if (times_ms.size() != openness.size()) invalid("blink_events_from_openness: times_ms and openness differ in size");
    return blink_events(times_ms, eye_states_from_openness(openness, openness_options), 1, options);
}

}  // namespace v1
}  // namespace slface
