// Decoded video frames for the Python package's tests, which have no video decoder of their own.
//
//   slface_video_frames VIDEO [MAX_FRAMES]
//
// Decodes VIDEO with slface::VideoReader (the reader slface_analyze_video uses, so the pixels and
// time stamps are the ones the pipeline sees) and writes every frame to stdout as a binary PPM
// (P6, RGB), one after another, each header carrying "# index=N" and "# time_ms=T" comments.
// MAX_FRAMES > 0 stops after that many frames. Exit 0 on success, 1 with a message on stderr.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include <opencv2/imgproc.hpp>

#include "slface/core/video_reader.hpp"

namespace {

bool write_frame(const slface::DecodedFrame& frame, cv::Mat& rgb) {
    cv::cvtColor(frame.bgr, rgb, cv::COLOR_BGR2RGB);
    if (std::printf("P6\n# index=%lld\n# time_ms=%.17g\n%d %d\n255\n", static_cast<long long>(frame.index),
                    frame.time_ms, rgb.cols, rgb.rows) < 0)
        return false;
    const size_t row = static_cast<size_t>(rgb.cols) * 3;
    for (int y = 0; y < rgb.rows; ++y)
        if (std::fwrite(rgb.ptr(y), 1, row, stdout) != row) return false;
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || argc > 3) {
        std::cerr << "usage: slface_video_frames VIDEO [MAX_FRAMES]\n";
        return 1;
    }
    try {
        const long long max_frames = argc == 3 ? std::stoll(argv[2]) : 0;
        slface::VideoReader reader(argv[1], true, max_frames);
        slface::DecodedFrame frame;
        cv::Mat rgb;
        while (reader.read(frame)) {
            if (!write_frame(frame, rgb)) {
                std::cerr << "slface_video_frames: cannot write to stdout\n";
                return 1;
            }
        }
        return std::fflush(stdout) == 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::cerr << "slface_video_frames: " << e.what() << "\n";
        return 1;
    }
}
