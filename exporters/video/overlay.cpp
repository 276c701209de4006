// The overlay video: the analysis drawn on the frames it came from.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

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

void draw_frame(cv::Mat& img, const Track& track, const TrackFrame& f, const OverlayOptions& o) {
    const double scale = std::max(1.0, img.cols / 480.0);
    if (o.box && f.box)
        cv::rectangle(img, cv::Rect(int(f.box->x), int(f.box->y), int(f.box->width), int(f.box->height)),
                      cv::Scalar(0, 200, 0), 1, cv::LINE_AA);
    if (o.landmarks && f.extended) draw_landmarks(img, *f.extended);
    if (!o.states) return;
    int line = 0;
    if (f.smoothed) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "yaw %+.0f  pitch %+.0f  roll %+.0f", f.smoothed->yaw, f.smoothed->pitch,
                      f.smoothed->roll);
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
