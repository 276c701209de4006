#include "face/shape_regressor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <dlib/image_processing/shape_predictor.h>
#include <dlib/opencv/cv_image.h>
#include <dlib/serialize.h>

#include "slface/core/types.hpp"

// This TU is compiled without -mavx2 (and with -ffp-contract=off); the AVX2 kernels are in
// shape_regressor_avx2.cpp.

namespace slface::detail {

namespace shape_kernels {

void pixel_values_generic(const PixelJob& job, float* values) {
    const float* t = job.t;
    const double* m = job.m;
    const double right = double(job.cols - 1), bottom = double(job.rows - 1);
    constexpr std::size_t block = 64;  // the offsets of a block first, then its pixels (loads in flight together)
    std::ptrdiff_t offsets[block];
    for (std::size_t start = 0; start < job.count; start += block) {
        const std::size_t n = std::min(block, job.count - start);
        for (std::size_t j = 0; j < n; ++j) {
            // dlib: point p = tform_to_img(tform * delta + location(current_shape, anchor)), the
            // float 2x2 product first, then the double affine map, then rounding to a point.
            const std::size_t i = start + j;
            const std::uint32_t a = job.anchor[i];
            const float qx = (t[0] * job.dx[i] + t[1] * job.dy[i]) + job.shape[2 * a];
            const float qy = (t[2] * job.dx[i] + t[3] * job.dy[i]) + job.shape[2 * a + 1];
            const double px = (m[0] * double(qx) + m[1] * double(qy)) + job.b[0];
            const double py = (m[2] * double(qx) + m[3] * double(qy)) + job.b[1];
            const double x = std::floor(px + 0.5), y = std::floor(py + 0.5);
            // dlib's area.contains(p) on the rounded point (as doubles: the same answer for every
            // value, including those no long can hold and NaN, both outside).
            const bool inside = x >= 0.0 && x <= right && y >= 0.0 && y <= bottom;
            offsets[j] = inside ? std::ptrdiff_t(y) * job.stride + std::ptrdiff_t(x) : -1;
        }
        for (std::size_t j = 0; j < n; ++j) values[start + j] = offsets[j] >= 0 ? float(job.image[offsets[j]]) : 0.0f;
    }
}

// Eight trees in step: independent chains of loads for the out-of-order core (AVX2 gathers are
// slower, on AMD Zen at least). Every tree is full and `depth` deep (the loader checks it), so
// this is dlib's walk: left (2i + 1) when feature[a] - feature[b] > thresh, else right.
void leaf_indices(const ForestJob& job, std::uint32_t* leaf_index) {
    const std::size_t n = job.splits_per_tree;
    std::size_t depth = 0;
    while ((std::size_t(1) << depth) < n + 1) ++depth;
    std::size_t t = 0;
    for (; t + 8 <= job.trees; t += 8) {
        std::size_t node[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        for (std::size_t d = 0; d < depth; ++d)
            for (int j = 0; j < 8; ++j) {
                const Split& s = job.splits[(t + j) * job.split_stride + node[j]];
                node[j] = 2 * node[j] + 1 + !(job.features[s.a] - job.features[s.b] > s.thresh);
            }
        for (int j = 0; j < 8; ++j) leaf_index[t + j] = std::uint32_t(node[j] - n);
    }
    for (; t < job.trees; ++t) {
        const Split* s = job.splits + t * job.split_stride;
        std::size_t i = 0;
        while (i < n) i = 2 * i + 1 + !(job.features[s[i].a] - job.features[s[i].b] > s[i].thresh);
        leaf_index[t] = std::uint32_t(i - n);
    }
}

namespace {

// shape += leaf, four trees at a time: per element ((((s + l0) + l1) + l2) + l3), the order of
// dlib's one tree at a time, with a quarter of the stores. `Dim` > 0: the shape's size known
// when compiling (dlib's 68 points), 0: job.dim.
template <std::size_t Dim>
void accumulate_generic(const ForestJob& job, const std::uint32_t* leaf_index, float* shape) {
    const std::size_t dim = Dim ? Dim : job.dim, per_tree = (job.splits_per_tree + 1) * dim;
    const auto leaf_of = [&](std::size_t t) { return job.leaves + t * per_tree + std::size_t(leaf_index[t]) * dim; };
    constexpr std::size_t ahead = 16;  // the leaves (65 MB) come from L3 or memory: ask early
    std::size_t t = 0;
    for (; t + 4 <= job.trees; t += 4) {
#if defined(__GNUC__) || defined(__clang__)
        // (Written out here: GCC 12 drops a function that only prefetches, as if it did nothing.)
        for (std::size_t u = t + ahead; u < std::min(t + ahead + 4, job.trees); ++u) {
            const char* p = reinterpret_cast<const char*>(leaf_of(u));
            for (std::size_t off = 0; off < dim * sizeof(float); off += 64) __builtin_prefetch(p + off);
            __builtin_prefetch(p + dim * sizeof(float) - 1);
        }
#endif
        const float *l0 = leaf_of(t), *l1 = leaf_of(t + 1), *l2 = leaf_of(t + 2), *l3 = leaf_of(t + 3);
        for (std::size_t k = 0; k < dim; ++k) shape[k] = (((shape[k] + l0[k]) + l1[k]) + l2[k]) + l3[k];
    }
    for (; t < job.trees; ++t) {
        const float* leaf = leaf_of(t);
        for (std::size_t k = 0; k < dim; ++k) shape[k] += leaf[k];
    }
}

}  // namespace

void apply_forest_generic(const ForestJob& job, float* shape, std::uint32_t* leaf_index) {
    leaf_indices(job, leaf_index);
    if (job.dim == 136)  // dlib's 68 points
        accumulate_generic<136>(job, leaf_index, shape);
    else
        accumulate_generic<0>(job, leaf_index, shape);
}

}  // namespace shape_kernels

namespace {

bool cpu_has_avx2() {
#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
    return shape_kernels::avx2_built && __builtin_cpu_supports("avx2");
#else
    return false;
#endif
}

[[noreturn]] void malformed(const std::string& path, const std::string& what) {
    throw Error(ErrorCode::model, path + ": not a dlib shape predictor (" + what + ")");
}

dlib::rectangle dlib_rect(const ShapeRect& r) { return dlib::rectangle(r.left, r.top, r.right, r.bottom); }

void require_gray(const cv::Mat& gray) {
    if (gray.empty() || gray.type() != CV_8UC1)
        throw Error(ErrorCode::invalid_argument, "the shape predictor needs a non-empty 8-bit grey image");
}

void round_points(const std::vector<double>& xy, std::vector<long>& out) {
    out.resize(xy.size());
    for (std::size_t i = 0; i < xy.size(); ++i) out[i] = static_cast<long>(std::floor(xy[i] + 0.5));  // as dlib::point
}

}  // namespace

bool simd_supported(Simd simd) { return simd == Simd::generic || cpu_has_avx2(); }

Simd default_simd() {
    static const Simd chosen = [] {
        const char* env = std::getenv("SLFACE_SIMD");
        if (env && std::strcmp(env, "generic") == 0) return Simd::generic;
        return cpu_has_avx2() ? Simd::avx2 : Simd::generic;
    }();
    return chosen;
}

// ------------------------------------------------------------------------------------ loading

ShapeRegressor::ShapeRegressor(const std::string& path) : simd_(default_simd()) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::model, path + ": cannot open the shape predictor");
    std::error_code ec;
    file_bytes_ = std::size_t(std::filesystem::file_size(path, ec));
    try {
        read(in, path);
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {  // dlib's serialization_error, or a huge size read from garbage
        malformed(path, e.what());
    }
    check_pixels(path);
}

// The fields of dlib's deserialize(shape_predictor&), in its order, read with its deserialisers;
// only the forests are read one tree at a time, straight into the flat arrays.
void ShapeRegressor::read(std::istream& in, const std::string& path) {
    int version = 0;
    dlib::deserialize(version, in);
    if (version != 1) malformed(path, "unexpected version " + std::to_string(version));
    dlib::matrix<float, 0, 1> initial;
    dlib::deserialize(initial, in);
    if (initial.size() < 2 || initial.size() % 2 != 0) malformed(path, "bad initial shape");
    initial_shape_.assign(initial.begin(), initial.end());

    unsigned long levels = 0;
    dlib::deserialize(levels, in);
    if (levels > 10000) malformed(path, std::to_string(levels) + " cascade levels");
    levels_.resize(levels);
    for (std::size_t l = 0; l < levels; ++l) read_level_trees(in, levels_[l], l);

    std::vector<std::vector<unsigned long>> anchors;
    std::vector<std::vector<dlib::vector<float, 2>>> deltas;
    dlib::deserialize(anchors, in);
    dlib::deserialize(deltas, in);
    if (anchors.size() != levels || deltas.size() != levels) malformed(path, "pixel lists do not match the cascade");
    for (std::size_t l = 0; l < levels; ++l) {
        if (anchors[l].size() != deltas[l].size()) malformed(path, "anchors and deltas differ in number");
        Level& level = levels_[l];
        for (const unsigned long a : anchors[l]) {
            if (a >= num_parts()) malformed(path, "a pixel anchored to a point past the shape");
            level.anchor.push_back(std::uint32_t(a));
        }
        for (const auto& d : deltas[l]) {
            level.dx.push_back(d.x());
            level.dy.push_back(d.y());
        }
    }
}

void ShapeRegressor::read_level_trees(std::istream& in, Level& level, std::size_t level_index) {
    unsigned long trees = 0;
    dlib::deserialize(trees, in);
    if (trees > 1000000) throw dlib::serialization_error(std::to_string(trees) + " trees in one level");
    dlib::impl::regression_tree tree;
    const std::size_t dim = initial_shape_.size();
    for (std::size_t t = 0; t < trees; ++t) {
        deserialize(tree, in);  // (a hidden friend: found by ADL only)
        const std::size_t n = tree.splits.size();
        if (level_index == 0 && t == 0) {
            // dlib's trainer makes every tree full and as deep as the others (tree_depth).
            if (n > (1u << 20) || (n & (n + 1)) != 0) throw dlib::serialization_error("a tree that is not full");
            splits_per_tree_ = n;
            split_stride_ = n + 1;
        }
        if (n != splits_per_tree_ || tree.leaf_values.size() != n + 1)
            throw dlib::serialization_error("trees of different depths (not supported)");
        if (t == 0) {  // (a dlib float takes 4 bytes or more in the file)
            level.splits.reserve(std::min(trees * split_stride_, file_bytes_ / 4));
            level.leaves.reserve(std::min(trees * (n + 1) * dim, file_bytes_ / 4));
        }
        for (const auto& s : tree.splits) {
            if (s.idx1 > 0xffff || s.idx2 > 0xffff) throw dlib::serialization_error("a split on a pixel past 65535");
            level.splits.push_back({std::uint16_t(s.idx1), std::uint16_t(s.idx2), s.thresh});
        }
        level.splits.resize(level.splits.size() + (split_stride_ - n), shape_kernels::Split{0, 0, 0.0f});
        for (const auto& leaf : tree.leaf_values) {
            if (std::size_t(leaf.size()) != dim) throw dlib::serialization_error("a leaf not the size of the shape");
            level.leaves.insert(level.leaves.end(), leaf.begin(), leaf.end());
        }
    }
    level.trees = trees;
}

void ShapeRegressor::check_pixels(const std::string& path) const {
    for (const Level& level : levels_)
        for (const auto& s : level.splits)
            if (s.a >= level.anchor.size() || s.b >= level.anchor.size())
                malformed(path, "a split on a pixel past the level's pixels");
}

void ShapeRegressor::use_simd(Simd simd) {
    if (!simd_supported(simd)) throw Error(ErrorCode::invalid_argument, "this CPU cannot run the AVX2 kernels");
    simd_ = simd;
}

// ------------------------------------------------------------------------------------ inference

void ShapeRegressor::predict(const cv::Mat& gray, const ShapeRect& rect, std::vector<double>& xy,
                             std::vector<unsigned long>* leaves) const {
    require_gray(gray);
    using namespace shape_kernels;
    const bool avx2 = simd_ == Simd::avx2;
    const dlib::point_transform_affine to_image = dlib::impl::unnormalizing_tform(dlib_rect(rect));
    const std::size_t parts = num_parts();
    std::vector<dlib::vector<float, 2>> from(parts), to(parts);
    for (std::size_t i = 0; i < parts; ++i) from[i] = {initial_shape_[2 * i], initial_shape_[2 * i + 1]};
    std::vector<float> shape(initial_shape_), features;
    std::vector<std::uint32_t> leaf_index;
    if (leaves) leaves->clear();

    PixelJob pixels{};
    pixels.image = gray.ptr<std::uint8_t>();
    pixels.stride = std::ptrdiff_t(gray.step[0]);
    pixels.cols = gray.cols;
    pixels.rows = gray.rows;
    for (int k = 0; k < 4; ++k) pixels.m[k] = to_image.get_m()(k / 2, k % 2);
    pixels.b[0] = to_image.get_b().x();
    pixels.b[1] = to_image.get_b().y();
    for (const Level& level : levels_) {
        // dlib: find_tform_between_shapes(initial_shape, current_shape), as floats.
        dlib::matrix<float, 2, 2> tform = dlib::identity_matrix<float>(2);
        if (parts > 1) {
            for (std::size_t i = 0; i < parts; ++i) to[i] = {shape[2 * i], shape[2 * i + 1]};
            tform = dlib::matrix_cast<float>(dlib::find_similarity_transform(from, to).get_m());
        }
        for (int k = 0; k < 4; ++k) pixels.t[k] = tform(k / 2, k % 2);
        pixels.shape = shape.data();
        pixels.anchor = level.anchor.data();
        pixels.dx = level.dx.data();
        pixels.dy = level.dy.data();
        pixels.count = level.anchor.size();
        features.resize(pixels.count);
        (avx2 ? pixel_values_avx2 : pixel_values_generic)(pixels, features.data());

        const ForestJob forest{level.splits.data(), split_stride_, splits_per_tree_, level.leaves.data(),
                               level.trees,         shape.size(),  features.data()};
        leaf_index.resize(level.trees);
        (avx2 ? apply_forest_avx2 : apply_forest_generic)(forest, shape.data(), leaf_index.data());
        if (leaves)
            for (const std::uint32_t leaf : leaf_index) leaves->push_back(leaf + (splits_per_tree_ + 1) * leaves->size());
    }
    xy.resize(shape.size());
    for (std::size_t i = 0; i < parts; ++i) {
        const dlib::vector<double, 2> p = to_image(dlib::vector<float, 2>(shape[2 * i], shape[2 * i + 1]));
        xy[2 * i] = p.x();
        xy[2 * i + 1] = p.y();
    }
}

void ShapeRegressor::predict_points(const cv::Mat& gray, const ShapeRect& rect, std::vector<long>& xy) const {
    std::vector<double> exact;
    predict(gray, rect, exact);
    round_points(exact, xy);
}

// ------------------------------------------------------------------------------------ dlib's own

struct DlibShapePredictor::Impl {
    dlib::shape_predictor predictor;
};

DlibShapePredictor::DlibShapePredictor(const std::string& path) : impl_(std::make_unique<Impl>()) {
    try {
        dlib::deserialize(path) >> impl_->predictor;
    } catch (const std::exception& e) {
        throw Error(ErrorCode::model, path + ": not a dlib shape predictor (" + e.what() + ")");
    }
}

DlibShapePredictor::~DlibShapePredictor() = default;

void DlibShapePredictor::predict_points(const cv::Mat& gray, const ShapeRect& rect, std::vector<long>& xy,
                                        std::vector<unsigned long>* leaves) const {
    require_gray(gray);
    const dlib::cv_image<unsigned char> img(gray);
    std::vector<std::pair<unsigned long, int>> feats;
    const dlib::full_object_detection shape =
        leaves ? impl_->predictor(img, dlib_rect(rect), feats) : impl_->predictor(img, dlib_rect(rect));
    if (leaves) {
        leaves->clear();
        for (const auto& f : feats) leaves->push_back(f.first);
    }
    xy.resize(2 * shape.num_parts());
    for (unsigned long i = 0; i < shape.num_parts(); ++i) {
        xy[2 * i] = shape.part(i).x();
        xy[2 * i + 1] = shape.part(i).y();
    }
}

}  // namespace slface::detail
