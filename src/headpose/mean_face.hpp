// Internal: the 3D mean face used by the PnP head pose (models/mean_face_68.txt).
#pragma once

#include <array>
#include <string>

namespace slface::detail {

struct MeanFace {
    /// dlib's 68 points in the model frame: x toward the image's right for a frontal face,
    /// y up, z toward the camera; centimetres.
    std::array<std::array<double, 3>, 68> points{};
};

/// Reads a "# slface mean face 3D v1" file. Throws Error(ErrorCode::model) naming the file and
/// line when it is missing, of another version or malformed.
MeanFace load_mean_face(const std::string& path);

}  // namespace slface::detail
