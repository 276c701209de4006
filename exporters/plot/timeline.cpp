// The timeline of facial states (paper Figure 5), drawn with OpenCV (include/slface/plot.hpp).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.hpp"
#include "slface/views/plot.hpp"

namespace slface {
inline namespace v1 {
namespace {

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorCode::invalid_argument, "timeline: " + what); }

constexpr int kTitleHeight = 28;
constexpr int kBlockLabelHeight = 20;
constexpr int kBlockGap = 12;
constexpr int kAxisHeight = 36;
constexpr int kLegendLine = 22;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

const Rgb kRed{220, 40, 40}, kWhite{255, 255, 255}, kGreen{40, 180, 60}, kYellow{240, 210, 40};
const Rgb kPalette[] = {{60, 110, 230}, {245, 140, 30}, {150, 80, 200}, {40, 200, 210},
                        {230, 90, 170}, {140, 100, 60}, {120, 200, 120}, {200, 200, 90}};
const Rgb kUnknown{150, 150, 150}, kHatch{105, 105, 105};
const Rgb kBackground{30, 34, 42};
const cv::Scalar kText(225, 225, 225), kDimText(170, 170, 170), kOutline(95, 95, 95);

cv::Scalar bgr(const Rgb& c) { return cv::Scalar(c.b, c.g, c.r); }

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}
bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

double median_spacing(const std::vector<double>& t) {
    std::vector<double> d;
    for (std::size_t i = 1; i < t.size(); ++i)
        if (t[i] > t[i - 1]) d.push_back(t[i] - t[i - 1]);
    if (d.empty()) return 0.0;
    auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
    std::nth_element(d.begin(), mid, d.end());
    return *mid;
}

// The text fitted into `width` px: a smaller scale first, then fewer characters.
void put_fitted(cv::Mat& img, std::string text, cv::Point at, int width, double scale, const cv::Scalar& colour) {
    int base = 0;
    double s = scale;
    while (s > 0.3 && cv::getTextSize(text, kFont, s, 1, &base).width > width) s -= 0.05;
    while (!text.empty() && cv::getTextSize(text, kFont, s, 1, &base).width > width) text.pop_back();
    if (!text.empty()) cv::putText(img, text, at, kFont, s, colour, 1, cv::LINE_AA);
}

struct Resolved {
    const TimelineRow* row;
    std::vector<Rgb> colours;
};

std::vector<Rgb> colours_of(const TimelineRow& row) {
    if (row.colours.empty()) return table7_colours(row.name, row.state_names);
    if (row.colours.size() != row.state_names.size())
        invalid("row '" + row.name + "': colours must be empty or one per state name");
    return row.colours;
}

struct Layout {
    TimelineLayout out;
    int title_y = -1, rows_label_y = -1, reference_label_y = -1, axis_y = 0, legend_y = 0;
    double last_frame = 0.0;
    int legend_lines = 0;
};

struct LegendLine {
    std::string name;
    std::vector<std::string> labels;
    std::vector<Rgb> colours;
};

std::vector<LegendLine> legend_of(const TimelinePlot& plot) {
    std::vector<LegendLine> lines;
    auto add_row = [&](const TimelineRow& row) {
        const auto c = colours_of(row);
        for (const auto& l : lines)
            if (l.labels == row.state_names && l.colours == c) return;
        lines.push_back({row.name, row.state_names, c});
    };
    for (const auto& r : plot.rows) add_row(r);
    for (const auto& r : plot.reference_rows) add_row(r);
    if (!lines.empty()) {
        lines.front().labels.push_back("unknown");
        lines.front().colours.push_back(kUnknown);
    }
    LegendLine events{"Events", {}, {}};
    for (const auto& sr : plot.segment_rows)
        for (const auto& s : sr.segments) {
            if (std::find(events.labels.begin(), events.labels.end(), s.value) != events.labels.end()) continue;
            Rgb c = event_colour(s.value);
            for (const auto& [v, col] : sr.colours)
                if (v == s.value) c = col;
            events.labels.push_back(s.value);
            events.colours.push_back(c);
        }
    if (!events.labels.empty()) lines.push_back(events);
    return lines;
}

