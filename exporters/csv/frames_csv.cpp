#include "slface/io/csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/csv_text.hpp"

namespace slface {
inline namespace v1 {
namespace {

using Sink = std::function<void(const std::string&)>;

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

// The columns of the slface format after frame, time_ms and face.
const char* const slface_columns[] = {"yaw", "pitch", "roll", "eyebrow", "eye", "mouth_v", "mouth_h", "head_movement",
                                      "blink", "face_source", "pose_confidence", "vis_mouth", "vis_left_eye",
                                      "vis_right_eye", "vis_left_brow", "vis_right_brow", "vis_face", "occlusion"};

// One frame's cells of slface_columns, in order, each a CSV field ("" where the frame has none).
class SlfaceCells {
public:
    explicit SlfaceCells(const Track& track)
        : track_(track), head_(head_event_segments(track.head_events, true)), blink_(track.blinks),
          occlusion_(track.occlusions) {}

    void of(const TrackFrame& f, std::vector<std::string>& cells) {
        cells.clear();
        for (double deg : {f.smoothed ? f.smoothed->yaw : NAN, f.smoothed ? f.smoothed->pitch : NAN,
                           f.smoothed ? f.smoothed->roll : NAN})
            cells.push_back(angle_cell(deg));
        // eyebrow, eye, mouth_v, mouth_h: the state names, empty where unknown or not estimated.
        for (int e = 0; e < facial_element_count; ++e) {
            const auto& labels = track_.state_labels[std::size_t(e)];
            const StatePrediction& p = f.states[std::size_t(e)];
            cells.push_back(labels && p.known() ? detail::csv_field(state_name(FacialElement(e), *labels, p.state)) : "");
        }
        cells.push_back(detail::csv_field(head_.at(f.time_ms)));
        cells.push_back(detail::csv_field(blink_.at(f.time_ms)));
        cells.push_back(source_name(f.face_source));
        cells.push_back(f.pose && std::isfinite(f.pose_confidence) ? fixed(f.pose_confidence, 3) : "");
        for (int r = 0; r < face_region_count; ++r)
            cells.push_back(f.visibility ? fixed(double((*f.visibility)[std::size_t(r)].visible), 3) : "");
        cells.push_back(detail::csv_field(occlusion_.at(f.time_ms)));
    }

private:
    const Track& track_;
    SegmentCursor head_, blink_, occlusion_;
};

void append_joined(std::string& row, const std::vector<std::string>& cells, const char* separator) {
    for (const auto& c : cells) {
        row += separator;
        row += c;
    }
}

void slface_rows(const Track& track, const Sink& out) {
    std::string header = "frame,time_ms,face";
    for (const char* c : slface_columns) header += std::string(",") + c;
    out(header + "\n");
    SlfaceCells cells_of(track);
    std::vector<std::string> cells;
    std::string row;
    for (const TrackFrame& f : track.frames) {
        row = std::to_string(f.index) + ',' + time_cell(f.time_ms) + ',';
        // The Track keeps only the signer, who is face 0 of the frame as `slface pose` counts.
        if (f.box.has_value() || f.pose.has_value() || f.smoothed.has_value()) row += '0';
        cells_of.of(f, cells);
        append_joined(row, cells, ",");
        row += '\n';
        out(row);
    }
}

// ---- OpenFace 2.2 (FeatureExtraction -pose -2Dfp), see csv.hpp

constexpr double deg = M_PI / 180.0;

// Writes v as OpenFace's recorder does: fixed, `decimals` after the point.
std::string of_number(double v, int decimals) { return std::isfinite(v) ? fixed(v, decimals) : fixed(0.0, decimals); }

void openface_header(const Sink& out) {
    std::string h = "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz";
    for (const char axis : {'x', 'y'})
        for (int i = 0; i < shape_point_count; ++i) h += std::string(", ") + axis + "_" + std::to_string(i);
    for (const char* c : slface_columns) h += std::string(", ") + c;
    out(h + "\n");
}

void openface_rows(const Track& track, const Sink& out) {
    openface_header(out);
    SlfaceCells cells_of(track);
    std::vector<std::string> cells;
    std::string row;
    for (const TrackFrame& f : track.frames) {
        const bool face = f.box.has_value() || f.pose.has_value() || f.smoothed.has_value();
        const bool success = f.shape.has_value();
        row = std::to_string(f.index + 1) + ", 0, " + of_number(f.time_ms / 1000.0, 3) + ", " +
              of_number(face && f.pose ? std::clamp(f.pose_confidence, 0.0, 1.0) : 0.0, 2) + ", " + (success ? "1" : "0");
        // pose_Tx, pose_Ty, pose_Tz (mm): not estimated, 0 as OpenFace writes without a pose.
        row += ", 0.0, 0.0, 0.0";
        const std::array<double, 3> r = f.smoothed ? openface_rotation(*f.smoothed) : std::array<double, 3>{0, 0, 0};
        for (double v : r) row += ", " + of_number(v, 3);
        for (int axis = 0; axis < 2; ++axis)
            for (int i = 0; i < shape_point_count; ++i) {
                const Point2 p = success ? (*f.shape)[std::size_t(i)] : Point2{};
                row += ", " + of_number(axis == 0 ? p.x : p.y, 1);
            }
        cells_of.of(f, cells);
        append_joined(row, cells, ", ");
        row += '\n';
        out(row);
    }
}

void write_rows(const Track& track, CsvFormat format, const Sink& out) {
    if (format == CsvFormat::openface)
        openface_rows(track, out);
    else
        slface_rows(track, out);
}

}  // namespace

std::array<double, 3> openface_rotation(const HeadPose& pose) {
    const double yaw = pose.yaw * deg, pitch = pose.pitch * deg;
    // The face's forward direction in OpenCV's camera frame (x right, y down, z away from the
    // camera), from slface's yaw and pitch (HeadPose).
    const double fx = std::cos(pitch) * std::sin(yaw), fy = -std::sin(pitch), fz = -std::cos(pitch) * std::cos(yaw);
    // OpenFace's R = Rx(a) Ry(b) Rz(c) (Utilities::Euler2RotationMatrix) turns the model's
    // forward direction (0, 0, -1) into (-sin b, cos b sin a, -cos a cos b).
    const double b = std::asin(std::clamp(-fx, -1.0, 1.0));
    const double a = std::atan2(fy, -fz);
    return {a, b, -pose.roll * deg};
}

const char* csv_format_name(CsvFormat format) { return format == CsvFormat::openface ? "openface" : "slface"; }

std::optional<CsvFormat> parse_csv_format(const std::string& name) {
    if (name == "slface") return CsvFormat::slface;
    if (name == "openface") return CsvFormat::openface;
    return std::nullopt;
}

void write_frames_csv(const Track& track, const std::string& path, bool overwrite) {
    write_frames_csv(track, path, CsvFormat::slface, overwrite);
}

void write_frames_csv(const Track& track, const std::string& path, CsvFormat format, bool overwrite) {
    detail::AtomicFileWriter out(path, overwrite);
    write_rows(track, format, [&](const std::string& text) { out.write(text); });
    out.commit();
}

void write_frames_csv(const Track& track, std::ostream& out, CsvFormat format) {
    write_rows(track, format, [&](const std::string& text) { out.write(text.data(), std::streamsize(text.size())); });
    out.flush();
    if (!out) throw Error(ErrorCode::io, "could not write the per-frame CSV to the stream");
}

}  // namespace v1
}  // namespace slface
