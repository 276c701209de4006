// The low-pass filter of the angle tracks (paper 3.2.3: an FIR filter of order five).
#pragma once

#include <optional>
#include <vector>

#include "slface/core/export.hpp"

namespace slface {
inline namespace v1 {

struct SmoothingOptions {
    bool enabled = true;
    int order = 5;        ///< FIR order (order + 1 taps)
    double cutoff = 0.2;  ///< cut-off frequency in cycles per frame, (0, 0.5)
};

/// The taps of a linear-phase windowed-sinc (Hamming) low-pass FIR of `order`, summing to 1.
SLFACE_API std::vector<double> fir_lowpass(int order, double cutoff);

/// The zero-phase kernel: fir_lowpass applied forward and then backward, i.e. its
/// autocorrelation, 2 * order + 1 taps, centred. Applying it is what filtfilt does.
SLFACE_API std::vector<double> zero_phase_kernel(const SmoothingOptions& options);

/// The kernel applied at the centre of `window` (window.size() == kernel.size()). Missing
/// samples (a frame without a face) are left out and the remaining weights renormalised;
/// nullopt when the centre sample itself is missing.
SLFACE_API std::optional<double> filter_at(const std::vector<std::optional<double>>& window,
                                           const std::vector<double>& kernel);

/// The kernel applied along a whole series (the offline form of the same filter).
SLFACE_API std::vector<std::optional<double>> smooth_series(const std::vector<std::optional<double>>& series,
                                                            const SmoothingOptions& options);

}  // namespace v1
}  // namespace slface