Layout make_layout(const TimelinePlot& plot, const TimelineOptions& o) {
    if (plot.rows.empty() && plot.reference_rows.empty() && plot.segment_rows.empty()) invalid("nothing to plot");
    if (o.pixels_per_frame < 1 || o.row_height < 1 || o.row_gap < 0 || o.margin < 0 || o.label_width < 0)
        invalid("pixels_per_frame and row_height must be >= 1, row_gap, margin and label_width >= 0");
    const auto& t = plot.times_ms;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (!std::isfinite(t[i])) invalid("frame times must be finite");
        if (i > 0 && t[i] < t[i - 1]) invalid("frame times must be ascending");
    }
    for (const auto* block : {&plot.rows, &plot.reference_rows})
        for (const auto& r : *block) {
            if (r.states.size() != t.size())
                invalid("row '" + r.name + "' has " + std::to_string(r.states.size()) + " states for " +
                        std::to_string(t.size()) + " frames");
            (void)colours_of(r);
        }

    Layout L;
    L.last_frame = plot.frame_ms > 0.0 && std::isfinite(plot.frame_ms) ? plot.frame_ms : median_spacing(t);
    double start = std::numeric_limits<double>::infinity(), end = -start;
    if (!t.empty()) {
        start = t.front();
        end = t.back() + L.last_frame;
    }
    for (const auto& sr : plot.segment_rows)
        for (const auto& s : sr.segments) {
            if (!std::isfinite(s.start_ms) || !std::isfinite(s.end_ms) || s.end_ms < s.start_ms)
                invalid("segment row '" + sr.name + "': a segment with a bad time span");
            start = std::min(start, s.start_ms);
            end = std::max(end, s.end_ms);
        }
    if (!(end > start)) invalid("the time span is empty (no frames and no segments, or one frame of unknown length)");

    const int fixed = o.label_width + 2 * o.margin;
    const long long wanted = static_cast<long long>(t.size()) * o.pixels_per_frame;
    int data_width = 0;
    if (!t.empty() && fixed + wanted <= o.max_width) data_width = static_cast<int>(wanted);
    else data_width = o.max_width - fixed;
    if (data_width < 16) invalid("max_width leaves fewer than 16 columns for the data");

    TimelineLayout& out = L.out;
    out.start_ms = start;
    out.end_ms = end;
    out.width = fixed + data_width;
    int y = o.margin;
    if (!plot.title.empty()) {
        L.title_y = y;
        y += kTitleHeight;
    }
    const int x0 = o.margin + o.label_width;
    bool any_block = false;
    auto place_rows = [&](std::size_t count, std::vector<PixelRect>& rects) {
        for (std::size_t i = 0; i < count; ++i) {
            rects.push_back({x0, y, data_width, o.row_height});
            y += o.row_height + o.row_gap;
        }
    };
    if (!plot.rows.empty()) {
        if (!plot.rows_label.empty()) {
            L.rows_label_y = y;
            y += kBlockLabelHeight;
        }
        place_rows(plot.rows.size(), out.rows);
        any_block = true;
    }
    if (!plot.reference_rows.empty()) {
        if (any_block) y += kBlockGap;
        if (!plot.reference_label.empty()) {
            L.reference_label_y = y;
            y += kBlockLabelHeight;
        }
        place_rows(plot.reference_rows.size(), out.reference_rows);
        any_block = true;
    }
    if (!plot.segment_rows.empty()) {
        if (any_block) y += kBlockGap;
        place_rows(plot.segment_rows.size(), out.segment_rows);
    }
    // The data area: from the first bar's top to the last bar's bottom.
    int top = y, bottom = y;
    for (const auto* rects : {&out.rows, &out.reference_rows, &out.segment_rows})
        for (const auto& r : *rects) {
            top = std::min(top, r.y);
            bottom = std::max(bottom, r.y + r.height);
        }
    out.data = {x0, top, data_width, bottom - top};
    L.axis_y = y;
    y += kAxisHeight;
    L.legend_y = y;
    L.legend_lines = static_cast<int>(legend_of(plot).size());
    y += kLegendLine * L.legend_lines;
    out.height = y + o.margin;
    return L;
}

