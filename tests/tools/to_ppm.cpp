// Test fixtures for the C ABI's tests, which have no image or video library of their own.
//
//   slface_to_ppm IMAGE OUT.ppm|OUT.pgm        decode IMAGE with OpenCV and write it as binary
//                                              PPM (P6, RGB) or PGM (P5, grey)
//   slface_to_ppm --clip VIDEO OUT FRAMES [START]  copy FRAMES frames of VIDEO, from frame
//                                              START (default 0), to OUT (MPEG-4 Part 2 in
//                                              .mp4, MJPEG in .avi) at the same size and rate
//   slface_to_ppm --frames VIDEO OUT.ppm FRAMES  the first FRAMES frames of VIDEO as OpenCV decodes
//                                              them (cv::VideoCapture, CAP_FFMPEG), one binary
//                                              PPM image after the other in OUT.ppm (netpbm's
//                                              multi-image form), and OUT.ppm.times: the frame
//                                              rate on the first line, then each frame's time in
//                                              ms as slface::VideoReader takes it
//
// Exit 0 on success, 1 with a message on stderr otherwise. Outputs are written to a temporary
// name and renamed, so a failed run leaves nothing half-written; OUT's folder is created.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace fs = std::filesystem;

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The temporary output beside `out` (same extension: FFmpeg picks the container from it). Creates
// `out`'s folder when it is missing.
std::string temporary_name(const std::string& out) {
    const fs::path p(out);
    if (!p.parent_path().empty()) fs::create_directories(p.parent_path());
    return (p.parent_path() / (".tmp-" + p.stem().string() + p.extension().string())).string();
}

int to_ppm(const std::string& in, const std::string& out) {
    const bool grey = ends_with(out, ".pgm");
    cv::Mat image = cv::imread(in, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    if (image.empty()) {
        std::cerr << "slface_to_ppm: cannot read image " << in << "\n";
        return 1;
    }
    if (!grey) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
    const std::string tmp = temporary_name(out);
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) {
        std::cerr << "slface_to_ppm: cannot write " << tmp << "\n";
        return 1;
    }
    std::fprintf(f, "%s\n%d %d\n255\n", grey ? "P5" : "P6", image.cols, image.rows);
    const size_t row = static_cast<size_t>(image.cols) * image.channels();
    bool ok = true;
    for (int y = 0; y < image.rows && ok; ++y) ok = std::fwrite(image.ptr(y), 1, row, f) == row;
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) {
        std::remove(tmp.c_str());
        std::cerr << "slface_to_ppm: cannot write " << tmp << "\n";
        return 1;
    }
    fs::rename(tmp, out);
    return 0;
}

int clip(const std::string& in, const std::string& out, int frames, int start = 0) {
    cv::VideoCapture capture(in);
    if (!capture.isOpened()) {
        std::cerr << "slface_to_ppm: cannot open video " << in << "\n";
        return 1;
    }
    const int width = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_WIDTH));
    const int height = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_HEIGHT));
    double fps = capture.get(cv::CAP_PROP_FPS);
    if (!(fps > 0)) fps = 25.0;
    const int fourcc = ends_with(out, ".avi") ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                              : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    const std::string tmp = temporary_name(out);
    cv::VideoWriter writer(tmp, cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height));
    if (!writer.isOpened()) {
        std::cerr << "slface_to_ppm: cannot write video " << tmp << "\n";
        return 1;
    }
    cv::Mat frame;
    for (int skipped = 0; skipped < start; ++skipped)
        if (!capture.read(frame)) break;
    int written = 0;
    while (written < frames && capture.read(frame)) {
        writer.write(frame);
        ++written;
    }
    writer.release();
    if (written < frames) {
        std::remove(tmp.c_str());
        std::cerr << "slface_to_ppm: " << in << " has only " << written << " frames\n";
        return 1;
    }
    fs::rename(tmp, out);
    return 0;
}

// The frames as slface::VideoReader reads them: CAP_PROP_POS_MSEC while it ascends, else the
// previous time + 1000 / fps.
int frames(const std::string& in, const std::string& out, int count) {
    cv::VideoCapture capture(in, cv::CAP_FFMPEG);
    if (!capture.isOpened()) {
        std::cerr << "slface_to_ppm: cannot open video " << in << "\n";
        return 1;
    }
    const double fps = capture.get(cv::CAP_PROP_FPS);
    const double step = fps > 0 ? 1000.0 / fps : 40.0;
    const std::string tmp = temporary_name(out), tmp_times = temporary_name(out + ".times");
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    std::FILE* t = std::fopen(tmp_times.c_str(), "w");
    bool ok = f && t;
    if (t) std::fprintf(t, "%.17g\n", fps);
    cv::Mat frame, rgb;
    double last = -1.0;
    int written = 0;
    while (ok && written < count && capture.read(frame)) {
        const double pos = capture.get(cv::CAP_PROP_POS_MSEC);
        last = (pos >= 0 && pos > last) ? pos : (last < 0 ? 0.0 : last + step);
        cv::cvtColor(frame, rgb, cv::COLOR_BGR2RGB);
        std::fprintf(f, "P6\n%d %d\n255\n", rgb.cols, rgb.rows);
        const size_t row = static_cast<size_t>(rgb.cols) * 3;
        for (int y = 0; y < rgb.rows && ok; ++y) ok = std::fwrite(rgb.ptr(y), 1, row, f) == row;
        std::fprintf(t, "%.17g\n", last);
        ++written;
    }
    if (f) ok = (std::fclose(f) == 0) && ok;
    if (t) ok = (std::fclose(t) == 0) && ok;
    if (!ok || written < count) {
        std::remove(tmp.c_str());
        std::remove(tmp_times.c_str());
        std::cerr << "slface_to_ppm: " << (ok ? in + " has only " + std::to_string(written) + " frames" : "cannot write " + tmp)
                  << "\n";
        return 1;
    }
    fs::rename(tmp, out);
    fs::rename(tmp_times, out + ".times");
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        if (argc == 3) return to_ppm(argv[1], argv[2]);
        if ((argc == 5 || argc == 6) && std::string(argv[1]) == "--clip")
            return clip(argv[2], argv[3], std::stoi(argv[4]), argc == 6 ? std::stoi(argv[5]) : 0);
        if (argc == 5 && std::string(argv[1]) == "--frames") return frames(argv[2], argv[3], std::stoi(argv[4]));
        std::cerr << "usage: slface_to_ppm IMAGE OUT.ppm|OUT.pgm\n"
                     "       slface_to_ppm --clip VIDEO OUT.mp4|OUT.avi FRAMES [START]\n"
                     "       slface_to_ppm --frames VIDEO OUT.ppm FRAMES\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "slface_to_ppm: " << e.what() << "\n";
        return 1;
    }
}
