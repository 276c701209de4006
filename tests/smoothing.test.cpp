#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "slface/core/smoothing.hpp"
#include "slface/core/types.hpp"

using namespace slface;

TEST_CASE("the order-5 low-pass has 6 symmetric taps summing to one") {
    const auto h = fir_lowpass(5, 0.2);
    REQUIRE(h.size() == 6);
    CHECK(std::accumulate(h.begin(), h.end(), 0.0) == Approx(1.0));
    for (std::size_t i = 0; i < h.size(); ++i) CHECK(h[i] == Approx(h[h.size() - 1 - i]));
}

TEST_CASE("the zero-phase kernel is the forward-backward filter: 11 symmetric taps") {
    const auto k = zero_phase_kernel({true, 5, 0.2});
    REQUIRE(k.size() == 11);
    CHECK(std::accumulate(k.begin(), k.end(), 0.0) == Approx(1.0));
    for (std::size_t i = 0; i < k.size(); ++i) CHECK(k[i] == Approx(k[k.size() - 1 - i]));
    CHECK(zero_phase_kernel({false, 5, 0.2}) == std::vector<double>{1.0});
}

TEST_CASE("smoothing keeps a constant and a ramp, and damps fast jitter") {
    std::vector<std::optional<double>> constant(40, 7.5), ramp, jitter;
    for (int i = 0; i < 40; ++i) {
        ramp.push_back(0.5 * i);
        jitter.push_back(10.0 + ((i % 2) ? 3.0 : -3.0));  // the Nyquist frequency
    }
    const SmoothingOptions opts;
    for (const auto& v : smooth_series(constant, opts)) CHECK(*v == Approx(7.5));
    const auto r = smooth_series(ramp, opts);
    for (int i = 5; i < 35; ++i) CHECK(*r[std::size_t(i)] == Approx(0.5 * i).margin(1e-9));  // no delay: zero phase
    const auto j = smooth_series(jitter, opts);
    for (int i = 5; i < 35; ++i) CHECK(std::abs(*j[std::size_t(i)] - 10.0) < 0.5);
}

TEST_CASE("gaps stay gaps and do not pull their neighbours") {
    std::vector<std::optional<double>> s(30, 20.0);
    for (int i = 12; i < 16; ++i) s[std::size_t(i)] = std::nullopt;
    const auto out = smooth_series(s, {});
    for (int i = 0; i < 30; ++i) {
        if (i >= 12 && i < 16)
            CHECK_FALSE(out[std::size_t(i)].has_value());
        else
            CHECK(*out[std::size_t(i)] == Approx(20.0));
    }
}

TEST_CASE("bad filter parameters are refused") {
    CHECK_THROWS_AS(fir_lowpass(5, 0.0), Error);
    CHECK_THROWS_AS(fir_lowpass(5, 0.5), Error);
    CHECK_THROWS_AS(fir_lowpass(-1, 0.2), Error);
    CHECK_THROWS_AS(filter_at({1.0, 2.0}, {1.0}), Error);
}