// Per data column, the state that covers most of the column's time (-1 unknown, -2 nothing).
std::vector<int> column_states(const TimelineRow& row, const std::vector<double>& t, double last_frame,
                               const TimelineLayout& lay) {
    const int W = lay.data.width;
    const std::size_t n = t.size();
    const int S = static_cast<int>(row.state_names.size());
    std::vector<int> out(static_cast<std::size_t>(W), -2);
    std::vector<double> acc(static_cast<std::size_t>(S) + 1);
    const double span = lay.end_ms - lay.start_ms;
    std::size_t j = 0;
    for (int c = 0; c < W; ++c) {
        const double a = lay.start_ms + span * c / W, b = lay.start_ms + span * (c + 1) / W;
        auto frame_end = [&](std::size_t i) { return i + 1 < n ? t[i + 1] : t[i] + last_frame; };
        while (j < n && frame_end(j) <= a) ++j;
        std::fill(acc.begin(), acc.end(), 0.0);
        bool any = false;
        for (std::size_t k = j; k < n && t[k] < b; ++k) {
            const double overlap = std::min(b, frame_end(k)) - std::max(a, t[k]);
            if (!(overlap > 0.0)) continue;
            const int s = row.states[k];
            acc[s >= 0 && s < S ? static_cast<std::size_t>(s) + 1 : 0] += overlap;
            any = true;
        }
        if (!any) continue;
        int best = -1;
        double best_time = 0.0;
        for (int s = 0; s < S; ++s)
            if (acc[static_cast<std::size_t>(s) + 1] > best_time) {
                best = s;
                best_time = acc[static_cast<std::size_t>(s) + 1];
            }
        if (acc[0] > best_time) best = -1;
        out[static_cast<std::size_t>(c)] = best;
    }
    return out;
}

void fill_unknown(cv::Mat& img, const cv::Rect& r) {
    cv::rectangle(img, r, bgr(kUnknown), cv::FILLED);
    for (int y = r.y; y < r.y + r.height; ++y) {
        auto* p = img.ptr<cv::Vec3b>(y);
        for (int x = r.x; x < r.x + r.width; ++x)
            if ((x + y) % 6 == 0) p[x] = cv::Vec3b(kHatch.b, kHatch.g, kHatch.r);
    }
}

void draw_state_row(cv::Mat& img, const TimelineRow& row, const std::vector<Rgb>& colours, const PixelRect& band,
                    const TimelinePlot& plot, const Layout& L) {
    const auto cols = column_states(row, plot.times_ms, L.last_frame, L.out);
    int c = 0;
    const int W = static_cast<int>(cols.size());
    while (c < W) {
        int d = c;
        while (d + 1 < W && cols[static_cast<std::size_t>(d + 1)] == cols[static_cast<std::size_t>(c)]) ++d;
        const int s = cols[static_cast<std::size_t>(c)];
        const cv::Rect r(band.x + c, band.y, d - c + 1, band.height);
        if (s == -1) fill_unknown(img, r);
        else if (s >= 0) cv::rectangle(img, r, bgr(colours[static_cast<std::size_t>(s)]), cv::FILLED);
        c = d + 1;
    }
}

void draw_segment_row(cv::Mat& img, const TimelineSegmentRow& row, const PixelRect& band, const TimelineLayout& lay) {
    for (const auto& s : row.segments) {
        Rgb colour = event_colour(s.value);
        for (const auto& [v, c] : row.colours)
            if (v == s.value) colour = c;
        const int x1 = lay.column_of(s.start_ms);
        int x2 = lay.column_of(s.end_ms);
        if (s.end_ms >= lay.end_ms) x2 = band.x + band.width;
        const int w = std::max(1, x2 - x1);
        const cv::Rect r(x1, band.y, std::min(w, band.x + band.width - x1), band.height);
        if (r.width <= 0) continue;
        cv::rectangle(img, r, bgr(colour), cv::FILLED);
        int base = 0;
        const cv::Size ts = cv::getTextSize(s.value, kFont, 0.4, 1, &base);
        if (ts.width + 4 <= r.width)
            cv::putText(img, s.value, {r.x + 2, r.y + (r.height + ts.height) / 2}, kFont, 0.4, cv::Scalar(20, 20, 20), 1,
                        cv::LINE_AA);
    }
}

std::string format_seconds(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::abs(s) < 1e-9 ? 0.0 : s);
    return buf;
}

