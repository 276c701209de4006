// The shape predictor's kernels for AVX2. This TU alone is compiled with -mavx2 (never -mfma)
// and -ffp-contract=off; it includes nothing but the kernels' plain declarations and the
// intrinsics, so no inline or template code from elsewhere is emitted here with AVX2
// instructions. Every element goes through the same operations, in the same order, as in
// pixel_values_generic and apply_forest_generic (shape_regressor.cpp): the results are equal
// to the bit.
#define SLFACE_SHAPE_KERNELS_ONLY
#include "face/shape_regressor.hpp"

#if defined(__AVX2__)
#include <immintrin.h>

namespace slface::detail::shape_kernels {

const bool avx2_built = true;

namespace {

// Eight feature pixels from `i`: their offsets in the image, -1 outside it.
void pixel_offsets8(const PixelJob& job, std::size_t i, int* offsets) {
    // The anchors' coordinates by scalar loads (faster than two gathers on AMD Zen).
    const std::uint32_t* an = job.anchor + i;
    const float* sh = job.shape;
    const __m256 lx = _mm256_setr_ps(sh[2 * an[0]], sh[2 * an[1]], sh[2 * an[2]], sh[2 * an[3]], sh[2 * an[4]],
                                     sh[2 * an[5]], sh[2 * an[6]], sh[2 * an[7]]);
    const __m256 ly = _mm256_setr_ps(sh[2 * an[0] + 1], sh[2 * an[1] + 1], sh[2 * an[2] + 1], sh[2 * an[3] + 1],
                                     sh[2 * an[4] + 1], sh[2 * an[5] + 1], sh[2 * an[6] + 1], sh[2 * an[7] + 1]);
    const __m256 dx = _mm256_loadu_ps(job.dx + i), dy = _mm256_loadu_ps(job.dy + i);
    const __m256 qx = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(job.t[0]), dx),
                                                  _mm256_mul_ps(_mm256_set1_ps(job.t[1]), dy)), lx);
    const __m256 qy = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(job.t[2]), dx),
                                                  _mm256_mul_ps(_mm256_set1_ps(job.t[3]), dy)), ly);
    const __m256d m0 = _mm256_set1_pd(job.m[0]), m1 = _mm256_set1_pd(job.m[1]);
    const __m256d m2 = _mm256_set1_pd(job.m[2]), m3 = _mm256_set1_pd(job.m[3]);
    const __m256d half = _mm256_set1_pd(0.5), zero = _mm256_setzero_pd();
    const __m256d right = _mm256_set1_pd(double(job.cols - 1)), bottom = _mm256_set1_pd(double(job.rows - 1));
    for (int h = 0; h < 2; ++h) {
        const __m256d x = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(qx, 1) : _mm256_castps256_ps128(qx));
        const __m256d y = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(qy, 1) : _mm256_castps256_ps128(qy));
        const __m256d px = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m0, x), _mm256_mul_pd(m1, y)), _mm256_set1_pd(job.b[0]));
        const __m256d py = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m2, x), _mm256_mul_pd(m3, y)), _mm256_set1_pd(job.b[1]));
        const __m256d rx = _mm256_floor_pd(_mm256_add_pd(px, half)), ry = _mm256_floor_pd(_mm256_add_pd(py, half));
        const __m256d inside = _mm256_and_pd(
            _mm256_and_pd(_mm256_cmp_pd(rx, zero, _CMP_GE_OQ), _mm256_cmp_pd(rx, right, _CMP_LE_OQ)),
            _mm256_and_pd(_mm256_cmp_pd(ry, zero, _CMP_GE_OQ), _mm256_cmp_pd(ry, bottom, _CMP_LE_OQ)));
        // Inside the image y * stride + x is a whole number below 2^31: exact as a double.
        const __m256d offset = _mm256_add_pd(_mm256_mul_pd(ry, _mm256_set1_pd(double(job.stride))), rx);
        const __m256d masked = _mm256_blendv_pd(_mm256_set1_pd(-1.0), offset, inside);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(offsets + 4 * h), _mm256_cvttpd_epi32(masked));
    }
}

// The leaf tree `t` landed in.
const float* leaf_of(const ForestJob& job, const std::uint32_t* leaf_index, std::size_t t) {
    return job.leaves + (t * (job.splits_per_tree + 1) + leaf_index[t]) * job.dim;
}

// The leaves (65 MB) come mostly from the L3 cache or memory: each is asked for this many trees
// before it is added. (The prefetches are written out in the loops: GCC 12 drops a function
// that only prefetches, as if it had no effect.)
constexpr std::size_t prefetch_ahead = 16;

