// The overlay video: the analysis drawn on the frames it came from.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "slface/ensemble/landmark_ensemble.hpp"
#include "slface/views/track_views.hpp"
#include "slface/core/video_reader.hpp"

namespace slface {
inline namespace v1 {
namespace {

void put_text(cv::Mat& img, const std::string& text, int line, double scale) {
    const cv::Point at(6, int(8 + 16 * scale * (line + 1)));
    cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

// The box's colour (BGR) and label by how the tracker found it.
struct BoxStyle {
    cv::Scalar colour;
    const char* label;
};
BoxStyle box_style(TrackSource source) {
    switch (source) {
        case TrackSource::tracked: return {cv::Scalar(0, 220, 220), nullptr};    // yellow
        case TrackSource::held: return {cv::Scalar(0, 140, 255), "held"};        // orange
        case TrackSource::profile: return {cv::Scalar(255, 0, 255), "profile"};  // magenta
        case TrackSource::detected:
        case TrackSource::none: break;
    }
    return {cv::Scalar(0, 200, 0), nullptr};  // green
}

// The first and last of dlib's 68 points outlining each FaceRegion but the face (mouth 48..67,
// image-left eye 36..41, image-right eye 42..47, image-left brow 17..21, image-right brow 22..26).
constexpr int region_points[face_region_count - 1][2] = {{48, 67}, {36, 41}, {42, 47}, {17, 21}, {22, 26}};

// Each covered region outlined in red with "covered" beside it; a covered face: its box.
void draw_covered(cv::Mat& img, const TrackFrame& f, double scale) {
    if (!f.visibility) return;
    const cv::Scalar red(0, 0, 255);
    const int thick = std::max(2, int(scale + 0.5));
    const double font = 0.4 * scale;
    const int text_width = cv::getTextSize("covered", cv::FONT_HERSHEY_SIMPLEX, font, 1, nullptr).width;
    auto label = [&](const cv::Point& at) { cv::putText(img, "covered", at, cv::FONT_HERSHEY_SIMPLEX, font, red, 1, cv::LINE_AA); };
    if ((*f.visibility)[std::size_t(FaceRegion::face)].covered() && f.box) {
        const cv::Rect r(int(f.box->x), int(f.box->y), int(f.box->width), int(f.box->height));
        cv::rectangle(img, r, red, thick, cv::LINE_AA);
        label(cv::Point(r.x, r.y + r.height + int(14 * scale)));
    }
    if (!f.shape) return;
    for (int region = 0; region < face_region_count - 1; ++region) {
        if (!(*f.visibility)[std::size_t(region)].covered()) continue;
        std::vector<cv::Point> points, hull;
        for (int k = region_points[region][0]; k <= region_points[region][1]; ++k)
            points.emplace_back(int((*f.shape)[std::size_t(k)].x), int((*f.shape)[std::size_t(k)].y));
        cv::convexHull(points, hull);
        cv::polylines(img, hull, true, red, thick, cv::LINE_AA);
        // Beside the region, away from the face's middle: below the mouth, outside an eye or a brow.
        const cv::Rect around = cv::boundingRect(hull);
        const int middle = around.y + around.height / 2 + int(4 * scale);
        if (region == int(FaceRegion::mouth))
            label(cv::Point(around.x + around.width / 2 - text_width / 2, around.y + around.height + int(14 * scale)));
        else if (region == int(FaceRegion::left_eye) || region == int(FaceRegion::left_brow))
            label(cv::Point(around.x - text_width - 3, middle));
        else
            label(cv::Point(around.x + around.width + 3, middle));
    }
}

void draw_frame(cv::Mat& img, const Track& track, const TrackFrame& f, const OverlayOptions& o) {
    const double scale = std::max(1.0, img.cols / 480.0);
    if (o.box && f.box) {
        const BoxStyle style = box_style(f.face_source);
        const cv::Rect r(int(f.box->x), int(f.box->y), int(f.box->width), int(f.box->height));
        cv::rectangle(img, r, style.colour, style.label ? 2 : 1, cv::LINE_AA);
        if (style.label)
            cv::putText(img, style.label, cv::Point(r.x, r.y - 4), cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, style.colour, 1,
                        cv::LINE_AA);
    }
    if (o.landmarks && f.extended) draw_landmarks(img, *f.extended);
    if (o.occlusion) draw_covered(img, f, scale);
    if (!o.states) return;
    int line = 0;
    if (f.smoothed) {
        char buf[128];
        std::snprintf(buf, sizeof buf, "yaw %+.0f  pitch %+.0f  roll %+.0f%s", f.smoothed->yaw, f.smoothed->pitch,
                      f.smoothed->roll, f.pose && f.pose_confidence < pose_trusted ? "  (pose flagged)" : "");
        put_text(img, buf, line++, scale);
    } else {
        put_text(img, "no face", line++, scale);
    }
    for (int e = 0; e < facial_element_count; ++e) {
        const auto& labels = track.state_labels[std::size_t(e)];
        if (!labels) continue;
        const StatePrediction& p = f.states[std::size_t(e)];
        put_text(img, std::string(element_name(FacialElement(e))) + ": " +
                          (p.known() ? state_name(FacialElement(e), *labels, p.state) : "unknown"),
                 line++, scale);
    }
}

}  // namespace

void write_overlay_video(const std::string& video, const Track& track, const std::string& out_path,
                         const OverlayOptions& options, bool overwrite) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!overwrite && fs::exists(out_path, ec))
        throw Error(ErrorCode::exists, out_path + ": file exists (use --force to overwrite)");
    const fs::path target = fs::absolute(out_path);
    if (!fs::is_directory(target.parent_path(), ec))
        throw Error(ErrorCode::io, out_path + ": folder " + target.parent_path().string() + " does not exist");
    VideoReader reader(video, false);
    const VideoInfo info = reader.info();
    const fs::path temp = target.parent_path() /
                          ("." + target.stem().string() + ".slface-tmp-" + std::to_string(::getpid()) + target.extension().string());
    struct Cleanup {
        fs::path p;
        bool armed = true;
        ~Cleanup() {
            std::error_code e;
            if (armed) fs::remove(p, e);
        }
    } cleanup{temp};
    cv::VideoWriter writer;
    const double fps = info.fps > 0 ? info.fps : 25.0;
    if (!writer.open(temp.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(info.width, info.height)))
        throw Error(ErrorCode::io, out_path + ": cannot open a video encoder for this file type");
    DecodedFrame frame;
    std::size_t i = 0;
    while (reader.read(frame)) {
        cv::Mat img = frame.bgr.clone();
        if (i < track.frames.size()) draw_frame(img, track, track.frames[i], options);
        writer.write(img);
        ++i;
    }
    writer.release();
    if (i == 0) throw Error(ErrorCode::decode, video + ": no frame could be decoded");
    if (!overwrite) {
        // link() fails when the target exists: never replaces a file that appeared meanwhile.
        if (::link(temp.c_str(), target.c_str()) != 0)
            throw Error(errno == EEXIST ? ErrorCode::exists : ErrorCode::io, out_path + ": cannot move the video into place");
    } else {
        fs::rename(temp, target, ec);
        if (ec) throw Error(ErrorCode::io, out_path + ": " + ec.message());
        cleanup.armed = false;
    }
}

}  // namespace v1
}  // namespace slface
