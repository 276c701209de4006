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
    const __m256i a2 = _mm256_slli_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(job.anchor + i)), 1);
    const __m256 lx = _mm256_i32gather_ps(job.shape, a2, 4);
    const __m256 ly = _mm256_i32gather_ps(job.shape + 1, a2, 4);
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

// The leaf each tree of the level lands in, eight trees at a time (every tree is full and
// `depth` deep: the loader checks it).
void leaf_indices(const ForestJob& job, std::uint32_t* leaf_index) {
    std::size_t depth = 0;
    while ((std::size_t(1) << depth) < job.splits_per_tree + 1) ++depth;
    const int* words = reinterpret_cast<const int*>(job.splits);
    const float* thresholds = reinterpret_cast<const float*>(job.splits) + 1;
    const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256i stride = _mm256_set1_epi32(int(job.split_stride)), low16 = _mm256_set1_epi32(0xffff);
    const __m256i two = _mm256_set1_epi32(2), n = _mm256_set1_epi32(int(job.splits_per_tree));
    std::size_t t = 0;
    for (; t + 8 <= job.trees; t += 8) {
        const __m256i base = _mm256_mullo_epi32(_mm256_add_epi32(_mm256_set1_epi32(int(t)), lanes), stride);
        __m256i node = _mm256_setzero_si256();
        for (std::size_t d = 0; d < depth; ++d) {
            const __m256i at = _mm256_add_epi32(base, node);
            const __m256i ab = _mm256_i32gather_epi32(words, at, 8);
            const __m256 thresh = _mm256_i32gather_ps(thresholds, at, 8);
            const __m256 fa = _mm256_i32gather_ps(job.features, _mm256_and_si256(ab, low16), 4);
            const __m256 fb = _mm256_i32gather_ps(job.features, _mm256_srli_epi32(ab, 16), 4);
            // left (2i + 1) when fa - fb > thresh, else right (2i + 2); the mask is -1 or 0.
            const __m256i left = _mm256_castps_si256(_mm256_cmp_ps(_mm256_sub_ps(fa, fb), thresh, _CMP_GT_OQ));
            node = _mm256_add_epi32(_mm256_add_epi32(_mm256_slli_epi32(node, 1), two), left);
        }
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(leaf_index + t), _mm256_sub_epi32(node, n));
    }
    for (; t < job.trees; ++t) {
        const Split* s = job.splits + t * job.split_stride;
        std::size_t i = 0;
        while (i < job.splits_per_tree)
            i = 2 * i + 1 + !(job.features[s[i].a] - job.features[s[i].b] > s[i].thresh);
        leaf_index[t] = std::uint32_t(i - job.splits_per_tree);
    }
}

// shape += leaf over the trees with the shape in V registers (V * 8 == dim).
template <int V>
void accumulate_in_registers(const ForestJob& job, const std::uint32_t* leaf_index, float* shape) {
    __m256 acc[V];
    for (int v = 0; v < V; ++v) acc[v] = _mm256_loadu_ps(shape + 8 * v);
    const std::size_t per_tree = (job.splits_per_tree + 1) * job.dim;
    for (std::size_t t = 0; t < job.trees; ++t) {
        const float* leaf = job.leaves + t * per_tree + std::size_t(leaf_index[t]) * job.dim;
        for (int v = 0; v < V; ++v) acc[v] = _mm256_add_ps(acc[v], _mm256_loadu_ps(leaf + 8 * v));
    }
    for (int v = 0; v < V; ++v) _mm256_storeu_ps(shape + 8 * v, acc[v]);
}

void accumulate(const ForestJob& job, const std::uint32_t* leaf_index, float* shape) {
    const std::size_t per_tree = (job.splits_per_tree + 1) * job.dim;
    const std::size_t dim8 = job.dim & ~std::size_t(7);
    for (std::size_t t = 0; t < job.trees; ++t) {
        const float* leaf = job.leaves + t * per_tree + std::size_t(leaf_index[t]) * job.dim;
        for (std::size_t k = 0; k < dim8; k += 8)
            _mm256_storeu_ps(shape + k, _mm256_add_ps(_mm256_loadu_ps(shape + k), _mm256_loadu_ps(leaf + k)));
        for (std::size_t k = dim8; k < job.dim; ++k) shape[k] += leaf[k];
    }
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
