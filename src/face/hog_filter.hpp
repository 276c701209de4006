// Internal: the separable filter of dlib's HOG detector (dlib's
// float_spatially_filter_image_separable, as apply_filters_to_fhog calls it once per feature
// plane and filter rank), compiled for AVX2 in its own TU and chosen at run time.
//
// Every output element goes through the same floating-point operations in the same order as in
// dlib's SSE2 build: dlib computes eight columns at a time (simd8f, two SSE registers in a
// baseline x86-64 build) with three running sums, then the last columns one by one; the AVX2
// kernel keeps those blocks, those sums and that order, eight lanes in one register, and the
// same scalar tail. Compiled with -ffp-contract=off and without -mfma: no fused multiply-add.
// tests/tracking.test.cpp holds the detector built on it to dlib's own object_detector.
//
// Plain declarations only (no inline or template code): hog_filter_avx2.cpp, compiled with
// -mavx2, includes this header alone, so nothing emitted there with AVX2 instructions can be
// picked by the linker for code that runs on plain x86-64.
#pragma once

namespace slface::detail::hog_kernels {

/// One separable filter over one feature plane: `out` (nr x nc, rows contiguous) gets, inside
/// the filter's reach, the row filter then the column filter applied to `in` (nr x nc), written
/// or (`add_to`) added; `scratch` holds nr x nc floats. The border outside the reach is left as
/// it is (the caller zeroes it on a first write, as dlib does).
struct SeparableJob {
    const float* in;
    long nr;
    long nc;
    const float* row;  ///< the row filter, `row_n` taps
    long row_n;
    const float* col;  ///< the column filter, `col_n` taps
    long col_n;
    float* scratch;
    float* out;
    bool add_to;
};

/// Whether hog_filter_avx2.cpp was compiled with AVX2.
extern const bool avx2_built;

void separable_filter_avx2(const SeparableJob& job);

}  // namespace slface::detail::hog_kernels
