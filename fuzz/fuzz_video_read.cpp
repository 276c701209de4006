// fuzz_video_read: the input bytes as a small container file, opened with slface::VideoReader
// (OpenCV's FFmpeg back end) and read for up to 30 frames, with and without the prefetching
// thread (chosen by the input's last byte, so that both paths run on every seed). Refusing the
// file with an slface::Error is fine; a crash, another exception, a sanitizer report, a timeout,
// unbounded memory, or a frame that breaks the reader's promises (8-bit BGR and grey of the
// container's size, ascending indices and times) is a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "fuzz_support.hpp"
#include "slface/core/video_reader.hpp"

namespace {
constexpr std::int64_t max_frames = 30;
}

void slface_fuzz::fuzz_video_read_one(const unsigned char* data, std::size_t size) {
    if (size == 0) return;
    const bool prefetch = (data[size - 1] & 1) != 0;
    const std::string path = slface_fuzz::write_input("input.video", data, size);
    slface_fuzz::expect_only_slface_errors("VideoReader", [&] {
        slface::VideoReader reader(path, prefetch, max_frames);
        slface::DecodedFrame frame;
        std::int64_t n = 0;
        double last_time = -1.0;
        while (reader.read(frame)) {
            if (frame.index != n) slface_fuzz::fuzz_fail("frame index " + std::to_string(frame.index) + ", expected " + std::to_string(n));
            if (!(frame.time_ms > last_time) || !std::isfinite(frame.time_ms))
                slface_fuzz::fuzz_fail("frame " + std::to_string(n) + " time " + std::to_string(frame.time_ms) +
                                       " does not ascend past " + std::to_string(last_time));
            if (frame.bgr.type() != CV_8UC3 || frame.gray.type() != CV_8UC1 || frame.bgr.size() != frame.gray.size() ||
                frame.bgr.empty())
                slface_fuzz::fuzz_fail("frame " + std::to_string(n) + " is not 8-bit BGR + grey of one size");
            last_time = frame.time_ms;
            if (++n > max_frames) slface_fuzz::fuzz_fail("more frames than max_frames");
        }
    });
}

SLFACE_FUZZ_TARGET(fuzz_video_read)
