// The approximate yaw of a face turned too far for the 68 points (a far turn that only the
// profile detector finds): a ridge regression of |yaw| on the HOG of the profile box's patch.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

/// The yaw of a profile box (ProfileDetector, TrackSource::profile).
///
/// The patch is the box (grown by crop_scale about its centre), mirrored when side < 0 so that
/// the nose always points to the image's right, scaled to 48x48 grey, and described by a HOG
/// (8-pixel cells, 16-pixel blocks at an 8-pixel stride, 9 orientations: 900 values). A linear
/// ridge regression of |yaw| over the standardised values, clamped to the range its training
/// set covered, gives the angle; the side gives its sign. On slface-synth's four heads, one
/// left out at a time, the box itself did best: grown by 1.25 or 1.5 it takes in the back of
/// the head, and the error on the head left out rose (docs/RESULTS.md).
///
/// Models: "# slface profile yaw v1" text files (save(), `slface train-profile-yaw`); the shipped
/// one is default_models_dir() + "/profile_yaw.txt" (README.md's table of models says how it
/// was made).
/// Immutable once made; estimate() is safe from several threads at once.
class SLFACE_API ProfileYaw {
public:
    /// The box is grown by this factor about its centre before the patch is cut.
    static constexpr double crop_scale = 1.0;
    /// The patch's side in pixels.
    static constexpr int patch_side = 48;

    /// Loads a model; empty = default_models_dir() + "/profile_yaw.txt". Throws
    /// Error(ErrorCode::model) naming the file when it is missing or malformed.
    explicit ProfileYaw(const std::string& path = {});

    /// The HOG of the patch of `box` in `image` (8-bit grey or BGR), mirrored when side < 0.
    /// Parts of the grown box outside the image repeat the border.
    static std::vector<float> features(const cv::Mat& image, const Box& box, int side);

    /// Ridge regression of `abs_yaw` (degrees, one per row of `samples`, each features()'s
    /// length) with penalty `lambda` on the standardised features.
    static ProfileYaw train(const std::vector<std::vector<float>>& samples, const std::vector<double>& abs_yaw,
                            double lambda);

    /// The yaw, with the side's sign (side 0: counted as +1): side * clamp(|yaw|).
    double estimate(const cv::Mat& image, const Box& box, int side) const;
    /// The clamped |yaw| of already computed features.
    double abs_yaw(const std::vector<float>& features) const;

    /// The |yaw| range the estimate is clamped to (the training set's).
    double min_abs_yaw() const { return lo_; }
    double max_abs_yaw() const { return hi_; }
    double lambda() const { return lambda_; }

    /// Writes the model atomically, `provenance` lines as comments at the top. Throws
    /// Error(exists) when the file exists and !overwrite.
    void save(const std::string& path, const std::vector<std::string>& provenance, bool overwrite = false) const;

private:
    struct Untrained {};
    explicit ProfileYaw(Untrained) {}
    std::vector<double> mean_, scale_, weights_;
    double bias_ = 0, lo_ = 0, hi_ = 90, lambda_ = 0;
};

}  // namespace v1
}  // namespace slface
