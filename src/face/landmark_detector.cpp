#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <dlib/image_processing/shape_predictor.h>
#include <dlib/opencv/cv_image.h>
#include <dlib/serialize.h>

#include "core/image.hpp"
#include "slface/face/landmarks.hpp"

namespace slface {
inline namespace v1 {

std::string LandmarkDetector::default_model_path() {
    if (const char* env = std::getenv("SLFACE_SHAPE_PREDICTOR"); env && *env) return env;
    return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}


struct LandmarkDetector::Impl {
    dlib::shape_predictor predictor;
};

LandmarkDetector::LandmarkDetector(const std::string& model_path) : impl_(std::make_unique<Impl>()) {
    const std::string path = model_path.empty() ? default_model_path() : model_path;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        throw Error(ErrorCode::model, path + ": shape predictor not found (apt-get install libdlib-data)");
    try {
        dlib::deserialize(path) >> impl_->predictor;
    } catch (const std::exception& e) {
        throw Error(ErrorCode::model, path + ": not a dlib shape predictor (" + e.what() + ")");
    }
    if (impl_->predictor.num_parts() != shape_point_count)
        throw Error(ErrorCode::model, path + ": expected a 68-point predictor, found " +
                                          std::to_string(impl_->predictor.num_parts()) + " points");
}

LandmarkDetector::~LandmarkDetector() = default;
LandmarkDetector::LandmarkDetector(LandmarkDetector&&) noexcept = default;
LandmarkDetector& LandmarkDetector::operator=(LandmarkDetector&&) noexcept = default;

FaceLandmarks LandmarkDetector::detect(const cv::Mat& image, const Box& box) const {
    const cv::Mat gray = detail::to_gray(image);
    dlib::cv_image<unsigned char> img(gray);
    const dlib::rectangle rect(long(box.x + 0.5f), long(box.y + 0.5f), long(box.x + box.width - 0.5f),
                               long(box.y + box.height - 0.5f));
    const dlib::full_object_detection shape = impl_->predictor(img, rect);
    FaceLandmarks lm;
    for (int i = 0; i < shape_point_count; ++i) {
        const auto p = shape.part(static_cast<unsigned long>(i));
        lm.shape[i] = {float(p.x()), float(p.y())};
    }
    lm.derive_from_shape();
    return lm;
}

}  // namespace v1
}  // namespace slface
