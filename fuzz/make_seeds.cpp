// Writes the binary seed files of fuzz/corpus from the sample media (scripts/fetch-media.sh):
//   make_seeds MEDIA_DIR CORPUS_DIR
// fuzz_video_read: the first frames of franck.mp4, scaled down, as MJPG AVI and mp4v MP4 (each
// under 100 KB); fuzz_capi_image: a face photo cropped to 128 x 128 in each pixel format, behind
// the 21-byte parameter header fuzz_capi_image.c reads (mode 0: small sizes).
// Built with the fuzzers (SLFACE_BUILD_FUZZERS=ON); the seeds it wrote are in the repository, so
// it is needed only to remake them.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace {

bool write_clip(const std::string& in, const std::string& out, int fourcc, cv::Size size, int frames) {
    cv::VideoCapture cap(in, cv::CAP_FFMPEG);
    if (!cap.isOpened()) return false;
    cv::VideoWriter writer(out, cv::CAP_FFMPEG, fourcc, 25.0, size);
    if (!writer.isOpened()) return false;
    cv::Mat frame, small;
    for (int i = 0; i < frames && cap.read(frame); ++i) {
        cv::resize(frame, small, size, 0, 0, cv::INTER_AREA);
        writer.write(small);
    }
    return true;
}

void write_image_seed(const std::string& out, const cv::Mat& bgr, int format) {
    cv::Mat pixels;
    switch (format) {
    case 0: cv::cvtColor(bgr, pixels, cv::COLOR_BGR2GRAY); break;
    case 1: cv::cvtColor(bgr, pixels, cv::COLOR_BGR2RGB); break;
    case 2: pixels = bgr.clone(); break;
    case 3: cv::cvtColor(bgr, pixels, cv::COLOR_BGR2RGBA); break;
    case 4: cv::cvtColor(bgr, pixels, cv::COLOR_BGR2BGRA); break;
    }
    std::vector<unsigned char> header(21, 0);
    header[0] = 0;                                        // mode 0: small sizes
    header[1] = static_cast<unsigned char>(bgr.cols - 1);  // width - 1
    header[2] = static_cast<unsigned char>(bgr.rows - 1);  // height - 1
    header[3] = 0;                                        // no row padding
    header[4] = static_cast<unsigned char>(format);
    std::ofstream f(out, std::ios::binary);
    f.write(reinterpret_cast<const char*>(header.data()), static_cast<std::streamsize>(header.size()));
    for (int y = 0; y < pixels.rows; ++y)
        f.write(reinterpret_cast<const char*>(pixels.ptr(y)), static_cast<std::streamsize>(pixels.cols * pixels.elemSize()));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: make_seeds MEDIA_DIR CORPUS_DIR\n");
        return 2;
    }
    const std::string media = argv[1], corpus = argv[2];
    const std::string video = media + "/franck.mp4", vdir = corpus + "/fuzz_video_read/";
    bool ok = write_clip(video, vdir + "franck_mjpg.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), {96, 72}, 8) &&
              write_clip(video, vdir + "franck_mp4v.mp4", cv::VideoWriter::fourcc('m', 'p', '4', 'v'), {160, 120}, 12) &&
              write_clip(video, vdir + "franck_tiny.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), {32, 24}, 3) &&
              write_clip(video, vdir + "franck_tiny.mp4", cv::VideoWriter::fourcc('m', 'p', '4', 'v'), {32, 24}, 3);
    if (!ok) {
        std::fprintf(stderr, "make_seeds: cannot make the video seeds from %s\n", video.c_str());
        return 1;
    }
    const cv::Mat photo = cv::imread(media + "/audrey_crop.jpg");
    if (photo.empty()) {
        std::fprintf(stderr, "make_seeds: cannot read %s/audrey_crop.jpg\n", media.c_str());
        return 1;
    }
    cv::Mat face;
    cv::resize(photo, face, {128, 128}, 0, 0, cv::INTER_AREA);
    const char* names[] = {"gray8", "rgb24", "bgr24", "rgba32", "bgra32"};
    for (int format = 0; format < 5; ++format)
        write_image_seed(corpus + "/fuzz_capi_image/face_" + names[format] + ".bin", face, format);
    cv::Mat tiny;
    cv::resize(photo, tiny, {16, 16}, 0, 0, cv::INTER_AREA);
    write_image_seed(corpus + "/fuzz_capi_image/tiny_bgr24.bin", tiny, 2);
    return 0;
}
