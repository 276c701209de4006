#include <fstream>
#include <optional>
#include <sstream>

#include "core/atomic_file.hpp"
#include "slface/headpose/head_pose.hpp"

namespace slface {
inline namespace v1 {

namespace {
constexpr const char* magic = "# slface svr head pose v1";
}

struct SvrHeadPose::Impl {
    SvmModel yaw, pitch;
    FeatureVariant yaw_variant, pitch_variant;
    SkinOptions skin;
    Impl(SvmModel y, FeatureVariant yv, SvmModel p, FeatureVariant pv, const SkinOptions& s)
        : yaw(std::move(y)), pitch(std::move(p)), yaw_variant(yv), pitch_variant(pv), skin(s) {}
};

SvrHeadPose::SvrHeadPose(const std::string& model_path) {
    const std::string path = model_path.empty() ? default_models_dir() + "/svr_pose.txt" : model_path;
    std::ifstream in(path);
    if (!in) throw Error(ErrorCode::model, path + ": cannot open the SVR head-pose model");
    std::string line;
    if (!std::getline(in, line) || line.rfind(magic, 0) != 0)
        throw Error(ErrorCode::model, path + ": not a '" + std::string(magic + 2) + "' file");
    auto fail = [&](const std::string& what) { return Error(ErrorCode::model, path + ": " + what); };
    int yv = -1, pv = -1;
    double max_distance = 0;
    int min_luma = 0;
    int box_corners = 0, roll_normalised = 0;  // absent from a file: off (files written before it)
    std::string key;
    std::optional<SvmModel> yaw, pitch;
    try {
        while (in >> key) {
            if (key[0] == '#') {
                std::getline(in, line);
            } else if (key == "yaw_variant") {
                in >> yv;
            } else if (key == "pitch_variant") {
                in >> pv;
            } else if (key == "box_corners") {
                in >> box_corners;
            } else if (key == "roll_normalised") {
                in >> roll_normalised;
            } else if (key == "skin") {
                in >> max_distance >> min_luma;
            } else if (key == "model") {
                std::string which;
                in >> which;
                if (which == "yaw") yaw = SvmModel::load(in);
                else if (which == "pitch") pitch = SvmModel::load(in);
                else throw fail("unknown model '" + which + "'");
            } else {
                throw fail("unknown entry '" + key + "'");
            }
        }
    } catch (const Error& e) {
        if (e.code() == ErrorCode::model && std::string(e.what()).rfind(path, 0) != 0) throw fail(e.what());
        throw;
    }
    if (!yaw || !pitch) throw fail("needs both a yaw and a pitch model");
    if (yv < 0 || yv > 15 || pv < 0 || pv > 15) throw fail("feature variants must be 0..15");
    SkinOptions skin;
    if (max_distance > 0) skin = {max_distance, min_luma};
    impl_ = std::make_unique<Impl>(std::move(*yaw), FeatureVariant::from_index(yv, box_corners != 0, roll_normalised != 0), std::move(*pitch),
                                   FeatureVariant::from_index(pv, box_corners != 0, roll_normalised != 0), skin);
}

SvrHeadPose::SvrHeadPose(SvmModel yaw, FeatureVariant yv, SvmModel pitch, FeatureVariant pv, const SkinOptions& skin)
    : impl_(std::make_unique<Impl>(std::move(yaw), yv, std::move(pitch), pv, skin)) {}

SvrHeadPose::~SvrHeadPose() = default;

HeadPose SvrHeadPose::estimate(const PoseInputs& in) const {
    HeadPose pose;
    pose.yaw = impl_->yaw.predict(pose_features(in, impl_->yaw_variant, PoseTarget::yaw));
    pose.pitch = impl_->pitch.predict(pose_features(in, impl_->pitch_variant, PoseTarget::pitch));
    pose.roll = roll_from_eyes(in.landmarks);
    return pose;
}

HeadPose SvrHeadPose::estimate(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box) const {
    return estimate(pose_inputs(image, landmarks, box, impl_->skin));
}

void SvrHeadPose::save(const std::string& path, const std::vector<std::string>& provenance, bool overwrite) const {
    std::ostringstream out;
    out << magic << "\n";
    for (const auto& p : provenance) out << "# " << p << "\n";
    out << "# yaw: " << impl_->yaw_variant.name() << "; pitch: " << impl_->pitch_variant.name() << "\n";
    out << "yaw_variant " << impl_->yaw_variant.index() << "\n";
    out << "pitch_variant " << impl_->pitch_variant.index() << "\n";
    out << "box_corners " << int(impl_->yaw_variant.box_corners) << "\n";
    out << "roll_normalised " << int(impl_->yaw_variant.roll_normalised) << "\n";
    out << "skin " << impl_->skin.max_distance << " " << impl_->skin.min_luma << "\n";
    out << "model yaw\n";
    impl_->yaw.save(out);
    out << "model pitch\n";
    impl_->pitch.save(out);
    detail::write_file_atomically(path, out.str(), overwrite);
}

FeatureVariant SvrHeadPose::yaw_variant() const { return impl_->yaw_variant; }
FeatureVariant SvrHeadPose::pitch_variant() const { return impl_->pitch_variant; }
const SkinOptions& SvrHeadPose::skin_options() const { return impl_->skin; }

}  // namespace v1
}  // namespace slface
