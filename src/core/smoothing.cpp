#include "slface/core/smoothing.hpp"

#include <cmath>

#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {

std::vector<double> fir_lowpass(int order, double cutoff) {
    if (order < 0 || order > 200) throw Error(ErrorCode::invalid_argument, "FIR order must be in 0..200");
    if (!(cutoff > 0.0 && cutoff < 0.5))
        throw Error(ErrorCode::invalid_argument, "FIR cut-off must be in (0, 0.5) cycles per frame");
    const int taps = order + 1;
    std::vector<double> h(static_cast<std::size_t>(taps));
    const double centre = order / 2.0;
    double sum = 0.0;
    for (int n = 0; n < taps; ++n) {
        const double t = n - centre;
        const double sinc = t == 0.0 ? 2.0 * cutoff : std::sin(2.0 * M_PI * cutoff * t) / (M_PI * t);
        const double hamming = order == 0 ? 1.0 : 0.54 - 0.46 * std::cos(2.0 * M_PI * n / order);
        h[n] = sinc * hamming;
        sum += h[n];
    }
    for (double& v : h) v /= sum;
    return h;
}

std::vector<double> zero_phase_kernel(const SmoothingOptions& options) {
    if (!options.enabled) return {1.0};
    const std::vector<double> h = fir_lowpass(options.order, options.cutoff);
    // Forward then backward filtering is convolution with h and with h reversed.
    const std::size_t n = h.size();
    std::vector<double> k(2 * n - 1, 0.0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) k[i + (n - 1 - j)] += h[i] * h[j];
    return k;
}

std::optional<double> filter_at(const std::vector<std::optional<double>>& window, const std::vector<double>& kernel) {
    if (window.size() != kernel.size() || window.empty())
        throw Error(ErrorCode::invalid_argument, "filter window and kernel differ in length");
    if (!window[window.size() / 2]) return std::nullopt;
    double acc = 0.0, weight = 0.0;
    for (std::size_t i = 0; i < window.size(); ++i) {
        if (!window[i]) continue;
        acc += kernel[i] * *window[i];
        weight += kernel[i];
    }
    // Near a gap the remaining taps may sum to little (the Hamming sinc has small negative
    // lobes); then the sample is better left as it was.
    if (weight < 0.5) return window[window.size() / 2];
    return acc / weight;
}

std::vector<std::optional<double>> smooth_series(const std::vector<std::optional<double>>& series,
                                                 const SmoothingOptions& options) {
    const std::vector<double> kernel = zero_phase_kernel(options);
    const long half = long(kernel.size() / 2);
    std::vector<std::optional<double>> out(series.size());
    std::vector<std::optional<double>> window(kernel.size());
    for (long i = 0; i < long(series.size()); ++i) {
        for (long k = -half; k <= half; ++k) {
            const long j = i + k;
            window[std::size_t(k + half)] = (j >= 0 && j < long(series.size())) ? series[std::size_t(j)] : std::nullopt;
        }
        out[std::size_t(i)] = filter_at(window, kernel);
    }
    return out;
}

}  // namespace v1
}  // namespace slface
