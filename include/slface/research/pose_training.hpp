// Training and evaluating the SVR head pose (paper section 3.2): data sets with ground truth,
// the balanced set B, cross-validation by sample or by identity.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "slface/face/face_tracker.hpp"
#include "slface/face/profile_detector.hpp"
#include "slface/headpose/profile_yaw.hpp"
#include "slface/headpose/head_pose.hpp"
#include "slface/headpose/pose_features.hpp"

namespace slface {
inline namespace v1 {

/// One face with its true pose.
struct PoseSample {
    std::string file;
    std::string identity;
    double yaw = 0, pitch = 0, roll = 0;  ///< truth, in the library's angle convention
    PoseInputs inputs;
    bool synthetic = false;  ///< made by balance_set_b, not seen in an image
};

/// Counts of a loading run.
struct PoseLoadStats {
    std::size_t images = 0;
    std::size_t faces = 0;  ///< images where a face and its landmarks were found (set A)
};

/// Called after each image with (done, total); return false to stop.
using LoadProgress = std::function<bool(std::size_t, std::size_t)>;

/// Reads a ground-truth CSV with the header `file,identity,yaw,pitch,roll` (files relative to
/// the CSV's folder; slface-synth writes these), finds the largest face of each image and
/// places its landmarks: the samples where that worked are the paper's set A.
SLFACE_API std::vector<PoseSample> load_pose_csv(const std::string& csv_path, const FaceDetector& detector,
                                                 const LandmarkDetector& landmarks, PoseLoadStats* stats = nullptr,
                                                 const LoadProgress& progress = {});

/// Reads the Pointing'04 layout: images named personneNNSSS<tilt><pan>.jpg (e.g.
/// personne01146-30+45.jpg) anywhere below `root`; identity NN, pitch = tilt, yaw = pan
/// (times -1 when `flip_yaw`, for a data set whose pan sign is the other way round).
SLFACE_API std::vector<PoseSample> load_pointing04(const std::string& root, const FaceDetector& detector,
                                                   const LandmarkDetector& landmarks, bool flip_yaw = false,
                                                   PoseLoadStats* stats = nullptr, const LoadProgress& progress = {});

/// One profile box with its true yaw (ProfileYaw's training data).
struct ProfileYawSample {
    std::string file;
    std::string identity;
    double yaw = 0, pitch = 0;  ///< truth (negated yaw for the mirror image)
    bool mirrored = false;      ///< the box is on the image's mirror image
    Box box;                    ///< the profile detector's, as the tracker would take it
    std::vector<float> features;  ///< ProfileYaw::features of that box
};

/// The profile box the tracker would take in `image` for a head turned to `side` (+1: nose to
/// the image's right): the surest detection on that side in the whole image, searched again
/// in a region 1.8 times it as the tracker follows a profile. nullopt when the cascade finds
/// none on that side.
SLFACE_API std::optional<ProfileDetection> profile_box_as_tracked(const ProfileDetector& profiles, const cv::Mat& image,
                                                                  int side);

/// Reads a ground-truth CSV as load_pose_csv does and, for every image with |yaw| >= min_abs_yaw
/// and for its mirror image (yaw negated), the profile box on the turn's side
/// (profile_box_as_tracked) and its features. Stats count the images tried (mirrors
/// included) and those with a box.
SLFACE_API std::vector<ProfileYawSample> load_profile_yaw_csv(const std::string& csv_path, const ProfileDetector& profiles,
                                                              double min_abs_yaw = 0, PoseLoadStats* stats = nullptr,
                                                              const LoadProgress& progress = {});

/// A ProfileYaw trained with its penalty chosen by cross-validation.
struct ProfileYawFit {
    ProfileYaw model;  ///< trained on every sample with `lambda`
    double lambda = 0;
    /// Per penalty tried: the cross-validated MAE of |yaw| (degrees).
    std::vector<std::pair<double, double>> cv_mae;
    /// The cross-validated |yaw| of every sample with the chosen penalty (one per sample).
    std::vector<double> cv_abs_yaw;
    /// Whether the folds were of whole identities (each sample's error is then that of a model
    /// that never saw its head), else of whole files.
    bool by_identity = false;
};

/// The ridge penalties train_profile_yaw tries unless told others (and `slface
/// train-profile-yaw`): 1, 10, 100, 300, 1000, 3000, 10000.
SLFACE_API const std::vector<double>& default_profile_yaw_penalties();

/// Ridge regressions of |yaw| for each of `lambdas`, cross-validated over `folds` folds: of
/// whole identities when the samples have at least `folds` of them (the i-th identity, in order
/// of first appearance, in fold i % folds: with exactly `folds` identities, leave one out), else
/// of whole files (an image with its mirror image) drawn with `seed`. The penalty with the
/// lowest MAE trains the model on all of them. Throws Error(invalid_argument) with fewer than
/// 2 * folds samples.
SLFACE_API ProfileYawFit train_profile_yaw(const std::vector<ProfileYawSample>& samples,
                                           const std::vector<double>& lambdas = default_profile_yaw_penalties(),
                                           int folds = 4, unsigned seed = 1);

/// The Pointing'04 grid of the paper: yaw 0, ±15, ±30, ±45; pitch 0, ±15, ±30.
SLFACE_API const std::vector<double>& yaw_grid();
SLFACE_API const std::vector<double>& pitch_grid();
/// The grid value nearest to `angle`.
SLFACE_API double nearest_grid_value(double angle, const std::vector<double>& grid);

/// The paper's set B: every (yaw, pitch) cell of the grid that has real samples is filled up to
/// the count of the fullest cell with synthetic samples x = mu + r * sigma (r uniform in
/// [-0.75, 0.75], drawn per coordinate) from the cell's own means and deviations of every
/// landmark coordinate, box corner and skin fraction. Returns the real samples followed by the
/// synthetic ones. Samples outside the grid's range are kept but not balanced.
SLFACE_API std::vector<PoseSample> balance_set_b(const std::vector<PoseSample>& set_a, unsigned seed = 1);

/// The sample seen in a mirror: x -> width - x, the left and right points swapped, yaw and roll
/// negated, L and R swapped. Training on both halves makes the regressors left-right symmetric.
SLFACE_API PoseSample mirrored(const PoseSample& sample);

struct PoseTrainOptions {
    FeatureVariant yaw_variant = FeatureVariant::from_index(1);    ///< 8 x x,y + L,R,T,B
    FeatureVariant pitch_variant = FeatureVariant::from_index(1);
    bool set_b = false;  ///< train on balance_set_b(samples) instead of the samples
    bool mirror = true;  ///< add the mirrored copy of every training sample
    SvrGrid grid;
    unsigned seed = 1;
};

/// Trains the two SVRs, each with C, gamma and epsilon from grid_search_svr (folds by identity
/// when there are enough identities).
SLFACE_API SvrHeadPose train_svr_head_pose(const std::vector<PoseSample>& samples, const PoseTrainOptions& options);

enum class Protocol {
    leave_one_sample_out,   ///< the paper's protocol
    leave_one_identity_out  ///< the honest one: no person on both sides
};

/// The scores of one feature variant for one angle on one training set.
struct PoseScore {
    double accuracy = 0;  ///< % of real test samples whose estimate quantises to the true grid value
    double mae = 0;       ///< mean absolute error, degrees
    std::size_t tested = 0;
};

struct VariantScores {
    FeatureVariant variant;
    PoseScore yaw_a, yaw_b, pitch_a, pitch_b;
};

struct PoseEvaluation {
    std::vector<VariantScores> variants;  ///< Table 1: the 16 variants
    PoseScore pnp_yaw, pnp_pitch;         ///< PnpHeadPose on the same real samples
    double roll_mae = 0;                  ///< roll from the eye line (both methods), degrees
    std::size_t samples = 0, identities = 0;
};

struct PoseEvalOptions {
    Protocol protocol = Protocol::leave_one_identity_out;
    std::vector<int> variants;  ///< which of 0..15 (empty = all)
    bool box_corners = false;   ///< add the box corners to every variant (the paper's features)
    SvrGrid grid;               ///< searched inside each training fold (once on all data for sample-out)
    bool mirror = true;         ///< train on the mirrored copies too (tests stay unmirrored)
    unsigned seed = 1;
    int threads = 2;
    std::function<void(const std::string&)> log;  ///< progress lines, may be empty
};

/// Cross-validates the SVR for each variant on sets A and B, and the PnP method alongside.
/// Only real samples are ever tested; set B is built from each training fold alone.
SLFACE_API PoseEvaluation evaluate_pose(const std::vector<PoseSample>& samples, const PnpHeadPose& pnp,
                                        const PoseEvalOptions& options);

}  // namespace v1
}  // namespace slface
