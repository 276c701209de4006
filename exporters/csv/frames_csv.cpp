#include "slface/io/csv.hpp"

#include <charconv>
#include <cmath>
#include <string>

#include "core/atomic_file.hpp"
#include "core/csv_text.hpp"

namespace slface {
inline namespace v1 {
namespace {

// std::to_chars, not printf: the decimal point stays "." even when the host program set a
// locale that writes ",", which would break every CSV reader.
std::string fixed(double v, int decimals) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    std::string s(buf, r.ptr);
    // "-0.00" says nothing a reader could use and diffs badly against "0.00".
    if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
    return s;
}

std::string time_cell(double ms) {
    if (!std::isfinite(ms)) return "";
    std::string s = fixed(ms, 3);
    if (s.find('.') != std::string::npos) {
        s.erase(s.find_last_not_of('0') + 1);
        if (s.back() == '.') s.pop_back();
    }
    return s;
}

std::string angle_cell(double deg) { return std::isfinite(deg) ? fixed(deg, 2) : std::string(); }

const char* source_name(TrackSource source) {
    switch (source) {
        case TrackSource::none: return "";
        case TrackSource::detected: return "detected";
        case TrackSource::tracked: return "tracked";
        case TrackSource::held: return "held";
        case TrackSource::profile: return "profile";
    }
    return "";
}

// face_source, pose_confidence, vis_mouth .. vis_face: each cell after a ','.
void append_confidence_cells(std::string& row, const TrackFrame& f) {
    row += ',';
    row += source_name(f.face_source);
    row += ',';
    if (f.pose && std::isfinite(f.pose_confidence)) row += fixed(f.pose_confidence, 3);
    for (int r = 0; r < face_region_count; ++r) {
        row += ',';
        if (f.visibility) row += fixed(double((*f.visibility)[std::size_t(r)].visible), 3);
    }
}

// The value of the segment that covers each frame's time ([start, end)), in one pass over
// segments ordered by start and not overlapping; "" where none does.
class SegmentCursor {
public:
    explicit SegmentCursor(std::vector<Segment> segments) : segments_(std::move(segments)) {}
    const std::string& at(double time_ms) {
        while (next_ < segments_.size() && segments_[next_].end_ms <= time_ms) ++next_;
        if (next_ < segments_.size() && segments_[next_].start_ms <= time_ms) return segments_[next_].value;
        return none_;
    }

private:
    std::vector<Segment> segments_;
    std::size_t next_ = 0;
    std::string none_;
};

}  // namespace

void write_frames_csv(const Track& track, const std::string& path, bool overwrite) {
    detail::AtomicFileWriter out(path, overwrite);
    out.write("frame,time_ms,face,yaw,pitch,roll,eyebrow,eye,mouth_v,mouth_h,head_movement,blink,face_source,pose_confidence,"
              "vis_mouth,vis_left_eye,vis_right_eye,vis_left_brow,vis_right_brow,vis_face,occlusion\n");
    SegmentCursor head(head_event_segments(track.head_events, true));
    SegmentCursor blink(track.blinks);
    SegmentCursor occlusion(track.occlusions);
    std::string row;
    for (const TrackFrame& f : track.frames) {
        row.clear();
        row += std::to_string(f.index);
        row += ',';
        row += time_cell(f.time_ms);
        row += ',';
        const bool face = f.box.has_value() || f.pose.has_value() || f.smoothed.has_value();
        // The Track keeps only the signer, who is face 0 of the frame as `slface pose` counts.
        if (face) row += '0';
        row += ',';
        if (f.smoothed) {
            row += angle_cell(f.smoothed->yaw);
            row += ',';
            row += angle_cell(f.smoothed->pitch);
            row += ',';
            row += angle_cell(f.smoothed->roll);
        } else {
            row += ",,";
        }
        // eyebrow, eye, mouth_v, mouth_h: the state names, empty where unknown or not estimated.
        for (int e = 0; e < facial_element_count; ++e) {
            row += ',';
            const auto& labels = track.state_labels[std::size_t(e)];
            const StatePrediction& p = f.states[std::size_t(e)];
            if (labels && p.known()) row += detail::csv_field(state_name(FacialElement(e), *labels, p.state));
        }
        row += ',';
        row += detail::csv_field(head.at(f.time_ms));
        row += ',';
        row += detail::csv_field(blink.at(f.time_ms));
        append_confidence_cells(row, f);
        row += ',';
        row += detail::csv_field(occlusion.at(f.time_ms));
        row += '\n';
        out.write(row);
    }
    out.commit();
}

}  // namespace v1
}  // namespace slface
