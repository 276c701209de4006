// Internal: our own inference for dlib's shape predictor (the ensemble-of-regression-trees
// cascade of Kazemi & Sullivan, dlib/image_processing/shape_predictor.h), on flat arrays, with
// the hot loops compiled for baseline x86-64 and for AVX2 and chosen at run time.
//
// The points are bitwise dlib's: every element goes through the same floating-point operations
// in the same order as in dlib (the similarity and unnormalising transforms are dlib's own
// functions; the kernels are compiled with -ffp-contract=off, so no FMA), only many elements at
// a time. tests/landmarks.test.cpp compares them with dlib::shape_predictor on real frames.
//
// The part above SLFACE_SHAPE_KERNELS_ONLY is all that shape_regressor_avx2.cpp sees: plain
// declarations, no inline or template code (that TU is compiled with -mavx2; an inline
// function emitted there could be picked by the linker for the whole library).
#pragma once

#include <cstddef>
#include <cstdint>

namespace slface::detail::shape_kernels {

/// One split node of a regression tree: left when feature[a] - feature[b] > thresh.
struct Split {
    std::uint16_t a;
    std::uint16_t b;
    float thresh;
};

/// One cascade level's feature pixels, to be placed relative to the current shape.
struct PixelJob {
    const float* shape;           ///< current shape, x0 y0 x1 y1 ... (normalised box space)
    const std::uint32_t* anchor;  ///< per pixel, the index of its anchor point in the shape
    const float* dx;              ///< per pixel, its delta from the anchor in the initial shape
    const float* dy;
    std::size_t count;
    float t[4];                 ///< similarity transform initial -> current shape (row major)
    double m[4];                ///< unnormalising transform box -> image (row major) ...
    double b[2];                ///< ... and its offset
    const std::uint8_t* image;  ///< 8-bit grey, `rows` x `cols`, `stride` bytes per row
    std::ptrdiff_t stride;
    long cols;
    long rows;
};

/// One cascade level's forest: `trees` trees of `splits_per_tree` splits (stored with a stride of
/// `split_stride`) and `splits_per_tree + 1` leaves of `dim` floats each.
struct ForestJob {
    const Split* splits;
    std::size_t split_stride;
    std::size_t splits_per_tree;
    const float* leaves;
    std::size_t trees;
    std::size_t dim;
    const float* features;  ///< this level's feature pixel values
};

/// Whether shape_regressor_avx2.cpp was compiled with AVX2 (on x86-64 with GCC or Clang).
extern const bool avx2_built;

/// `values[i]` = the grey value under feature pixel i, 0 outside the image.
void pixel_values_generic(const PixelJob& job, float* values);
void pixel_values_avx2(const PixelJob& job, float* values);

/// The leaf each tree lands in (`trees` of them; no vector instructions: the same code for both).
void leaf_indices(const ForestJob& job, std::uint32_t* leaf_index);

/// `shape += leaf` for every tree, in tree order. `leaf_index` is scratch, `trees` long.
void apply_forest_generic(const ForestJob& job, float* shape, std::uint32_t* leaf_index);
void apply_forest_avx2(const ForestJob& job, float* shape, std::uint32_t* leaf_index);

}  // namespace slface::detail::shape_kernels

#ifndef SLFACE_SHAPE_KERNELS_ONLY

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "slface/core/export.hpp"

namespace slface::detail {

/// The instruction sets the kernels are built for.
enum class Simd { generic, avx2 };

/// Whether this CPU can run `simd`.
SLFACE_API bool simd_supported(Simd simd);

/// The kernels used by default: generic when $SLFACE_SIMD is "generic", else AVX2 when the CPU
/// has it. Decided once per process.
SLFACE_API Simd default_simd();

/// A box in dlib's convention: inclusive corners, whole pixels.
struct ShapeRect {
    long left, top, right, bottom;
};

/// dlib's shape predictor, our inference. The 68-point model takes 65 MB here (its 120,000
/// leaves of 136 floats, one block per cascade level; 72 MB as dlib's nested vectors, read
/// with no more than one tree at a time beside the blocks); a call reads about 4 MB of it.
class SLFACE_API ShapeRegressor {
public:
    /// Reads a dlib shape_predictor file with dlib's deserialisers, one tree at a time, into
    /// flat arrays. Throws Error(ErrorCode::model) when it is unreadable, malformed, or not the
    /// form dlib's trainer writes (every tree as deep as the first).
    explicit ShapeRegressor(const std::string& path);

    std::size_t num_parts() const { return initial_shape_.size() / 2; }

    /// The kernels used by predict(); default_simd() at first (not to be changed while another
    /// thread is in predict). Throws Error(invalid_argument) when the CPU cannot run `simd`.
    void use_simd(Simd simd);
    Simd simd() const { return simd_; }

    /// The shape in `rect` of `gray` (CV_8UC1), as dlib's shape_predictor computes it: `xy`
    /// (2 * num_parts()) receives the image coordinates before dlib rounds them to whole
    /// pixels; `leaves`, when given, the leaf each tree chose, numbered as dlib's
    /// shape_predictor::operator()(img, rect, feats) numbers them (over all trees of all
    /// levels). Thread-safe (const, no shared scratch).
    void predict(const cv::Mat& gray, const ShapeRect& rect, std::vector<double>& xy,
                 std::vector<unsigned long>* leaves = nullptr) const;

    /// As above, rounded as dlib rounds a point (floor(v + 0.5)): exactly dlib's parts.
    void predict_points(const cv::Mat& gray, const ShapeRect& rect, std::vector<long>& xy) const;

private:
    struct Level {
        std::vector<std::uint32_t> anchor;
        std::vector<float> dx, dy;
        std::vector<shape_kernels::Split> splits;  // split_stride per tree
        std::vector<float> leaves;                // (splits_per_tree + 1) * dim per tree
        std::size_t trees = 0;
    };
    void read(std::istream& in, const std::string& path);
    void read_level_trees(std::istream& in, Level& level, std::size_t level_index);
    void check_pixels(const std::string& path) const;

    std::vector<float> initial_shape_;
    std::vector<Level> levels_;
    std::size_t file_bytes_ = 0;  // bounds what a (damaged) size read from the file may reserve
    std::size_t splits_per_tree_ = 0;
    std::size_t split_stride_ = 0;
    Simd simd_ = Simd::generic;
};

/// dlib's own shape_predictor, loaded and run by dlib (the reference the tests and benchmarks
/// compare ShapeRegressor with). Holds a second copy of the model: not for production use.
class SLFACE_API DlibShapePredictor {
public:
    explicit DlibShapePredictor(const std::string& path);
    ~DlibShapePredictor();
    DlibShapePredictor(const DlibShapePredictor&) = delete;
    DlibShapePredictor& operator=(const DlibShapePredictor&) = delete;

    /// dlib's parts, x0 y0 x1 y1 ..., for `rect` in `gray` (CV_8UC1); `leaves`, when given,
    /// the leaf each tree chose (the feature indices of dlib's operator()(img, rect, feats)).
    void predict_points(const cv::Mat& gray, const ShapeRect& rect, std::vector<long>& xy,
                        std::vector<unsigned long>* leaves = nullptr) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace slface::detail

#endif  // SLFACE_SHAPE_KERNELS_ONLY
