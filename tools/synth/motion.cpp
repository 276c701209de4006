// The trajectories of `slface-synth track` (see synth.hpp).
#include <cmath>
#include <stdexcept>

#include "synth.hpp"

namespace slface_synth {

std::vector<std::string> motion_names() { return {"nod", "shake", "tilt", "turn", "farturn", "mixed"}; }

Pose trajectory(const std::string& motion, double t, double p0, double p1, double p2, double max_yaw) {
    const double tau = 2 * M_PI;
    Pose p;
    if (motion == "nod") p.pitch = 18 * std::sin(tau * 0.5 * t + p0);
    else if (motion == "shake") p.yaw = 28 * std::sin(tau * 0.6 * t + p0);
    else if (motion == "tilt") p.roll = 15 * std::sin(tau * 0.4 * t + p0);
    else if (motion == "turn") p.yaw = 40 * std::sin(tau * 0.12 * t + p0);
    else if (motion == "farturn") p.yaw = max_yaw * std::sin(tau * 0.1 * t + p0);
    else if (motion == "mixed") {  // all three, incommensurate frequencies, like signing
        p.yaw = 25 * std::sin(tau * 0.23 * t + p0) + 6 * std::sin(tau * 0.71 * t + p1);
        p.pitch = 12 * std::sin(tau * 0.37 * t + p1) + 4 * std::sin(tau * 0.93 * t + p2);
        p.roll = 10 * std::sin(tau * 0.29 * t + p2);
    } else {
        throw std::invalid_argument("unknown motion '" + motion + "'");
    }
    return p;
}

}  // namespace slface_synth
