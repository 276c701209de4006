#include "slface/headpose/head_pose.hpp"

namespace slface {
inline namespace v1 {

std::unique_ptr<HeadPoseEstimator> make_head_pose_estimator(const std::string& method,
                                                            const std::string& models_dir) {
    const std::string dir = models_dir.empty() ? default_models_dir() : models_dir;
    if (method == "pnp") return std::make_unique<PnpHeadPose>(dir + "/mean_face_68.txt");
    if (method == "svr") return std::make_unique<SvrHeadPose>(dir + "/svr_pose.txt");
    throw Error(ErrorCode::invalid_argument, "unknown head-pose method '" + method + "' (expected: pnp, svr)");
}

}  // namespace v1
}  // namespace slface