// shape += leaf, four trees at a time: per element ((((s + l0) + l1) + l2) + l3), the order of
// dlib's one tree at a time, with a quarter of the stores; eight elements at once.
void accumulate(const ForestJob& job, const std::uint32_t* leaf_index, float* shape) {
    const std::size_t dim8 = job.dim & ~std::size_t(7), bytes = job.dim * sizeof(float);
    std::size_t t = 0;
    for (; t < job.trees; t += 4) {
        for (std::size_t u = t + prefetch_ahead; u < t + prefetch_ahead + 4 && u < job.trees; ++u) {
            const char* p = reinterpret_cast<const char*>(leaf_of(job, leaf_index, u));
            for (std::size_t off = 0; off < bytes; off += 64) _mm_prefetch(p + off, _MM_HINT_T0);
            _mm_prefetch(p + bytes - 1, _MM_HINT_T0);
        }
        if (t + 4 > job.trees) break;
        const float* l0 = leaf_of(job, leaf_index, t);
        const float* l1 = leaf_of(job, leaf_index, t + 1);
        const float* l2 = leaf_of(job, leaf_index, t + 2);
        const float* l3 = leaf_of(job, leaf_index, t + 3);
        for (std::size_t k = 0; k < dim8; k += 8) {
            __m256 s = _mm256_add_ps(_mm256_loadu_ps(shape + k), _mm256_loadu_ps(l0 + k));
            s = _mm256_add_ps(s, _mm256_loadu_ps(l1 + k));
            s = _mm256_add_ps(s, _mm256_loadu_ps(l2 + k));
            _mm256_storeu_ps(shape + k, _mm256_add_ps(s, _mm256_loadu_ps(l3 + k)));
        }
        for (std::size_t k = dim8; k < job.dim; ++k) shape[k] = (((shape[k] + l0[k]) + l1[k]) + l2[k]) + l3[k];
    }
    for (; t < job.trees; ++t) {
        const float* leaf = leaf_of(job, leaf_index, t);
        for (std::size_t k = 0; k < job.dim; ++k) shape[k] += leaf[k];
    }
}

// shape += leaf over the trees, one at a time, the shape in V vectors (V * 8 == dim; GCC keeps
// them on the stack and adds two trees per pass, faster here than four trees at a time).
template <int V>
void accumulate_in_registers(const ForestJob& job, const std::uint32_t* leaf_index, float* shape) {
    __m256 acc[V];
    for (int v = 0; v < V; ++v) acc[v] = _mm256_loadu_ps(shape + 8 * v);
    for (std::size_t t = 0; t < job.trees; ++t) {
        if (t + prefetch_ahead < job.trees) {
            const char* p = reinterpret_cast<const char*>(leaf_of(job, leaf_index, t + prefetch_ahead));
            for (int off = 0; off < V * 32; off += 64) _mm_prefetch(p + off, _MM_HINT_T0);
            _mm_prefetch(p + V * 32 - 1, _MM_HINT_T0);
        }
        const float* leaf = leaf_of(job, leaf_index, t);
        for (int v = 0; v < V; ++v) acc[v] = _mm256_add_ps(acc[v], _mm256_loadu_ps(leaf + 8 * v));
    }
    for (int v = 0; v < V; ++v) _mm256_storeu_ps(shape + 8 * v, acc[v]);
}
}  // namespace

void pixel_values_avx2(const PixelJob& job, float* values) {
    // 32-bit offsets: images of 2 GB or more take the generic path.
    if (double(job.rows) * double(job.stride) >= 2147483647.0) return pixel_values_generic(job, values);
    alignas(32) int offsets[8];
    std::size_t i = 0;
    for (; i + 8 <= job.count; i += 8) {
        pixel_offsets8(job, i, offsets);
        for (int j = 0; j < 8; ++j) values[i + j] = offsets[j] >= 0 ? float(job.image[offsets[j]]) : 0.0f;
    }
    if (i < job.count) {
        PixelJob tail = job;
        tail.anchor += i;
        tail.dx += i;
        tail.dy += i;
        tail.count -= i;
        pixel_values_generic(tail, values + i);
    }
}

void apply_forest_avx2(const ForestJob& job, float* shape, std::uint32_t* leaf_index) {
    leaf_indices(job, leaf_index);
    if (job.dim == 136)  // dlib's 68 points
        accumulate_in_registers<17>(job, leaf_index, shape);
    else
        accumulate(job, leaf_index, shape);
}

}  // namespace slface::detail::shape_kernels

#else  // built without AVX2 (not x86-64): simd_supported(Simd::avx2) is false, never called

namespace slface::detail::shape_kernels {
const bool avx2_built = false;
void pixel_values_avx2(const PixelJob& job, float* values) { pixel_values_generic(job, values); }
void apply_forest_avx2(const ForestJob& job, float* shape, std::uint32_t* leaf_index) {
    apply_forest_generic(job, shape, leaf_index);
}
}  // namespace slface::detail::shape_kernels

#endif
