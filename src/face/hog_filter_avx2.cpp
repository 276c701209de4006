// The HOG detector's separable filter for AVX2 (src/face/hog_filter.hpp). This TU alone is
// compiled with -mavx2 (never -mfma) and -ffp-contract=off and includes nothing but that
// header and the intrinsics. The blocks of eight columns, their three running sums, the order
// of the additions and the scalar tail are those of dlib's float_spatially_filter_image_separable.
#include "face/hog_filter.hpp"

#if defined(__AVX2__)
#include <immintrin.h>

namespace slface::detail::hog_kernels {

const bool avx2_built = true;

void separable_filter_avx2(const SeparableJob& job) {
    const long nr = job.nr, nc = job.nc, rn = job.row_n, cn = job.col_n;
    const long first_row = cn / 2, first_col = rn / 2;
    const long last_row = nr - (cn - 1) / 2, last_col = nc - (rn - 1) / 2;
    const float* in = job.in;
    float* scratch = job.scratch;
    float* out = job.out;
    const float* rf = job.row;
    const float* cf = job.col;

    // The row filter, on every row.
    for (long r = 0; r < nr; ++r) {
        const float* src = in + r * nc;  // column c's taps start at src[c - first_col]
        float* dst = scratch + r * nc;
        long c = first_col;
        for (; c < last_col - 7; c += 8) {
            const float* s = src + (c - first_col);
            __m256 temp = _mm256_setzero_ps(), temp2 = _mm256_setzero_ps(), temp3 = _mm256_setzero_ps();
            long n = 0;
            for (; n < rn - 2; n += 3) {
                temp = _mm256_add_ps(temp, _mm256_mul_ps(_mm256_loadu_ps(s + n), _mm256_set1_ps(rf[n])));
                temp2 = _mm256_add_ps(temp2, _mm256_mul_ps(_mm256_loadu_ps(s + n + 1), _mm256_set1_ps(rf[n + 1])));
                temp3 = _mm256_add_ps(temp3, _mm256_mul_ps(_mm256_loadu_ps(s + n + 2), _mm256_set1_ps(rf[n + 2])));
            }
            for (; n < rn; ++n) temp = _mm256_add_ps(temp, _mm256_mul_ps(_mm256_loadu_ps(s + n), _mm256_set1_ps(rf[n])));
            temp = _mm256_add_ps(temp, _mm256_add_ps(temp2, temp3));
            _mm256_storeu_ps(dst + c, temp);
        }
        for (; c < last_col; ++c) {
            float temp = 0;
            for (long n = 0; n < rn; ++n) temp += src[c - first_col + n] * rf[n];
            dst[c] = temp;
        }
    }

    // The column filter, on the rows within its reach.
    for (long r = first_row; r < last_row; ++r) {
        const float* src = scratch + (r - first_row) * nc;
        float* dst = out + r * nc;
        long c = first_col;
        for (; c < last_col - 7; c += 8) {
            __m256 temp = _mm256_setzero_ps(), temp2 = _mm256_setzero_ps(), temp3 = _mm256_setzero_ps();
            long m = 0;
            for (; m < cn - 2; m += 3) {
                temp = _mm256_add_ps(temp, _mm256_mul_ps(_mm256_loadu_ps(src + m * nc + c), _mm256_set1_ps(cf[m])));
                temp2 = _mm256_add_ps(temp2, _mm256_mul_ps(_mm256_loadu_ps(src + (m + 1) * nc + c), _mm256_set1_ps(cf[m + 1])));
                temp3 = _mm256_add_ps(temp3, _mm256_mul_ps(_mm256_loadu_ps(src + (m + 2) * nc + c), _mm256_set1_ps(cf[m + 2])));
            }
            for (; m < cn; ++m)
                temp = _mm256_add_ps(temp, _mm256_mul_ps(_mm256_loadu_ps(src + m * nc + c), _mm256_set1_ps(cf[m])));
            temp = _mm256_add_ps(temp, _mm256_add_ps(temp2, temp3));
            if (job.add_to) temp = _mm256_add_ps(temp, _mm256_loadu_ps(dst + c));
            _mm256_storeu_ps(dst + c, temp);
        }
        for (; c < last_col; ++c) {
            float temp = 0;
            for (long m = 0; m < cn; ++m) temp += src[m * nc + c] * cf[m];
            if (job.add_to) dst[c] += temp;
            else dst[c] = temp;
        }
    }
}

}  // namespace slface::detail::hog_kernels

#else

namespace slface::detail::hog_kernels {
const bool avx2_built = false;
void separable_filter_avx2(const SeparableJob&) {}
}  // namespace slface::detail::hog_kernels

#endif
