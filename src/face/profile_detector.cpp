#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "core/image.hpp"
#include "slface/face/face_tracker.hpp"
#include "slface/face/profile_detector.hpp"

namespace slface {
inline namespace v1 {

namespace {
// The cascade's profiles look toward this side of the image (measured on rendered turns: it
// finds heads turned with the nose to the image's left, yaw < 0); the mirror image gives the other.
constexpr int cascade_side = -1;
}  // namespace

struct ProfileDetector::Impl {
    mutable cv::CascadeClassifier cascade;

    // Profiles in `gray` (already scaled by `scale`), both sides, mapped back by `scale` and `offset`.
    std::vector<ProfileDetection> run(const cv::Mat& gray, double scale, Point2 offset, int min_side) const {
        cv::Mat eq, mirrored;
        cv::equalizeHist(gray, eq);
        cv::flip(eq, mirrored, 1);
        std::vector<ProfileDetection> out;
        for (int pass = 0; pass < 2; ++pass) {
            std::vector<cv::Rect> rects;
            std::vector<int> votes;
            cascade.detectMultiScale(pass == 0 ? eq : mirrored, rects, votes, 1.1, 3, 0, cv::Size(min_side, min_side));
            for (std::size_t i = 0; i < rects.size(); ++i) {
                cv::Rect r = rects[i];
                if (pass == 1) r.x = eq.cols - r.x - r.width;
                ProfileDetection d;
                d.box = {float(r.x / scale + offset.x), float(r.y / scale + offset.y), float(r.width / scale),
                         float(r.height / scale)};
                d.side = pass == 0 ? cascade_side : -cascade_side;
                d.votes = votes[i];
                out.push_back(d);
            }
        }
        std::sort(out.begin(), out.end(),
                  [](const ProfileDetection& a, const ProfileDetection& b) { return a.box.area() > b.box.area(); });
        return out;
    }

    std::vector<ProfileDetection> run_scaled(const cv::Mat& gray, double scale, Point2 offset, int min_side) const {
        if (std::abs(scale - 1.0) < 1e-3) return run(gray, 1.0, offset, min_side);
        cv::Mat scaled;
        cv::resize(gray, scaled, cv::Size(), scale, scale, scale > 1.0 ? cv::INTER_LINEAR : cv::INTER_AREA);
        return run(scaled, scale, offset, min_side);
    }
};

ProfileDetector::ProfileDetector(const std::string& cascade_path) : impl_(std::make_unique<Impl>()) {
    const std::string path = cascade_path.empty() ? default_cascade_path() : cascade_path;
    bool loaded = false;
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) {
        try {
            loaded = impl_->cascade.load(path);
        } catch (const cv::Exception&) {
            loaded = false;
        }
    }
    if (!loaded || impl_->cascade.empty())
        throw Error(ErrorCode::model, "profile face cascade '" + path +
                                          "' is missing or not an OpenCV cascade (Debian package opencv-data)");
}
ProfileDetector::~ProfileDetector() = default;
ProfileDetector::ProfileDetector(ProfileDetector&&) noexcept = default;
ProfileDetector& ProfileDetector::operator=(ProfileDetector&&) noexcept = default;

std::string ProfileDetector::default_cascade_path() {
    if (const char* env = std::getenv("SLFACE_PROFILE_CASCADE"); env && *env) return env;
    return "/usr/share/opencv4/haarcascades/haarcascade_profileface.xml";
}

std::vector<ProfileDetection> ProfileDetector::detect_in(const cv::Mat& image, const Box& region) const {
    const cv::Mat gray = detail::to_gray(image);
    const cv::Rect r = cv::Rect(int(std::floor(region.x)), int(std::floor(region.y)), int(std::ceil(region.width)),
                                int(std::ceil(region.height))) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.width < 16 || r.height < 16) return {};
    // The face is about 1/1.8 of the region: scale it to about 48 px, twice the cascade's
    // 20x20 window, and look for faces from 24 px up.
    const double scale = std::clamp(1.8 * 48.0 / std::min(r.width, r.height), 0.05, 3.0);
    return impl_->run_scaled(gray(r), scale, {float(r.x), float(r.y)}, 24);
}

std::vector<ProfileDetection> ProfileDetector::detect(const cv::Mat& image, int min_face) const {
    const cv::Mat gray = detail::to_gray(image);
    double scale = 1.0;
    if (std::int64_t(gray.total()) > max_detection_pixels)
        scale = std::sqrt(double(max_detection_pixels) / double(gray.total()));
    // Faces of min_face pixels are searched at 24 px: scale down when they are larger.
    scale *= std::min(1.0, 24.0 / std::max(24, min_face));
    return impl_->run_scaled(gray, scale, {0, 0}, 20);
}

}  // namespace v1
}  // namespace slface
