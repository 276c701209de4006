#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <cmath>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>

#include "core/image.hpp"
#include "face/frontal_search.hpp"
#include "face/hog_filter.hpp"
#include "face/shape_regressor.hpp"
#include "slface/face/face_tracker.hpp"

namespace slface {
inline namespace v1 {

namespace {
// dlib's frontal detector, decoded once per process (get_frontal_face_detector entropy-decodes
// its embedded model: about a fifth of a second, most of annotate's start-up after the shape
// predictor); every FaceDetector takes a copy.
const dlib::frontal_face_detector& frontal_prototype() {
    static const dlib::frontal_face_detector prototype = dlib::get_frontal_face_detector();
    return prototype;
}
// dlib's detections as faces: boxes divided by `scale` and shifted by `offset`, those below
// `min_score` left out, in dlib's order.
std::vector<FaceDetection> faces_of(const std::vector<dlib::rect_detection>& found, double scale, Point2 offset,
                                    double min_score) {
    std::vector<FaceDetection> faces;
    for (const auto& d : found) {
        if (d.detection_confidence < min_score) continue;
        FaceDetection f;
        f.box = {float(d.rect.left() / scale + offset.x), float(d.rect.top() / scale + offset.y),
                 float(d.rect.width() / scale), float(d.rect.height() / scale)};
        f.score = d.detection_confidence;
        faces.push_back(f);
    }
    return faces;
}
}  // namespace

// A search of a larger image is not shared: at 1920x1080 the shared whole-frame search (about
// 0.1 s, every redetect_interval frames) kept both cores from the decoder's threads, and the
// analysis waited for frames longer than the search gained (slface bench, alternately against
// the build without sharing: 6.44 and 6.51 ms a frame against 5.86 and 5.79; not shared, 5.91
// and 5.97 against 5.84 and 6.32).
constexpr std::int64_t max_split_pixels = 720 * 576;

// Whether dlib's apply_filters_to_fhog takes its separable path for the filter bank `w` (its
// own test: the separable filters would be cheaper than the full ones).
template <typename Bank>
bool separable_path(const Bank& w) {
    return w.num_separable_filters() <= w.filters.size() * std::min(w.filters[0].nr(), w.filters[0].nc()) / 3.0;
}

// dlib's apply_filters_to_fhog (dlib/image_processing/scan_fhog_pyramid.h), with the separable
// filters run by the AVX2 kernel (src/face/hog_filter.hpp): the same sums in the same order, so
// the same saliency to the bit. Whatever that kernel does not cover (the full filters dlib uses
// when a filter bank is hardly separable, planes smaller than a filter or of unequal sizes) is
// left to dlib.
template <typename Bank>
dlib::rectangle apply_filters(const Bank& w, const dlib::array<dlib::array2d<float>>& feats, dlib::array2d<float>& saliency,
                              bool avx2) {
    bool covered = avx2 && separable_path(w) && feats.size() > 0 && feats.size() == w.row_filters.size();
    for (unsigned long i = 0; covered && i < feats.size(); ++i) {
        covered = feats[i].nr() == feats[0].nr() && feats[i].nc() == feats[0].nc();
        for (unsigned long j = 0; covered && j < w.row_filters[i].size(); ++j)
            covered = w.row_filters[i][j].size() > 0 && w.col_filters[i][j].size() > 0 &&
                      w.row_filters[i][j].size() <= feats[i].nc() && w.col_filters[i][j].size() <= feats[i].nr();
    }
    if (!covered) return dlib::impl::apply_filters_to_fhog(w, feats, saliency);
    const long nr = feats[0].nr(), nc = feats[0].nc();
    saliency.clear();
    std::vector<float> scratch(std::size_t(nr * nc));
    dlib::rectangle area;
    for (unsigned long i = 0; i < w.row_filters.size(); ++i)
        for (unsigned long j = 0; j < w.row_filters[i].size(); ++j) {
            const auto& rf = w.row_filters[i][j];
            const auto& cf = w.col_filters[i][j];
            const bool add_to = saliency.size() != 0;
            const long first_row = cf.size() / 2, first_col = rf.size() / 2;
            const long last_row = nr - (cf.size() - 1) / 2, last_col = nc - (rf.size() - 1) / 2;
            if (!add_to) {
                // dlib's zero_border_pixels: what the filter does not reach is 0.
                saliency.set_size(nr, nc);
                for (long r = 0; r < nr; ++r)
                    for (long c = 0; c < nc; ++c)
                        if (r < first_row || r >= last_row || c < first_col || c >= last_col) saliency[r][c] = 0;
            }
            const detail::hog_kernels::SeparableJob job{&feats[i][0][0], nr, nc, &rf(0), rf.size(), &cf(0), cf.size(),
                                                        scratch.data(), &saliency[0][0], add_to};
            detail::hog_kernels::separable_filter_avx2(job);
            area = dlib::rectangle(first_col, first_row, last_col - 1, last_row - 1);
        }
    if (saliency.size() == 0) {
        saliency.set_size(nr, nc);
        dlib::assign_all_pixels(saliency, 0);
    }
    return area;
}

bool hog_avx2(detail::Simd simd) { return simd == detail::Simd::avx2 && detail::hog_kernels::avx2_built && detail::simd_supported(simd); }

// dlib's frontal detector, searched level by level of its image pyramid so that another
// thread can take a share of the levels (FaceDetector::share_search). What it finds, and in
// which order, is exactly what dlib's object_detector::operator() finds: the same HOG
// features per level, the same filters and thresholds, the same two sorts and the same
// non-maximum suppression (tests/tracking.test.cpp compares them on real frames).
class PyramidSearch {
public:
    using Scanner = dlib::scan_fhog_pyramid<dlib::pyramid_down<6>>;
    using Hits = std::vector<std::pair<double, dlib::rectangle>>;

    PyramidSearch(const dlib::frontal_face_detector& detector, detail::Simd simd) : detector_(detector), avx2_(hog_avx2(simd)) {}
    void use_simd(detail::Simd simd) { avx2_ = hog_avx2(simd); }

    std::vector<dlib::rect_detection> operator()(const cv::Mat& gray, const SplitRunner& split) const {
        const dlib::cv_image<unsigned char> base(gray);
        const Scanner& scanner = detector_.get_scanner();
        // The levels as dlib's create_fhog_pyramid counts them, each a pyramid_down of the last.
        dlib::pyramid_down<6> pyr;
        unsigned long levels = 0;
        dlib::rectangle rect = dlib::get_rect(base);
        do {
            rect = pyr.rect_down(rect);
            ++levels;
        } while (rect.width() >= scanner.get_min_pyramid_layer_width() &&
                 rect.height() >= scanner.get_min_pyramid_layer_height() && levels < scanner.get_max_pyramid_levels());
        std::vector<dlib::array2d<unsigned char>> images(levels);  // [0] unused: the level is `base`
        auto build = [&] {
            for (unsigned long l = 1; l < levels; ++l) {
                if (l == 1) pyr(base, images[1]);
                else pyr(images[l - 1], images[l]);
            }
        };
        std::vector<std::vector<Hits>> hits(levels);  // per level, per filter
        if (!split || levels < 2 || std::int64_t(gray.total()) > max_split_pixels) {
            build();
            for (unsigned long l = 0; l < levels; ++l) search(base, images, l, hits[l]);
            return suppress(hits);
        }
        // The other thread starts on the whole image while this one makes the smaller levels;
        // then both take the next level left, largest first, until none is: the shares balance
        // themselves (a level's cost is not in proportion to its pixels, and the other thread
        // may start late). Each level's hits keep their place.
        std::atomic<unsigned long> next{0};
        std::mutex mutex;
        std::condition_variable ready;
        bool built = false, failed = false;
        auto take_levels = [&] {
            for (unsigned long l = next++; l < levels; l = next++) {
                if (l > 0) {
                    std::unique_lock<std::mutex> lock(mutex);
                    ready.wait(lock, [&] { return built || failed; });
                    if (failed) return;
                }
                search(base, images, l, hits[l]);
            }
        };
        split(take_levels, [&] {
            try {
                build();
            } catch (...) {
                // The other thread must not wait for levels that will never be made.
                {
                    const std::lock_guard<std::mutex> lock(mutex);
                    failed = true;
                }
                ready.notify_all();
                throw;
            }
            {
                const std::lock_guard<std::mutex> lock(mutex);
                built = true;
            }
            ready.notify_all();
            take_levels();
        });
        return suppress(hits);
    }

private:
    void search(const dlib::cv_image<unsigned char>& base, const std::vector<dlib::array2d<unsigned char>>& images,
                unsigned long l, std::vector<Hits>& out) const {
        if (l == 0) search_level(base, 0, out);
        else search_level(images[l], l, out);
    }

    // One level's hits per filter, in dlib's raster order, boxes in the base image's pixels.
    template <typename Image>
    void search_level(const Image& img, unsigned long level, std::vector<Hits>& out) const {
        const Scanner& scanner = detector_.get_scanner();
        const auto& fe = scanner.get_feature_extractor();
        const int cell = int(scanner.get_cell_size());
        const long fh = long(scanner.get_fhog_window_height()), fw = long(scanner.get_fhog_window_width());
        const long pad = long(scanner.get_padding());
        dlib::array<dlib::array2d<float>> feats;
        fe(img, feats, cell, int(fh), int(fw));
        dlib::array2d<float> saliency;
        dlib::pyramid_down<6> pyr;
        out.assign(detector_.num_detectors(), {});
        for (unsigned long i = 0; i < detector_.num_detectors(); ++i) {
            const auto& w = detector_.get_processed_w(i);
            const double thresh = w.w(scanner.get_num_dimensions());
            const dlib::rectangle area = apply_filters(w.get_detect_argument(), feats, saliency, avx2_);
            for (long r = area.top(); r <= area.bottom(); ++r)
                for (long c = area.left(); c <= area.right(); ++c)
                    if (saliency[r][c] >= thresh) {
                        const dlib::rectangle box =
                            fe.feats_to_image(dlib::centered_rect(dlib::point(c, r), fw - 2 * pad, fh - 2 * pad), cell, int(fh), int(fw));
                        out[i].emplace_back(saliency[r][c], pyr.rect_up(box, level));
                    }
        }
    }

    // dlib's object_detector from here: per filter its hits sorted, then all of them, then
    // the non-maximum suppression.
    std::vector<dlib::rect_detection> suppress(const std::vector<std::vector<Hits>>& hits) const {
        const Scanner& scanner = detector_.get_scanner();
        std::vector<dlib::rect_detection> all;
        Hits dets;
        for (unsigned long i = 0; i < detector_.num_detectors(); ++i) {
            dets.clear();
            for (const auto& level : hits) dets.insert(dets.end(), level[i].begin(), level[i].end());
            std::sort(dets.rbegin(), dets.rend(), dlib::impl::compare_pair_rect);
            const double thresh = detector_.get_processed_w(i).w(scanner.get_num_dimensions());
            for (const auto& d : dets) {
                dlib::rect_detection t;
                t.detection_confidence = d.first - thresh;
                t.weight_index = i;
                t.rect = d.second;
                all.push_back(t);
            }
        }
        if (detector_.num_detectors() > 1) std::sort(all.rbegin(), all.rend());
        const dlib::test_box_overlap overlaps = detector_.get_overlap_tester();
        std::vector<dlib::rect_detection> kept;
        for (const auto& d : all) {
            if (std::any_of(kept.begin(), kept.end(), [&](const dlib::rect_detection& k) { return overlaps(k.rect, d.rect); }))
                continue;
            kept.push_back(d);
        }
        return kept;
    }

    const dlib::frontal_face_detector& detector_;
    bool avx2_;  // the separable filters by the AVX2 kernel
};

struct FaceDetector::Impl {
    TrackerOptions options;
    // The decoded model is shared and read only: the search keeps its scratch per call.
    PyramidSearch search{frontal_prototype(), detail::default_simd()};
    SplitRunner split;  // another thread's share of a search (share_search), or none

    // Faces in `gray` (already scaled); boxes are divided by `scale` and shifted by `offset`.
    std::vector<FaceDetection> run(const cv::Mat& gray, double scale, Point2 offset) const {
        std::vector<FaceDetection> faces = faces_of(search(gray, split), scale, offset, options.min_score);
        std::sort(faces.begin(), faces.end(),
                  [](const FaceDetection& a, const FaceDetection& b) { return a.box.area() > b.box.area(); });
        return faces;
    }

    std::vector<FaceDetection> run_scaled(const cv::Mat& gray, double scale, Point2 offset) const {
        if (std::abs(scale - 1.0) < 1e-3) return run(gray, 1.0, offset);
        cv::Mat scaled;
        cv::resize(gray, scaled, cv::Size(), scale, scale, scale > 1.0 ? cv::INTER_LINEAR : cv::INTER_AREA);
        return run(scaled, scale, offset);
    }
};

FaceDetector::FaceDetector(const TrackerOptions& options) : impl_(std::make_unique<Impl>()) {
    impl_->options = options;
}
FaceDetector::~FaceDetector() = default;
FaceDetector::FaceDetector(FaceDetector&&) noexcept = default;
FaceDetector& FaceDetector::operator=(FaceDetector&&) noexcept = default;

void FaceDetector::share_search(SplitRunner split) { impl_->split = std::move(split); }

void FaceDetector::use_dlib_kernels(bool dlib_only) {
    impl_->search.use_simd(dlib_only ? detail::Simd::generic : detail::default_simd());
}

std::vector<FaceDetection> FaceDetector::detect(const cv::Mat& image) const {
    const cv::Mat gray = detail::to_gray(image);
    // HOG's cost grows with the pixels: a large image is searched on a scaled-down copy.
    if (std::int64_t(gray.total()) > max_detection_pixels)
        return impl_->run_scaled(gray, std::sqrt(double(max_detection_pixels) / double(gray.total())), {0, 0});
    auto faces = impl_->run(gray, 1.0, {0, 0});
    if (faces.empty() && impl_->options.upsample_when_small &&
        std::min(gray.cols, gray.rows) <= impl_->options.small_frame_side)
        faces = impl_->run_scaled(gray, 2.0, {0, 0});
    return faces;
}

std::vector<FaceDetection> FaceDetector::detect_in(const cv::Mat& image, const Box& region) const {
    const cv::Mat gray = detail::to_gray(image);
    const cv::Rect r = cv::Rect(int(std::floor(region.x)), int(std::floor(region.y)), int(std::ceil(region.width)),
                                int(std::ceil(region.height))) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.width < 16 || r.height < 16) return {};
    // A region is about 1.6 times the face it is looked for in; scale it so that face is about
    // 90 px: just above the detector's 80 px window, so that few pyramid levels are scanned.
    const double scale = std::clamp(1.6 * 90.0 / std::min(r.width, r.height), 0.1, 2.5);
    return impl_->run_scaled(gray(r), scale, {float(r.x), float(r.y)});
}

std::optional<FaceDetection> pick_signer(const std::vector<FaceDetection>& faces, int image_width,
                                         int image_height) {
    if (faces.empty()) return std::nullopt;
    const double cx = image_width / 2.0, cy = image_height / 2.0;
    const double half_diagonal = std::max(1.0, std::hypot(cx, cy));
    const FaceDetection* best = nullptr;
    double best_score = -1.0;
    for (const auto& f : faces) {
        const Point2 c = f.box.centre();
        const double off_centre = std::hypot(c.x - cx, c.y - cy) / half_diagonal;  // 0..1
        const double score = f.box.area() * (1.0 - 0.5 * off_centre);
        if (score > best_score) {
            best_score = score;
            best = &f;
        }
    }
    return *best;
}

}  // namespace v1
}  // namespace slface

namespace slface::detail {

std::vector<FaceDetection> dlib_frontal_detections(const cv::Mat& gray) {
    dlib::frontal_face_detector detector = v1::frontal_prototype();
    dlib::cv_image<unsigned char> img(gray);
    std::vector<dlib::rect_detection> found;
    detector(img, found, 0.0);
    return v1::faces_of(found, 1.0, {0, 0}, -HUGE_VAL);
}

bool frontal_filters_separable() {
    const dlib::frontal_face_detector& d = v1::frontal_prototype();
    for (unsigned long i = 0; i < d.num_detectors(); ++i)
        if (!v1::separable_path(d.get_processed_w(i).get_detect_argument())) return false;
    return true;
}

std::vector<FaceDetection> frontal_search(const cv::Mat& gray, const SplitRunner& split, Simd simd) {
    return v1::faces_of(v1::PyramidSearch(v1::frontal_prototype(), simd)(gray, split), 1.0, {0, 0}, -HUGE_VAL);
}

}  // namespace slface::detail

