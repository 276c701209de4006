#include "core/image.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "slface/core/types.hpp"
#include "slface/core/video_reader.hpp"

namespace slface::detail {

namespace {
void require_8bit(const cv::Mat& image) {
    if (image.empty()) throw Error(ErrorCode::invalid_argument, "empty image");
    if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4))
        throw Error(ErrorCode::invalid_argument, "image must be 8-bit grey, BGR or BGRA");
}
}  // namespace

cv::Mat to_gray(const cv::Mat& image) {
    require_8bit(image);
    if (image.channels() == 1) return image;
    cv::Mat gray;
    cv::cvtColor(image, gray, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    return gray;
}

cv::Mat to_bgr(const cv::Mat& image) {
    require_8bit(image);
    if (image.channels() == 3) return image;
    cv::Mat bgr;
    cv::cvtColor(image, bgr, image.channels() == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
    return bgr;
}

cv::Mat halve(const cv::Mat& image) {
    if (image.cols < 2 || image.rows < 2) throw Error(ErrorCode::invalid_argument, "halve: an image under 2x2 pixels");
    cv::Mat half;
    cv::resize(image(cv::Rect(0, 0, image.cols & ~1, image.rows & ~1)), half, cv::Size(image.cols / 2, image.rows / 2), 0, 0,
               cv::INTER_AREA);
    return half;
}

cv::Mat shrink_area(const cv::Mat& image, cv::Size size) {
    if (image.empty() || size.width <= 0 || size.height <= 0)
        throw Error(ErrorCode::invalid_argument, "shrink_area: an empty image or size");
    const auto factor = [&size](const cv::Mat& m) { return std::min(m.cols / size.width, m.rows / size.height); };
    cv::Mat src = image;
    if (factor(src) >= 16)
        while (factor(src) >= 8) src = halve(src);
    cv::Mat shrunk;
    cv::resize(src, shrunk, size, 0, 0, cv::INTER_AREA);
    return shrunk;
}

std::string megapixels_text(std::int64_t pixels) {
    if (pixels % 1000000 == 0) return std::to_string(pixels / 1000000);
    std::int64_t tenths = (pixels + 50000) / 100000;  // to the nearest tenth...
    // ...except that a size just over the limit never reads as the limit itself.
    if (pixels > max_image_pixels && tenths * 100000 <= max_image_pixels) tenths = max_image_pixels / 100000 + 1;
    return std::to_string(tenths / 10) + "." + std::to_string(tenths % 10);
}

namespace {

// A bounded reader of the first bytes of a file and of small pieces further in.
class HeaderFile {
public:
    explicit HeaderFile(const std::string& path) : in_(path, std::ios::binary) {}
    bool ok() const { return bool(in_); }
    // `n` bytes at `offset` into `out`; false when the file is shorter.
    bool read(std::uint64_t offset, unsigned char* out, std::size_t n) {
        if (offset > std::uint64_t(std::numeric_limits<std::streamoff>::max())) return false;
        in_.clear();
        in_.seekg(std::streamoff(offset));
        if (!in_) return false;
        in_.read(reinterpret_cast<char*>(out), std::streamsize(n));
        return std::size_t(in_.gcount()) == n;
    }
    // Up to `n` bytes from the start; how many there were.
    std::size_t read_start(unsigned char* out, std::size_t n) {
        in_.clear();
        in_.seekg(0);
        in_.read(reinterpret_cast<char*>(out), std::streamsize(n));
        return std::size_t(in_.gcount());
    }

private:
    std::ifstream in_;
};

std::uint32_t be16(const unsigned char* p) { return std::uint32_t(p[0]) << 8 | p[1]; }
std::uint32_t le16(const unsigned char* p) { return std::uint32_t(p[1]) << 8 | p[0]; }
std::uint32_t be32(const unsigned char* p) { return be16(p) << 16 | be16(p + 2); }
std::uint32_t le32(const unsigned char* p) { return le16(p + 2) << 16 | le16(p); }
std::uint64_t le64(const unsigned char* p) { return std::uint64_t(le32(p + 4)) << 32 | le32(p); }
std::uint64_t be64(const unsigned char* p) { return std::uint64_t(be32(p)) << 32 | be32(p + 4); }

// Sizes beyond int are reported as INT_MAX: far beyond the limit either way.
int clamp_int(std::uint64_t v) { return v > std::uint64_t(std::numeric_limits<int>::max()) ? std::numeric_limits<int>::max() : int(v); }

std::optional<ImageSize> make_size(std::uint64_t w, std::uint64_t h) {
    if (w == 0 || h == 0) return std::nullopt;  // e.g. a JPEG whose height comes later (DNL): decode
    return ImageSize{clamp_int(w), clamp_int(h)};
}

std::optional<ImageSize> jpeg_size(HeaderFile& f) {
    std::uint64_t at = 2;
    unsigned char b[9];
    for (int segments = 0; segments < 100000; ++segments) {
        if (!f.read(at, b, 2)) return std::nullopt;
        if (b[0] != 0xFF) return std::nullopt;
        if (b[1] == 0xFF) {  // fill byte
            ++at;
            continue;
        }
        const unsigned m = b[1];
        at += 2;
        if (m == 0x01 || m == 0xD8 || (m >= 0xD0 && m <= 0xD7)) continue;  // no length
        if (m == 0xD9 || m == 0xDA) return std::nullopt;                    // image data before any frame header
        if (!f.read(at, b, 2)) return std::nullopt;
        const std::uint32_t length = be16(b);
        if (length < 2) return std::nullopt;
        const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
        if (sof) {
            if (length < 8 || !f.read(at, b, 7)) return std::nullopt;
            return make_size(be16(b + 5), be16(b + 3));
        }
        at += length;
    }
    return std::nullopt;
}

std::optional<ImageSize> tiff_size(HeaderFile& f, const unsigned char* h) {
    const bool little = h[0] == 'I';
    const auto u16 = [&](const unsigned char* p) { return little ? le16(p) : be16(p); };
    const auto u32 = [&](const unsigned char* p) { return little ? le32(p) : be32(p); };
    const auto u64 = [&](const unsigned char* p) { return little ? le64(p) : be64(p); };
    const bool big = u16(h + 2) == 43;
    std::uint64_t ifd = big ? u64(h + 8) : u32(h + 4);
    unsigned char b[20];
    if (!f.read(ifd, b, big ? 8 : 2)) return std::nullopt;
    const std::uint64_t count = big ? u64(b) : u16(b);
    const std::size_t entry = big ? 20 : 12;
    std::uint64_t width = 0, height = 0;
    for (std::uint64_t i = 0; i < count && i < 4096; ++i) {
        if (!f.read(ifd + (big ? 8 : 2) + i * entry, b, entry)) return std::nullopt;
        const std::uint32_t tag = u16(b), type = u16(b + 2);
        const unsigned char* value = b + (big ? 12 : 8);
        std::uint64_t v = 0;
        if (type == 3) v = u16(value);
        else if (type == 4) v = u32(value);
        else if (type == 16 && big) v = u64(value);
        else continue;
        if (tag == 256) width = v;
        if (tag == 257) height = v;
    }
    return make_size(width, height);
}

bool is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// Width and height of a PNM / PFM header ("P6 # comment\n 640 480 ..."), from `h`.
std::optional<ImageSize> pnm_size(const unsigned char* h, std::size_t n) {
    std::size_t i = 2;
    std::uint64_t v[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
        for (;;) {
            while (i < n && is_space(h[i])) ++i;
            if (i < n && h[i] == '#') {
                while (i < n && h[i] != '\n' && h[i] != '\r') ++i;
                continue;
            }
            break;
        }
        if (i >= n || h[i] < '0' || h[i] > '9') return std::nullopt;
        for (int digits = 0; i < n && h[i] >= '0' && h[i] <= '9'; ++i, ++digits)
            if (digits < 12) v[k] = v[k] * 10 + unsigned(h[i] - '0');
            else v[k] = std::numeric_limits<std::uint32_t>::max();
    }
    return make_size(v[0], v[1]);
}

// PAM ("P7\nWIDTH 640\nHEIGHT 480\n...ENDHDR\n").
std::optional<ImageSize> pam_size(const unsigned char* h, std::size_t n) {
    const std::string text(reinterpret_cast<const char*>(h), n);
    std::uint64_t width = 0, height = 0;
    std::size_t at = 0;
    while (at < text.size()) {
        const std::size_t end = std::min(text.find('\n', at), text.size());
        const std::string line = text.substr(at, end - at);
        at = end + 1;
        if (line.rfind("ENDHDR", 0) == 0) break;
        unsigned long long v = 0;
        if (std::sscanf(line.c_str(), "WIDTH %llu", &v) == 1) width = v;
        if (std::sscanf(line.c_str(), "HEIGHT %llu", &v) == 1) height = v;
    }
    return make_size(width, height);
}

}  // namespace

void warp_linear(const cv::Mat& src, const cv::Matx23d& m, cv::Size size, int border, cv::Mat& dst) {
    // (Errors by our own Error: CV_Assert would write this file's path into the library.)
    if (src.type() != CV_32F || src.empty() || (border != cv::BORDER_REPLICATE && border != cv::BORDER_CONSTANT))
        throw Error(ErrorCode::invalid_argument, "warp_linear: a non-empty CV_32F image, BORDER_REPLICATE or BORDER_CONSTANT");
    if (size.width <= 0 || size.height <= 0 || size.width > 1024)
        throw Error(ErrorCode::invalid_argument, "warp_linear: a patch of 1 to 1024 columns and at least 1 row");
    // OpenCV 4.6, imgwarp.cpp: the map in fixed point with AB_BITS = 10 fractional bits, rounded
    // to INTER_BITS = 5 (INTER_TAB_SIZE = 32 steps a pixel), and initInterTab2D's float weights.
    constexpr int ab_bits = 10, ab_scale = 1 << ab_bits, inter_bits = 5, tab_size = 1 << inter_bits;
    constexpr int round_delta = ab_scale / tab_size / 2;
    static const std::array<float, tab_size * tab_size * 4> weights = [] {
        std::array<float, tab_size * 2> one{};
        const float step = 1.f / tab_size;
        for (int i = 0; i < tab_size; ++i) {
            one[std::size_t(2 * i)] = 1.f - float(i) * step;
            one[std::size_t(2 * i + 1)] = float(i) * step;
        }
        std::array<float, tab_size * tab_size * 4> tab{};
        for (int i = 0; i < tab_size; ++i)
            for (int j = 0; j < tab_size; ++j)
                for (int k1 = 0; k1 < 2; ++k1)
                    for (int k2 = 0; k2 < 2; ++k2)
                        tab[std::size_t((i * tab_size + j) * 4 + k1 * 2 + k2)] =
                            one[std::size_t(i * 2 + k1)] * one[std::size_t(j * 2 + k2)];
        return tab;
    }();
    const auto to_short = [](int v) { return std::clamp(v, -32768, 32767); };
    int adelta[1024], bdelta[1024];
    for (int x = 0; x < size.width; ++x) {
        adelta[x] = cvRound(m(0, 0) * x * ab_scale);
        bdelta[x] = cvRound(m(1, 0) * x * ab_scale);
    }
    dst.create(size, CV_32F);
    const int w = src.cols, h = src.rows;
    const std::size_t step = src.step1();
    const float* s0 = src.ptr<float>();
    const auto clip = [](int v, int n) { return v < 0 ? 0 : v >= n ? n - 1 : v; };
    for (int y = 0; y < size.height; ++y) {
        const int x0 = cvRound((m(0, 1) * y + m(0, 2)) * ab_scale) + round_delta;
        const int y0 = cvRound((m(1, 1) * y + m(1, 2)) * ab_scale) + round_delta;
        float* d = dst.ptr<float>(y);
        for (int x = 0; x < size.width; ++x) {
            const int fx = (x0 + adelta[x]) >> (ab_bits - inter_bits), fy = (y0 + bdelta[x]) >> (ab_bits - inter_bits);
            const int sx = to_short(fx >> inter_bits), sy = to_short(fy >> inter_bits);
            const float* wt = &weights[std::size_t(((fy & (tab_size - 1)) * tab_size + (fx & (tab_size - 1))) * 4)];
            if (unsigned(sx) < unsigned(std::max(w - 1, 0)) && unsigned(sy) < unsigned(std::max(h - 1, 0))) {
                const float* p = s0 + std::size_t(sy) * step + std::size_t(sx);
                d[x] = p[0] * wt[0] + p[1] * wt[1] + p[step] * wt[2] + p[step + 1] * wt[3];
                continue;
            }
            float v0, v1, v2, v3;
            if (border == cv::BORDER_REPLICATE) {
                const int xa = clip(sx, w), xb = clip(sx + 1, w), ya = clip(sy, h), yb = clip(sy + 1, h);
                v0 = s0[std::size_t(ya) * step + std::size_t(xa)];
                v1 = s0[std::size_t(ya) * step + std::size_t(xb)];
                v2 = s0[std::size_t(yb) * step + std::size_t(xa)];
                v3 = s0[std::size_t(yb) * step + std::size_t(xb)];
            } else {
                if (sx >= w || sx + 1 < 0 || sy >= h || sy + 1 < 0) {
                    d[x] = 0.f;
                    continue;
                }
                const auto at = [&](int xx, int yy) {
                    return xx >= 0 && xx < w && yy >= 0 && yy < h ? s0[std::size_t(yy) * step + std::size_t(xx)] : 0.f;
                };
                v0 = at(sx, sy);
                v1 = at(sx + 1, sy);
                v2 = at(sx, sy + 1);
                v3 = at(sx + 1, sy + 1);
            }
            d[x] = v0 * wt[0] + v1 * wt[1] + v2 * wt[2] + v3 * wt[3];
        }
    }
}

cv::Scalar nearest_mean(const cv::Mat& bgr, const cv::Matx23d& m, cv::Size size, cv::Rect rect, int border,
                        const cv::Mat& mask, cv::Mat* inside, int& count) {
    if (bgr.type() != CV_8UC3 || bgr.empty() || (border != cv::BORDER_REPLICATE && border != cv::BORDER_CONSTANT))
        throw Error(ErrorCode::invalid_argument, "nearest_mean: a non-empty 8-bit BGR image, BORDER_REPLICATE or BORDER_CONSTANT");
    if (size.width <= 0 || size.height <= 0 || size.width > 1024 || (cv::Rect({}, size) & rect) != rect)
        throw Error(ErrorCode::invalid_argument, "nearest_mean: a patch of 1 to 1024 columns and a rectangle within it");
    if (!mask.empty() && (mask.type() != CV_8U || mask.size() != size))
        throw Error(ErrorCode::invalid_argument, "nearest_mean: the mask must be 8-bit and of the patch's size");
    if (inside && border != cv::BORDER_CONSTANT) throw Error(ErrorCode::invalid_argument, "nearest_mean: `inside` goes with BORDER_CONSTANT");
    constexpr int bits = 10, scale = 1 << bits, round_delta = scale / 2;
    const auto to_int = [](double v) { return cvRound(v); };
    const auto to_short = [](int v) { return std::clamp(v, -32768, 32767); };
    std::int64_t sum[3] = {0, 0, 0};
    count = 0;
    if (inside) inside->create(size, CV_8U);
    const int w = bgr.cols, h = bgr.rows;
    const int x_from = inside ? 0 : rect.x, x_to = inside ? size.width : rect.x + rect.width;
    const int y_from = inside ? 0 : rect.y, y_to = inside ? size.height : rect.y + rect.height;
    int adelta[1024], bdelta[1024];  // per column, as hal::warpAffine makes them
    for (int x = x_from; x < x_to; ++x) {
        adelta[x] = to_int(m(0, 0) * x * scale);
        bdelta[x] = to_int(m(1, 0) * x * scale);
    }
    for (int y = y_from; y < y_to; ++y) {
        const int x0 = to_int((m(0, 1) * y + m(0, 2)) * scale) + round_delta;
        const int y0 = to_int((m(1, 1) * y + m(1, 2)) * scale) + round_delta;
        const bool row_in = y >= rect.y && y < rect.y + rect.height;
        const std::uint8_t* mrow = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
        std::uint8_t* irow = inside ? inside->ptr<std::uint8_t>(y) : nullptr;
        for (int x = x_from; x < x_to; ++x) {
            int sx = to_short((x0 + adelta[x]) >> bits);
            int sy = to_short((y0 + bdelta[x]) >> bits);
            const bool in = unsigned(sx) < unsigned(w) && unsigned(sy) < unsigned(h);
            if (irow) irow[x] = in ? 255 : 0;
            if (!row_in || x < rect.x || x >= rect.x + rect.width || (mrow && !mrow[x])) continue;
            if (!in) {
                if (border == cv::BORDER_CONSTANT) {
                    // A zero in the patch: counted, unless the pixels outside are left out (`inside`)
                    if (!inside) ++count;
                    continue;
                }
                sx = std::clamp(sx, 0, w - 1);
                sy = std::clamp(sy, 0, h - 1);
            }
            const std::uint8_t* px = bgr.ptr<std::uint8_t>(sy) + 3 * sx;
            sum[0] += px[0];
            sum[1] += px[1];
            sum[2] += px[2];
            ++count;
        }
    }
    const double k = count ? 1.0 / count : 0.0;
    return {double(sum[0]) * k, double(sum[1]) * k, double(sum[2]) * k, 0.0};
}

}  // namespace slface::detail

namespace slface {
inline namespace v1 {

void check_pixel_limit(const std::string& what, std::int64_t width, std::int64_t height, ErrorCode code) {
    if (width <= 0 || height <= 0) return;
    // Both below 2^31 in practice; beyond that the product is only compared, never used.
    const bool over = width > max_image_pixels || height > max_image_pixels || width * height > max_image_pixels;
    if (!over) return;
    const std::string pixels = (width > max_image_pixels || height > max_image_pixels)
                                   ? std::string("more than ") + detail::megapixels_text(max_image_pixels)
                                   : detail::megapixels_text(width * height);
    throw Error(code, what + ": image is " + std::to_string(width) + "x" + std::to_string(height) + " (" + pixels +
                          " megapixels); the limit is " + detail::megapixels_text(max_image_pixels) + " megapixels");
}

std::optional<ImageSize> image_file_size(const std::string& path) {
    using namespace detail;
    HeaderFile f(path);
    if (!f.ok()) return std::nullopt;
    std::array<unsigned char, 512> h{};
    const std::size_t n = f.read_start(h.data(), h.size());
    const auto starts = [&](const char* magic, std::size_t len, std::size_t at = 0) {
        return n >= at + len && std::memcmp(h.data() + at, magic, len) == 0;
    };
    if (starts("\x89PNG\r\n\x1a\n", 8)) {
        if (n < 24 || !starts("IHDR", 4, 12)) return std::nullopt;
        return make_size(be32(&h[16]), be32(&h[20]));
    }
    if (n >= 3 && h[0] == 0xFF && h[1] == 0xD8 && h[2] == 0xFF) return jpeg_size(f);
    if (starts("BM", 2)) {
        if (n < 26) return std::nullopt;
        const std::uint32_t dib = le32(&h[14]);
        if (dib == 12) return make_size(le16(&h[18]), le16(&h[20]));
        const auto w = std::int32_t(le32(&h[18])), ht = std::int32_t(le32(&h[22]));
        return make_size(std::uint64_t(std::abs(std::int64_t(w))), std::uint64_t(std::abs(std::int64_t(ht))));
    }
    if (n >= 3 && h[0] == 'P' && ((h[1] >= '1' && h[1] <= '6') || h[1] == 'F' || h[1] == 'f') && is_space(h[2]))
        return pnm_size(h.data(), n);
    if (starts("P7", 2) && n >= 3 && is_space(h[2])) return pam_size(h.data(), n);
    if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4)) {
        if (n < 16) return std::nullopt;
        return tiff_size(f, h.data());
    }
    if (starts("RIFF", 4) && starts("WEBP", 4, 8)) {
        if (n < 30) return std::nullopt;
        if (starts("VP8 ", 4, 12) && h[23] == 0x9d && h[24] == 0x01 && h[25] == 0x2a)
            return make_size(le16(&h[26]) & 0x3fff, le16(&h[28]) & 0x3fff);
        if (starts("VP8L", 4, 12) && h[20] == 0x2f) {
            const std::uint32_t bits = le32(&h[21]);
            return make_size((bits & 0x3fff) + 1, ((bits >> 14) & 0x3fff) + 1);
        }
        if (starts("VP8X", 4, 12)) {
            const std::uint32_t w = std::uint32_t(h[24]) | std::uint32_t(h[25]) << 8 | std::uint32_t(h[26]) << 16;
            const std::uint32_t ht = std::uint32_t(h[27]) | std::uint32_t(h[28]) << 8 | std::uint32_t(h[29]) << 16;
            return make_size(std::uint64_t(w) + 1, std::uint64_t(ht) + 1);
        }
        return std::nullopt;
    }
    if (starts("\x59\xa6\x6a\x95", 4)) {
        if (n < 12) return std::nullopt;
        return make_size(be32(&h[4]), be32(&h[8]));
    }
    return std::nullopt;
}

cv::Mat read_image(const std::string& path, bool grey) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(ErrorCode::io, path + ": no such file");
    if (!std::filesystem::is_regular_file(path, ec)) throw Error(ErrorCode::io, path + ": not a regular file");
    if (!std::ifstream(path, std::ios::binary)) throw Error(ErrorCode::io, path + ": cannot be read");
    if (const auto size = image_file_size(path)) check_pixel_limit(path, size->width, size->height);
    cv::Mat image = cv::imread(path, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    if (image.empty()) throw Error(ErrorCode::decode, path + ": not an image that can be decoded");
    check_pixel_limit(path, image.cols, image.rows);
    return image;
}

}  // namespace v1
}  // namespace slface
