// Private to the library: a scope's wall-clock time added to a running total (the stage
// timings of FrameStream::timings() and FaceTracker::*_detection_seconds()).
#pragma once

#include <chrono>

namespace slface::detail {

/// Adds the seconds from its construction to its destruction to `total`.
class Stopwatch {
public:
    explicit Stopwatch(double& total) : total_(total), start_(std::chrono::steady_clock::now()) {}
    ~Stopwatch() { total_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
    Stopwatch(const Stopwatch&) = delete;
    Stopwatch& operator=(const Stopwatch&) = delete;

private:
    double& total_;
    std::chrono::steady_clock::time_point start_;
};

}  // namespace slface::detail
