#include "slface/face/still_faces.hpp"

#include <algorithm>

#include <opencv2/core.hpp>

#include "core/image.hpp"

namespace slface {
inline namespace v1 {

std::vector<StillFace> find_still_faces(const cv::Mat& image, const FaceDetector& detector,
                                        const LandmarkDetector& landmarks) {
    if (image.empty()) return {};
    const cv::Mat gray = detail::to_gray(image);
    std::vector<StillFace> out;
    for (const auto& f : detector.detect(gray)) out.push_back({f.box, f.score, landmarks.detect(gray, f.box)});
    if (!out.empty()) return out;

    const int px = std::max(1, gray.cols / 4), py = std::max(1, gray.rows / 4);
    cv::Mat padded;
    cv::copyMakeBorder(gray, padded, py, py, px, px, cv::BORDER_REPLICATE);
    for (const auto& f : detector.detect(padded)) {
        StillFace face{f.box, f.score, landmarks.detect(padded, f.box)};
        face.box.x -= float(px);
        face.box.y -= float(py);
        for (auto& q : face.landmarks.shape) {
            q.x -= float(px);
            q.y -= float(py);
        }
        face.landmarks.derive_from_shape();
        out.push_back(face);
    }
    return out;
}

}  // namespace v1
}  // namespace slface
