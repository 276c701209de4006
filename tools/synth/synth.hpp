// slface-synth: rendered 3D heads at known angles, the ground truth for head pose.
//
// Frames used here:
//  - head frame (a Head's mesh after calibration): origin at the rotation pivot, +X toward the
//    image's right when frontal (the person's left), +Y up, +Z forward (out of the face, along
//    the nose), right-handed;
//  - view frame W: +x image right, +y image up, +z from the head toward the camera;
//  - camera frame (OpenCV): +x right, +y down, +z along the optical axis; c = diag(1,-1,-1) w.
// The head rotation is R = R_y(yaw) * R_x(-pitch) * R_z(roll) in W (yaw about the vertical,
// then pitch about the head's left-right axis, then roll about its forward axis), which gives
// the project's contract: yaw > 0 nose to the image's right, pitch > 0 nose up, roll > 0
// counter-clockwise in the image. Angles are against the line of sight (see place_head).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace slface_synth {

/// A triangle mesh with per-vertex colour (linear 0..1, B G R) and optional textures.
struct Mesh {
    std::vector<cv::Vec3f> pos;
    std::vector<cv::Vec3f> nrm;
    std::vector<cv::Vec3f> col;   ///< per vertex albedo (used when the material has no texture)
    std::vector<cv::Vec2f> uv;    ///< per vertex texture coordinate (0..1, v up), may be empty
    std::vector<cv::Vec3i> tri;
    std::vector<int> tri_mat;     ///< per triangle material index into tex
    std::vector<cv::Mat> tex;     ///< per material: CV_32FC3 B G R 0..1 (row 0 = v 0), or empty
    /// per material: texels within 0.05 of this colour are transparent (key[0] < 0: none); used
    /// for MakeHuman's eye texture, whose flat grey fill is its cornea's transparent part
    std::vector<cv::Vec3f> tex_key;

    void compute_normals();  ///< area-weighted vertex normals, oriented outward
};

/// A calibrated head: mesh in the head frame plus what scaling needs.
struct Head {
    std::string identity;
    Mesh mesh;
    double height = 0.25;  ///< top of the head to the chin, mesh units
    std::string calibration;  ///< how frontal was determined (for the report / --help)
};

/// Names accepted by load_head: makehuman, cyber1 (josie), cyber2 (paul), cyber3 (rikk).
std::vector<std::string> head_names();

/// Loads and calibrates a head by name. Throws std::runtime_error with a one-line message
/// (naming the Debian package to install when a model file is missing).
Head load_head(const std::string& name);

/// MakeHuman's left hand with its forearm (assimp-testmodels), in the hand frame: origin at the
/// palm's centre, +Y along the fingers (wrist to middle fingertip), +Z out of the palm, +X =
/// Y x Z (toward the little finger); Head::height = the hand's length (wrist to middle
/// fingertip), Head::calibration = how the hand was found. Rendered like a head (render()):
/// the "pose" is then the hand's rotation. Throws like load_head.
Head load_hand();

/// Directional light + ambient; direction in W, pointing from the surface toward the light.
struct Light {
    cv::Vec3d dir{0.3, 0.5, 1.0};
    double diffuse = 0.75;
    double ambient = 0.35;
};

struct Camera {
    double f = 640;          ///< focal length, pixels (the library assumes the larger image side)
    double cx = 320, cy = 240;
    int width = 640, height = 480;
};

struct Pose {
    double yaw = 0, pitch = 0, roll = 0;  ///< degrees, the project's convention
};

/// R = R_y(yaw) R_x(-pitch) R_z(roll), in W.
cv::Matx33d rotation_w(const Pose& p);

/// Places the head so that its pivot projects to pixel (u, v) at distance `dist` (mesh units)
/// along that ray, and returns the rotation (in W) to apply so that the head's pose against
/// the line of sight is `pose`: R_los * R(pose), R_los = R_y(a) R_x(-b) turning +z onto the
/// direction from the head to the camera. `t_cam` receives the pivot position (camera frame).
cv::Matx33d place_head(const Camera& cam, const Pose& pose, double u, double v, double dist,
                       cv::Vec3d& t_cam);

/// Renders `head` with rotation `r_w` (W) and pivot at `t_cam` over `canvas` (CV_8UC3, the
/// camera's size, already holding the background). Supersamples by `ss` (2 = 2x2 AA). When
/// `coverage` is given it receives the fraction of each pixel the mesh covers (CV_32F, the
/// canvas's size, 0..1: the supersamples drawn, averaged), the exact mask of what was drawn.
void render(const Head& head, const cv::Matx33d& r_w, const cv::Vec3d& t_cam, const Camera& cam,
            const Light& light, cv::Mat& canvas, int ss = 2, cv::Mat* coverage = nullptr);

/// One rendered picture: pose against the line of sight, head size, position, light, background.
struct Shot {
    Pose pose;
    double head_frac = 0.35;  ///< head height (Head::height) as a fraction of the image height
    double du = 0, dv = 0;    ///< head pivot offset from the image centre, fractions of width / height
    Light light;
    cv::Mat background;       ///< BGR, the camera's size; empty = mid grey
};

/// The camera the library assumes: focal length = the larger image side, centred.
Camera make_camera(int width, int height);

/// Renders a shot (2x2 supersampled).
cv::Mat render_shot(const Head& head, const Camera& cam, const Shot& shot);

/// Deterministic random numbers (splitmix64), the same on every platform.
class Rng {
public:
    explicit Rng(std::uint64_t seed) : s_(seed) {}
    std::uint64_t next();
    double uniform(double a = 0, double b = 1);
    int below(int n);
private:
    std::uint64_t s_;
};

/// The motions of `slface-synth track`: nod, shake, tilt, turn, farturn, mixed.
std::vector<std::string> motion_names();

/// The pose at time `t` (seconds) of a named motion. nod: pitch 18 sin(0.5 Hz); shake: yaw 28
/// sin(0.6 Hz); tilt: roll 15 sin(0.4 Hz); turn: yaw 40 sin(0.12 Hz); farturn: yaw `max_yaw`
/// sin(0.1 Hz) (a full swing to +max_yaw, back, to -max_yaw and back in 10 s; pitch and roll 0);
/// mixed: all three at incommensurate frequencies. p0..p2 are phases (radians); `max_yaw` is
/// used by farturn only. Throws std::invalid_argument for an unknown motion.
Pose trajectory(const std::string& motion, double t, double p0, double p1, double p2, double max_yaw = 80);

/// Real photos without faces (python3-skimage's data folder). Throws if none is there.
std::vector<std::string> background_paths();

/// A random crop of a random background, resized to width x height (BGR).
cv::Mat random_background(Rng& rng, int width, int height);

/// A random light: direction within the front hemisphere, intensities varied.
Light random_light(Rng& rng);

}  // namespace slface_synth
