// The box-and-whisker plot of MCC distributions (paper Figure 4), drawn with OpenCV
// (include/slface/plot.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.hpp"
#include "slface/views/plot.hpp"

namespace slface {
inline namespace v1 {
namespace {

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorCode::invalid_argument, "boxplot: " + what); }

constexpr int kLeft = 70, kRight = 20, kTop = 16, kTitleHeight = 28, kLabelGap = 8, kLabelLine = 16, kBottom = 12;
constexpr int kMaxLabelLines = 3;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kLabelScale = 0.4;

const cv::Scalar kBlack(0, 0, 0), kGrid(225, 225, 225), kZero(160, 160, 160), kBoxFill(235, 205, 165),
    kMedian(30, 30, 220), kPoint(140, 70, 20), kTextColour(40, 40, 40);

// Linear interpolation between order statistics (numpy's default, "type 7").
double quantile(const std::vector<double>& sorted, double q) {
    const double pos = q * static_cast<double>(sorted.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

// A label broken at spaces into lines no wider than `width` px (a word wider than that stays
// whole on its own line), at most kMaxLabelLines (the rest joins the last line).
std::vector<std::string> wrap(const std::string& label, int width) {
    std::vector<std::string> words;
    std::string w;
    for (char c : label) {
        if (c == ' ') {
            if (!w.empty()) words.push_back(w);
            w.clear();
        } else {
            w += c;
        }
    }
    if (!w.empty()) words.push_back(w);
    std::vector<std::string> lines;
    int base = 0;
    for (const auto& word : words) {
        if (!lines.empty()) {
            const std::string joined = lines.back() + " " + word;
            if (cv::getTextSize(joined, kFont, kLabelScale, 1, &base).width <= width ||
                static_cast<int>(lines.size()) == kMaxLabelLines) {
                lines.back() = joined;
                continue;
            }
        }
        lines.push_back(word);
    }
    return lines;
}

void put_centred(cv::Mat& img, const std::string& text, int cx, int baseline_y, double scale, const cv::Scalar& c) {
    int base = 0;
    const cv::Size ts = cv::getTextSize(text, kFont, scale, 1, &base);
    cv::putText(img, text, {cx - ts.width / 2, baseline_y}, kFont, scale, c, 1, cv::LINE_AA);
}

BoxPlotLayout make_layout(const std::vector<BoxGroup>& groups, const BoxPlotOptions& o) {
    if (groups.empty()) invalid("no groups to plot");
    if (!std::isfinite(o.y_min) || !std::isfinite(o.y_max) || !(o.y_min < o.y_max)) invalid("need finite y_min < y_max");
    if (!std::isfinite(o.y_tick) || !(o.y_tick > 0.0)) invalid("y_tick must be > 0");
    if (o.group_width < 20) invalid("group_width must be >= 20");
    if (o.plot_height < 50) invalid("plot_height must be >= 50");
    BoxPlotLayout L;
    L.y_min = o.y_min;
    L.y_max = o.y_max;
    const int top = kTop + (o.title.empty() ? 0 : kTitleHeight);
    const int n = static_cast<int>(groups.size());
    L.plot = {kLeft, top, n * o.group_width, o.plot_height};
    int lines = 1;
    for (const auto& g : groups) lines = std::max(lines, static_cast<int>(wrap(g.label, o.group_width - 6).size()));
    lines = std::min(lines, kMaxLabelLines);
    L.width = kLeft + n * o.group_width + kRight;
    L.height = top + o.plot_height + kLabelGap + kLabelLine * lines + kBottom;
    for (int i = 0; i < n; ++i) L.group_centres.push_back(kLeft + o.group_width * i + o.group_width / 2);
    return L;
}

std::string format_tick(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", std::abs(v) < 1e-12 ? 0.0 : v);
    std::string s = buf;
    // 0.50 -> 0.5, 1.00 -> 1
    while (s.find('.') != std::string::npos && (s.back() == '0' || s.back() == '.')) {
        const bool dot = s.back() == '.';
        s.pop_back();
        if (dot) break;
    }
    return s;
}

}  // namespace

int BoxPlotLayout::row_of(double v) const {
    if (!std::isfinite(v)) v = v > 0 ? y_max : y_min;
    v = std::clamp(v, y_min, y_max);
    const double f = (y_max - v) / (y_max - y_min);
    return plot.y + static_cast<int>(std::lround(f * (plot.height - 1)));
}

std::optional<BoxStats> box_stats(const std::vector<double>& values) {
    std::vector<double> v;
    v.reserve(values.size());
    for (double x : values)
        if (std::isfinite(x)) v.push_back(x);
    if (v.empty()) return std::nullopt;
    std::sort(v.begin(), v.end());
    BoxStats s;
    s.count = v.size();
    s.median = quantile(v, 0.5);
    s.q1 = quantile(v, 0.25);
    s.q3 = quantile(v, 0.75);
    const double iqr = s.q3 - s.q1;
    const double lo = s.q1 - 1.5 * iqr, hi = s.q3 + 1.5 * iqr;
    s.whisker_low = s.q1;
    s.whisker_high = s.q3;
    // The most extreme values inside the fences; the box's edges when none is further out.
    for (double x : v)
        if (x >= lo) {
            s.whisker_low = std::min(x, s.q1);
            break;
        }
    for (auto it = v.rbegin(); it != v.rend(); ++it)
        if (*it <= hi) {
            s.whisker_high = std::max(*it, s.q3);
            break;
        }
    for (double x : v)
        if (x < lo || x > hi) s.outliers.push_back(x);
    return s;
}

BoxPlotLayout boxplot_layout(const std::vector<BoxGroup>& groups, const BoxPlotOptions& options) {
    return make_layout(groups, options);
}

cv::Mat render_boxplot(const std::vector<BoxGroup>& groups, const BoxPlotOptions& o) {
    const BoxPlotLayout L = make_layout(groups, o);
    cv::Mat img(L.height, L.width, CV_8UC3, cv::Scalar(255, 255, 255));
    const PixelRect& p = L.plot;
    const int x_end = p.x + p.width - 1, y_end = p.y + p.height - 1;

    if (!o.title.empty()) put_centred(img, o.title, L.width / 2, kTop + 18, 0.55, kTextColour);

    // Grid and ticks at multiples of y_tick.
    const double first = std::ceil(o.y_min / o.y_tick - 1e-9) * o.y_tick;
    for (double v = first; v <= o.y_max + 1e-9 * o.y_tick; v += o.y_tick) {
        const int y = L.row_of(v);
        cv::line(img, {p.x, y}, {x_end, y}, std::abs(v) < 1e-9 * o.y_tick ? kZero : kGrid, 1);
        cv::line(img, {p.x - 5, y}, {p.x, y}, kBlack, 1);
        const std::string t = format_tick(v);
        int base = 0;
        const cv::Size ts = cv::getTextSize(t, kFont, 0.4, 1, &base);
        cv::putText(img, t, {p.x - 8 - ts.width, y + ts.height / 2}, kFont, 0.4, kTextColour, 1, cv::LINE_AA);
    }
    cv::rectangle(img, cv::Rect(p.x, p.y, p.width, p.height), kBlack, 1);

    // The y label, turned a quarter to the left.
    if (!o.y_label.empty()) {
        int base = 0;
        const cv::Size ts = cv::getTextSize(o.y_label, kFont, 0.45, 1, &base);
        cv::Mat strip(ts.height + base + 4, ts.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
        cv::putText(strip, o.y_label, {2, ts.height + 2}, kFont, 0.45, kTextColour, 1, cv::LINE_AA);
        cv::Mat turned;
        cv::rotate(strip, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
        const int x = 4, y = p.y + (p.height - turned.rows) / 2;
        if (y >= 0 && y + turned.rows <= img.rows && x + turned.cols <= p.x - 30)
            turned.copyTo(img(cv::Rect(x, y, turned.cols, turned.rows)));
    }

    const int half = std::max(4, o.group_width / 4);
    for (std::size_t g = 0; g < groups.size(); ++g) {
        const int cx = L.group_centres[g];
        int line_y = y_end + kLabelGap + 12;
        for (const auto& line : wrap(groups[g].label, o.group_width - 6)) {
            put_centred(img, line, cx, line_y, kLabelScale, kTextColour);
            line_y += kLabelLine;
        }
        const auto s = box_stats(groups[g].values);
        if (!s) continue;
        const int y1 = L.row_of(s->q3), y3 = L.row_of(s->q1), ym = L.row_of(s->median);
        const int wl = L.row_of(s->whisker_low), wh = L.row_of(s->whisker_high);
        // Whiskers and caps.
        cv::line(img, {cx, wh}, {cx, y1}, kBlack, 1);
        cv::line(img, {cx, y3}, {cx, wl}, kBlack, 1);
        cv::line(img, {cx - half / 2, wh}, {cx + half / 2, wh}, kBlack, 1);
        cv::line(img, {cx - half / 2, wl}, {cx + half / 2, wl}, kBlack, 1);
        // The box, then the median over it.
        const cv::Rect box(cx - half, y1, 2 * half + 1, std::max(1, y3 - y1 + 1));
        cv::rectangle(img, box, kBoxFill, cv::FILLED);
        cv::rectangle(img, box, kBlack, 1);
        cv::line(img, {cx - half, ym}, {cx + half, ym}, kMedian, 2);
        for (double v : s->outliers) cv::circle(img, {cx, L.row_of(v)}, 4, kBlack, 1, cv::LINE_AA);
        if (o.draw_points) {
            const int px = std::min(cx + half + 7, L.group_centres[g] + o.group_width / 2 - 3);
            for (double v : groups[g].values)
                if (std::isfinite(v)) cv::circle(img, {px, L.row_of(v)}, 2, kPoint, cv::FILLED, cv::LINE_AA);
        }
    }
    return img;
}

void write_boxplot_png(const std::vector<BoxGroup>& groups, const std::string& png_path, const BoxPlotOptions& options,
                       bool overwrite) {
    const cv::Mat img = render_boxplot(groups, options);
    std::vector<unsigned char> bytes;
    if (!cv::imencode(".png", img, bytes)) throw Error(ErrorCode::internal, png_path + ": PNG encoding failed");
    detail::write_file_atomically(png_path, std::string(bytes.begin(), bytes.end()), overwrite);
}

}  // namespace v1
}  // namespace slface
