#include <cstdlib>
#include <filesystem>
#include <vector>

#include "core/image.hpp"
#include "face/shape_regressor.hpp"
#include "slface/face/landmarks.hpp"

namespace slface {
inline namespace v1 {

std::string LandmarkDetector::default_model_path() {
    if (const char* env = std::getenv("SLFACE_SHAPE_PREDICTOR"); env && *env) return env;
    return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

// dlib's model, read by dlib's deserialisers into our own flat arrays and run by our own
// kernels (src/face/shape_regressor.hpp): dlib's points to the bit, about 4 times faster.
struct LandmarkDetector::Impl {
    explicit Impl(const std::string& path) : regressor(path) {}
    detail::ShapeRegressor regressor;
};

LandmarkDetector::LandmarkDetector(const std::string& model_path) {
    const std::string path = model_path.empty() ? default_model_path() : model_path;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        throw Error(ErrorCode::model, path + ": shape predictor not found (apt-get install libdlib-data)");
    impl_ = std::make_unique<Impl>(path);
    if (impl_->regressor.num_parts() != shape_point_count)
        throw Error(ErrorCode::model, path + ": expected a 68-point predictor, found " +
                                          std::to_string(impl_->regressor.num_parts()) + " points");
}

LandmarkDetector::~LandmarkDetector() = default;
LandmarkDetector::LandmarkDetector(LandmarkDetector&&) noexcept = default;
LandmarkDetector& LandmarkDetector::operator=(LandmarkDetector&&) noexcept = default;

FaceLandmarks LandmarkDetector::detect(const cv::Mat& image, const Box& box) const {
    const cv::Mat gray = detail::to_gray(image);
    const detail::ShapeRect rect{long(box.x + 0.5f), long(box.y + 0.5f), long(box.x + box.width - 0.5f),
                                 long(box.y + box.height - 0.5f)};
    std::vector<long> xy;
    impl_->regressor.predict_points(gray, rect, xy);
    FaceLandmarks lm;
    for (int i = 0; i < shape_point_count; ++i) lm.shape[i] = {float(xy[2 * i]), float(xy[2 * i + 1])};
    lm.derive_from_shape();
    return lm;
}

}  // namespace v1
}  // namespace slface
