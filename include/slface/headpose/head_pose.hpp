// Head pose: roll from the eye line (paper section 3) and yaw / pitch from an estimator that
// can be swapped (PnP against a 3D mean face now; the paper's SVR joins it later).
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "slface/face/landmarks.hpp"
#include "slface/face/visibility.hpp"
#include "slface/headpose/pose_features.hpp"
#include "slface/core/svm.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// Roll in degrees from the line through the two eye centres (the mean of each eye's corners
/// among the base points); > 0 when the eye on the image's right is higher.
SLFACE_API double roll_from_eyes(const FaceLandmarks& landmarks);

/// Estimates a face's yaw and pitch; roll always comes from roll_from_eyes.
/// Yaw and pitch are the heading and the elevation of the direction the face points, seen from
/// the camera: for a head rotation R = R_yaw R_pitch R_roll (yaw about the camera's vertical
/// axis, then pitch about the head's left-right axis, then roll about its forward axis).
/// Implementations are immutable after construction and safe to share between threads.
class SLFACE_API HeadPoseEstimator {
public:
    virtual ~HeadPoseEstimator();

    /// A short name for the method ("pnp", "svr").
    virtual std::string name() const = 0;

    /// The pose of the face with these landmarks, found in `box` of `image`. `image` is the
    /// frame the landmarks were placed on (8-bit grey or BGR); methods that look at pixels use
    /// it, the others only its size.
    virtual HeadPose estimate(const cv::Mat& image, const FaceLandmarks& landmarks,
                              const Box& box) const = 0;

    /// The pose from the points of the regions `visibility` does not call covered, for a method
    /// that can leave points out (uses_visibility()); the others give estimate(image, landmarks,
    /// box). The points the shape predictor placed under a hand follow the hand.
    virtual HeadPose estimate_visible(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box,
                                      const Visibility& visibility) const;
    /// Whether estimate_visible leaves the covered regions' points out (false by default).
    virtual bool uses_visibility() const { return false; }
};

/// Yaw and pitch by cv::solvePnP of the rigid landmarks (eye corners, nose, mouth corners,
/// brows, chin) against a 3D mean face, with a pinhole camera whose focal length is the
/// larger image side (about 53 degrees of view) and no distortion.
class SLFACE_API PnpHeadPose final : public HeadPoseEstimator {
public:
    /// Loads the 3D mean face (models/mean_face_68.txt format). Empty = the shipped default
    /// (default_models_dir() + "/mean_face_68.txt"). Throws Error(ErrorCode::model).
    explicit PnpHeadPose(const std::string& mean_face_path = {});
    ~PnpHeadPose() override;

    std::string name() const override { return "pnp"; }
    HeadPose estimate(const cv::Mat& image, const FaceLandmarks& landmarks,
                      const Box& box) const override;
    /// Leaves out the rigid points of a covered eye (its corners and lids) and its brow, and of
    /// a covered brow; a covered mouth's corners and the chin stay in (without them the pitch
    /// rests on the nose and the eyes alone). With an eye covered the roll comes from the
    /// fitted rotation instead of the eye line. With the face covered, or fewer than 8 points
    /// left, it is estimate().
    HeadPose estimate_visible(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box,
                              const Visibility& visibility) const override;
    bool uses_visibility() const override { return true; }

private:
    HeadPose fit(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box, const Visibility* visibility) const;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The paper's method (section 3): yaw and pitch by two epsilon-SVRs (RBF) over pose_features
/// of the 8 base landmarks, the face box and the skin mask, each with its own FeatureVariant.
/// `image` must be the BGR frame (the skin mask needs colour; a grey one works, less well).
class SLFACE_API SvrHeadPose final : public HeadPoseEstimator {
public:
    /// Loads a "# slface svr head pose v1" file (as save() writes; `slface train-pose` makes
    /// them). Empty = default_models_dir() + "/svr_pose.txt". Throws Error(ErrorCode::model).
    explicit SvrHeadPose(const std::string& model_path = {});
    SvrHeadPose(SvmModel yaw, FeatureVariant yaw_variant, SvmModel pitch, FeatureVariant pitch_variant,
                const SkinOptions& skin = {});
    ~SvrHeadPose() override;

    std::string name() const override { return "svr"; }
    HeadPose estimate(const cv::Mat& image, const FaceLandmarks& landmarks, const Box& box) const override;
    /// Yaw and pitch from already measured inputs (roll from their landmarks).
    HeadPose estimate(const PoseInputs& inputs) const;

    /// Writes the model atomically; `provenance` lines (e.g. the command that made it) become
    /// comments at the top. Throws Error(exists) when the file exists and !overwrite.
    void save(const std::string& path, const std::vector<std::string>& provenance, bool overwrite = false) const;

    FeatureVariant yaw_variant() const;
    FeatureVariant pitch_variant() const;
    const SkinOptions& skin_options() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Creates the estimator called `method` ("pnp" or "svr"). Throws Error(invalid_argument) for an
/// unknown name.
SLFACE_API std::unique_ptr<HeadPoseEstimator> make_head_pose_estimator(const std::string& method,
                                                                       const std::string& models_dir = {});

}  // namespace v1
}  // namespace slface