void draw_axis(cv::Mat& img, const Layout& L, const TimelineOptions& o) {
    const TimelineLayout& lay = L.out;
    const int y = L.axis_y + 2;
    const int x0 = lay.data.x, x1 = lay.data.x + lay.data.width - 1;
    cv::line(img, {x0, y}, {x1, y}, kText, 1);
    const double span_s = (lay.end_ms - lay.start_ms) / 1000.0;
    const double target = span_s * 100.0 / lay.data.width;  // seconds per ~100 px
    double step = std::pow(10.0, std::floor(std::log10(target)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
        if (m * step >= target) {
            step *= m;
            break;
        }
    const double first = std::ceil(lay.start_ms / 1000.0 / step - 1e-9) * step;
    for (double s = first; s * 1000.0 <= lay.end_ms + 1e-6; s += step) {
        const int x = lay.column_of(s * 1000.0);
        cv::line(img, {x, y}, {x, y + 6}, kText, 1);
        const std::string label = format_seconds(s);
        int base = 0;
        const cv::Size ts = cv::getTextSize(label, kFont, 0.4, 1, &base);
        cv::putText(img, label, {std::clamp(x - ts.width / 2, 0, img.cols - ts.width), y + 8 + ts.height}, kFont, 0.4,
                    kText, 1, cv::LINE_AA);
    }
    put_fitted(img, "time (s)", {o.margin, y + 20}, o.label_width - 4, 0.45, kDimText);
}

void draw_legend(cv::Mat& img, const TimelinePlot& plot, const Layout& L, const TimelineOptions& o) {
    int y = L.legend_y;
    for (const auto& line : legend_of(plot)) {
        put_fitted(img, line.name + ":", {o.margin, y + 15}, o.label_width - 4, 0.45, kText);
        int x = o.margin + o.label_width;
        for (std::size_t i = 0; i < line.labels.size(); ++i) {
            const cv::Rect sw(x, y + 4, 14, 14);
            if (line.labels[i] == "unknown" && line.colours[i] == kUnknown) fill_unknown(img, sw);
            else cv::rectangle(img, sw, bgr(line.colours[i]), cv::FILLED);
            cv::rectangle(img, sw, kOutline, 1);
            x += 18;
            int base = 0;
            const cv::Size ts = cv::getTextSize(line.labels[i], kFont, 0.42, 1, &base);
            cv::putText(img, line.labels[i], {x, y + 16}, kFont, 0.42, kText, 1, cv::LINE_AA);
            x += ts.width + 14;
        }
        y += kLegendLine;
    }
}

void write_png(const cv::Mat& img, const std::string& path, bool overwrite) {
    std::vector<unsigned char> bytes;
    if (!cv::imencode(".png", img, bytes)) throw Error(ErrorCode::internal, path + ": PNG encoding failed");
    detail::write_file_atomically(path, std::string(bytes.begin(), bytes.end()), overwrite);
}

}  // namespace

int TimelineLayout::column_of(double time_ms) const {
    if (data.width <= 0 || !(end_ms > start_ms)) return data.x;
    const double f = (time_ms - start_ms) / (end_ms - start_ms) * data.width;
    const double c = std::floor(std::isfinite(f) ? f : 0.0);
    return data.x + static_cast<int>(std::clamp(c, 0.0, static_cast<double>(data.width - 1)));
}

std::vector<Rgb> table7_colours(const std::string& element, const std::vector<std::string>& state_names) {
    const std::string e = lower(element);
    enum { brow, eye, vmouth, hmouth, other } kind = other;
    if (contains(e, "brow")) kind = brow;
    else if (contains(e, "v mouth") || contains(e, "mouth_v") || contains(e, "vertical") || contains(e, "v_mouth"))
        kind = vmouth;
    else if (contains(e, "h mouth") || contains(e, "mouth_h") || contains(e, "horizontal") || contains(e, "h_mouth"))
        kind = hmouth;
    else if (contains(e, "eye")) kind = eye;

    std::vector<Rgb> out;
    std::size_t next_palette = 0;
    for (const auto& raw : state_names) {
        const std::string s = lower(raw);
        std::optional<Rgb> c;
        switch (kind) {
            case brow:
                if (s == "lowered") c = kRed;
                else if (s == "neutral") c = kWhite;
                else if (s == "raised") c = kGreen;
                break;
            case eye:
                if (s == "closed") c = kRed;
                else if (s == "squint") c = kYellow;
                else if (s == "open") c = kWhite;
                else if (s == "wide") c = kGreen;
                break;
            case vmouth:
                if (s == "closed") c = kWhite;
                else if (s == "open") c = kGreen;
                else if (s == "wide") c = kYellow;
                break;
            case hmouth:
                if (s == "relaxed") c = kWhite;
                else if (s == "narrow") c = kYellow;
                else if (s == "wide") c = kGreen;
                break;
            case other: break;
        }
        if (!c) c = kPalette[next_palette++ % (sizeof kPalette / sizeof kPalette[0])];
        out.push_back(*c);
    }
    return out;
}

Rgb event_colour(const std::string& value) {
    std::string v = lower(value);
    v = v.substr(0, v.find(' '));
    if (v == "nod") return kPalette[0];
    if (v == "shake") return kPalette[1];
    if (v == "tilt") return kPalette[2];
    if (v == "turn") return kPalette[3];
    if (v == "blink") return kYellow;
    if (v == "closed") return kRed;
    unsigned h = 2166136261u;  // FNV-1a: the same value always gets the same colour
    for (unsigned char ch : value) h = (h ^ ch) * 16777619u;
    return kPalette[h % (sizeof kPalette / sizeof kPalette[0])];
}

Rgb timeline_unknown_colour() { return kUnknown; }
Rgb timeline_background_colour() { return kBackground; }

TimelineLayout timeline_layout(const TimelinePlot& plot, const TimelineOptions& options) {
    return make_layout(plot, options).out;
}

cv::Mat render_timeline(const TimelinePlot& plot, const TimelineOptions& o) {
    const Layout L = make_layout(plot, o);
    const TimelineLayout& lay = L.out;
    cv::Mat img(lay.height, lay.width, CV_8UC3, bgr(kBackground));

    if (L.title_y >= 0) put_fitted(img, plot.title, {o.margin, L.title_y + 20}, lay.width - 2 * o.margin, 0.6, kText);
    if (L.rows_label_y >= 0)
        put_fitted(img, plot.rows_label, {lay.data.x, L.rows_label_y + 15}, lay.data.width, 0.45, kDimText);
    if (L.reference_label_y >= 0)
        put_fitted(img, plot.reference_label, {lay.data.x, L.reference_label_y + 15}, lay.data.width, 0.45, kDimText);

    auto label_row = [&](const std::string& name, const PixelRect& band) {
        cv::rectangle(img, cv::Rect(band.x - 1, band.y - 1, band.width + 2, band.height + 2), kOutline, 1);
        put_fitted(img, name, {o.margin, band.y + band.height / 2 + 5}, o.label_width - 6, 0.45, kText);
    };
    // Outlines first: with no gap between rows, a row's outline must not cover its neighbour.
    for (std::size_t i = 0; i < plot.rows.size(); ++i) label_row(plot.rows[i].name, lay.rows[i]);
    for (std::size_t i = 0; i < plot.reference_rows.size(); ++i)
        label_row(plot.reference_rows[i].name, lay.reference_rows[i]);
    for (std::size_t i = 0; i < plot.segment_rows.size(); ++i) label_row(plot.segment_rows[i].name, lay.segment_rows[i]);
    for (std::size_t i = 0; i < plot.rows.size(); ++i) {
        draw_state_row(img, plot.rows[i], colours_of(plot.rows[i]), lay.rows[i], plot, L);
    }
    for (std::size_t i = 0; i < plot.reference_rows.size(); ++i) {
        draw_state_row(img, plot.reference_rows[i], colours_of(plot.reference_rows[i]), lay.reference_rows[i], plot, L);
    }
    for (std::size_t i = 0; i < plot.segment_rows.size(); ++i) {
        draw_segment_row(img, plot.segment_rows[i], lay.segment_rows[i], lay);
    }
    draw_axis(img, L, o);
    draw_legend(img, plot, L, o);
    return img;
}

void write_timeline_png(const TimelinePlot& plot, const std::string& png_path, const TimelineOptions& options,
                        bool overwrite) {
    const cv::Mat img = render_timeline(plot, options);
    write_png(img, png_path, overwrite);
}

}  // namespace v1
}  // namespace slface
