// slface-synth hands (see hands_cmd.cpp and hands.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace slface_synth {

struct HandsOptions {
    std::string video;                 ///< the real video the hands go over
    std::filesystem::path out;         ///< the folder of the outputs
    long frames = 0;                   ///< the first N frames (0 = all)
    std::uint64_t seed = 1;
    bool clean_copy = false;           ///< also write <stem>_clean.mkv (FFV1) of the same frames
    std::filesystem::path previews;    ///< when set: a PNG of each episode's middle held frame
};

struct HandsSummary {
    long frames = 0, episodes = 0, rendered = 0, no_face = 0;
    long hand_free = 0;   ///< frames of the occluded video without a hand pixel
    long identical = 0;   ///< of those, how many decode identical to the input's frame
    double render_seconds = 0, total_seconds = 0;
    std::filesystem::path hands_path, clean_path;
};

/// Writes <out>/<stem>_hands.mkv (FFV1, lossless), <out>/truth.csv and, with clean_copy or
/// when a hand-free frame of the output does not decode identical to the input's, the clean
/// frames in <out>/<stem>_clean.mkv. Throws std::runtime_error with a one-line reason.
HandsSummary make_hands(const HandsOptions& options);

}  // namespace slface_synth
