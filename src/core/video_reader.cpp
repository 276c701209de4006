#include "slface/core/video_reader.hpp"

#include "video_decoder.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <opencv2/imgproc.hpp>

namespace slface {
inline namespace v1 {

namespace {

void require_readable_file(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(ErrorCode::io, path + ": no such file");
    if (!std::filesystem::is_regular_file(path, ec)) throw Error(ErrorCode::io, path + ": not a regular file");
    if (!std::ifstream(path, std::ios::binary)) throw Error(ErrorCode::io, path + ": cannot be read");
    if (std::filesystem::file_size(path, ec) == 0) throw Error(ErrorCode::decode, path + ": empty file");
}

// Opens `path` into `decoder` (with `threads` decoder threads, 0: automatic for the frame
// size) and fills `info`.
void open_video(const std::string& path, VideoInfo& info, detail::VideoDecoder& decoder, int threads) {
    require_readable_file(path);
    if (!decoder.open(path, threads)) throw Error(ErrorCode::decode, path + ": not a video that can be decoded");
    const auto& p = decoder.properties();
    info.width = p.width;
    info.height = p.height;
    info.fps = p.fps;
    info.path = path;
    info.frame_count = p.frame_count;
    info.container_frames = info.frame_count;
    if (info.width <= 0 || info.height <= 0) throw Error(ErrorCode::decode, path + ": no video stream");
    // By the container's frame size, before a single frame is decoded.
    check_pixel_limit(path, info.width, info.height);
}

constexpr std::size_t queue_capacity = 6;

}  // namespace

std::int64_t ended_early_tolerance(std::int64_t container_frames) {
    return std::max<std::int64_t>(3, (container_frames * 5 + 99) / 100);
}

struct VideoReader::Impl {
    VideoInfo info;
    detail::VideoDecoder decoder;
    std::int64_t max_frames = 0;
    std::int64_t decoded = 0;
    double last_time = -1.0;

    // Prefetching: the decoder thread fills `queue`; `done` once it has reached the end.
    bool prefetch = false;
    std::thread worker;
    std::mutex mutex;
    std::condition_variable changed;
    std::deque<DecodedFrame> queue;
    bool done = false, stopping = false;
    std::exception_ptr failure;

    // At the end of the video: did it stop well before the container's count?
    void at_end() {
        info.ended_early = !stopped_at_max && (damaged || (info.container_frames > 0 &&
                                                           info.container_frames - decoded >
                                                               ended_early_tolerance(info.container_frames)));
    }

    std::int64_t handed_out = 0;
    bool stopped_at_max = false;
    bool damaged = false;  // a frame could not be decoded: the rest of the file is lost

    bool decode_one(DecodedFrame& out) {
        if (max_frames > 0 && decoded >= max_frames) {
            stopped_at_max = true;
            return false;
        }
        cv::Mat frame;
        double pos = -1.0;
        try {
            if (!decoder.read(frame, pos) || frame.empty()) {
                damaged = decoder.damaged();
                return false;
            }
        } catch (const cv::Exception&) {
            // A frame OpenCV cannot turn or copy (its memory): the decodable part ends here.
            damaged = true;
            return false;
        }
        // A stream may change its frame size on the way; each frame is checked as decoded.
        check_pixel_limit(info.path, frame.cols, frame.rows);
        out.index = decoded++;
        const double step = info.fps > 0 ? 1000.0 / info.fps : 40.0;
        // Trust the container's time stamps while they ascend; invent them from the frame rate
        // where the container has none.
        out.time_ms = (pos >= 0 && pos > last_time) ? pos : (last_time < 0 ? 0.0 : last_time + step);
        last_time = out.time_ms;
        out.bgr = frame;
        cv::cvtColor(frame, out.gray, cv::COLOR_BGR2GRAY);
        return true;
    }

    void run_worker() {
        try {
            for (;;) {
                DecodedFrame f;
                const bool got = decode_one(f);
                std::unique_lock<std::mutex> lock(mutex);
                if (!got) break;
                changed.wait(lock, [&] { return stopping || queue.size() < queue_capacity; });
                if (stopping) break;
                queue.push_back(std::move(f));
                changed.notify_all();
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(mutex);
            failure = std::current_exception();
        }
        std::lock_guard<std::mutex> lock(mutex);
        done = true;
        changed.notify_all();
    }
};

VideoReader::VideoReader(const std::string& path, bool prefetch, std::int64_t max_frames)
    : VideoReader(path, prefetch, max_frames, 0) {}

VideoReader::VideoReader(const std::string& path, bool prefetch, std::int64_t max_frames, int decoder_threads)
    : impl_(std::make_unique<Impl>()) {
    if (decoder_threads < 0) throw Error(ErrorCode::invalid_argument, "decoder threads must be 0 (automatic) or more");
    open_video(path, impl_->info, impl_->decoder, decoder_threads);
    impl_->max_frames = max_frames;
    if (max_frames > 0 && (impl_->info.frame_count == 0 || impl_->info.frame_count > max_frames))
        impl_->info.frame_count = max_frames;
    impl_->prefetch = prefetch;
    if (prefetch) impl_->worker = std::thread([this] { impl_->run_worker(); });
}

VideoReader::~VideoReader() {
    if (impl_->worker.joinable()) {
        {
            std::lock_guard<std::mutex> lock(impl_->mutex);
            impl_->stopping = true;
        }
        impl_->changed.notify_all();
        impl_->worker.join();
    }
}

const VideoInfo& VideoReader::info() const { return impl_->info; }

bool VideoReader::read(DecodedFrame& out) {
    if (!impl_->prefetch) {
        if (!impl_->decode_one(out)) {
            impl_->at_end();
            return false;
        }
        ++impl_->handed_out;
        return true;
    }
    std::unique_lock<std::mutex> lock(impl_->mutex);
    impl_->changed.wait(lock, [&] { return !impl_->queue.empty() || impl_->done; });
    if (impl_->queue.empty()) {
        if (impl_->failure) std::rethrow_exception(impl_->failure);
        impl_->at_end();  // the worker has finished: `decoded` is final
        return false;
    }
    out = std::move(impl_->queue.front());
    impl_->queue.pop_front();
    impl_->changed.notify_all();
    ++impl_->handed_out;
    return true;
}

std::int64_t VideoReader::frames_read() const { return impl_->handed_out; }

int VideoReader::decoder_threads() const { return impl_->decoder.threads(); }

VideoInfo probe_video(const std::string& path) {
    VideoInfo info;
    detail::VideoDecoder decoder;
    open_video(path, info, decoder, 1);
    return info;
}

}  // namespace v1
}  // namespace slface
