#include <algorithm>
#include <cmath>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>

#include "core/image.hpp"
#include "slface/face/face_tracker.hpp"

namespace slface {
inline namespace v1 {

namespace {
// dlib's frontal detector, decoded once per process (get_frontal_face_detector entropy-decodes
// its embedded model: about a fifth of a second, most of annotate's start-up after the shape
// predictor); every FaceDetector takes a copy.
const dlib::frontal_face_detector& frontal_prototype() {
    static const dlib::frontal_face_detector prototype = dlib::get_frontal_face_detector();
    return prototype;
}
}  // namespace

struct FaceDetector::Impl {
    TrackerOptions options;
    // dlib's object_detector keeps scratch buffers, so detection mutates it: each FaceDetector
    // has its own copy.
    mutable dlib::frontal_face_detector detector = frontal_prototype();

    // Faces in `gray` (already scaled); boxes are divided by `scale` and shifted by `offset`.
    std::vector<FaceDetection> run(const cv::Mat& gray, double scale, Point2 offset) const {
        dlib::cv_image<unsigned char> img(gray);
        std::vector<dlib::rect_detection> found;
        detector(img, found, 0.0);
        std::vector<FaceDetection> faces;
        for (const auto& d : found) {
            if (d.detection_confidence < options.min_score) continue;
            FaceDetection f;
            f.box = {float(d.rect.left() / scale + offset.x), float(d.rect.top() / scale + offset.y),
                     float(d.rect.width() / scale), float(d.rect.height() / scale)};
            f.score = d.detection_confidence;
            faces.push_back(f);
        }
        std::sort(faces.begin(), faces.end(),
                  [](const FaceDetection& a, const FaceDetection& b) { return a.box.area() > b.box.area(); });
        return faces;
    }

    std::vector<FaceDetection> run_scaled(const cv::Mat& gray, double scale, Point2 offset) const {
        if (std::abs(scale - 1.0) < 1e-3) return run(gray, 1.0, offset);
        cv::Mat scaled;
        cv::resize(gray, scaled, cv::Size(), scale, scale, scale > 1.0 ? cv::INTER_LINEAR : cv::INTER_AREA);
        return run(scaled, scale, offset);
    }
};

FaceDetector::FaceDetector(const TrackerOptions& options) : impl_(std::make_unique<Impl>()) {
    impl_->options = options;
}
FaceDetector::~FaceDetector() = default;
FaceDetector::FaceDetector(FaceDetector&&) noexcept = default;
FaceDetector& FaceDetector::operator=(FaceDetector&&) noexcept = default;

std::vector<FaceDetection> FaceDetector::detect(const cv::Mat& image) const {
    const cv::Mat gray = detail::to_gray(image);
    // HOG's cost grows with the pixels: a large image is searched on a scaled-down copy.
    if (std::int64_t(gray.total()) > max_detection_pixels)
        return impl_->run_scaled(gray, std::sqrt(double(max_detection_pixels) / double(gray.total())), {0, 0});
    auto faces = impl_->run(gray, 1.0, {0, 0});
    if (faces.empty() && impl_->options.upsample_when_small &&
        std::min(gray.cols, gray.rows) <= impl_->options.small_frame_side)
        faces = impl_->run_scaled(gray, 2.0, {0, 0});
    return faces;
}

std::vector<FaceDetection> FaceDetector::detect_in(const cv::Mat& image, const Box& region) const {
    const cv::Mat gray = detail::to_gray(image);
    const cv::Rect r = cv::Rect(int(std::floor(region.x)), int(std::floor(region.y)), int(std::ceil(region.width)),
                                int(std::ceil(region.height))) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.width < 16 || r.height < 16) return {};
    // A region is about 1.6 times the face it is looked for in; scale it so that face is about
    // 90 px: just above the detector's 80 px window, so that few pyramid levels are scanned.
    const double scale = std::clamp(1.6 * 90.0 / std::min(r.width, r.height), 0.1, 2.5);
    return impl_->run_scaled(gray(r), scale, {float(r.x), float(r.y)});
}

std::optional<FaceDetection> pick_signer(const std::vector<FaceDetection>& faces, int image_width,
                                         int image_height) {
    if (faces.empty()) return std::nullopt;
    const double cx = image_width / 2.0, cy = image_height / 2.0;
    const double half_diagonal = std::max(1.0, std::hypot(cx, cy));
    const FaceDetection* best = nullptr;
    double best_score = -1.0;
    for (const auto& f : faces) {
        const Point2 c = f.box.centre();
        const double off_centre = std::hypot(c.x - cx, c.y - cy) / half_diagonal;  // 0..1
        const double score = f.box.area() * (1.0 - 0.5 * off_centre);
        if (score > best_score) {
            best_score = score;
            best = &f;
        }
    }
    return *best;
}

}  // namespace v1
}  // namespace slface
