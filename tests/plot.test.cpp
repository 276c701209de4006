// The timeline (Figure 5) and box-plot (Figure 4) PNGs: written, readable, of the documented
// size, with the right colours where the layout says.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "slface/views/plot.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

constexpr double kFrameMs = 40.0;

std::vector<double> frame_times(int n) {
    std::vector<double> t;
    for (int i = 0; i < n; ++i) t.push_back(i * kFrameMs);
    return t;
}

Rgb pixel(const cv::Mat& img, int x, int y) {
    const auto v = img.at<cv::Vec3b>(y, x);
    return {v[2], v[1], v[0]};
}

// The pixel in the middle of frame `i` of a row band.
Rgb frame_pixel(const cv::Mat& img, const TimelineLayout& lay, const PixelRect& band, int i) {
    return pixel(img, lay.column_of((i + 0.5) * kFrameMs), band.y + band.height / 2);
}

bool is_grey(const Rgb& c) { return c.r == c.g && c.g == c.b; }

TimelinePlot sample_plot(int n) {
    TimelinePlot plot;
    plot.times_ms = frame_times(n);
    plot.title = "synthetic";
    plot.rows_label = "estimated";
    TimelineRow brow{"Eyebrow", std::vector<int>(n, 1), {"lowered", "neutral", "raised"}, {}};
    TimelineRow eye{"Eye", std::vector<int>(n, 2), {"closed", "squint", "open", "wide"}, {}};
    TimelineRow vmouth{"V mouth", std::vector<int>(n, 0), {"closed", "open", "wide"}, {}};
    TimelineRow hmouth{"H mouth", std::vector<int>(n, 0), {"relaxed", "narrow", "wide"}, {}};
    // The runs below reach frame 69: a shorter plot would write past the rows' states.
    REQUIRE(n >= 70);
    const auto mark = [](TimelineRow& row, int from, int to, int state) {
        for (int i = from; i < to; ++i) row.states.at(std::size_t(i)) = state;
    };
    mark(brow, 20, 30, 2);     // raised
    mark(eye, 40, 44, 0);      // a blink
    mark(vmouth, 50, 60, 1);   // open
    mark(hmouth, 60, 70, -1);  // unknown
    plot.rows = {brow, eye, vmouth, hmouth};
    TimelineRow truth_brow = brow;
    mark(truth_brow, 20, 30, 0);  // the annotator said lowered
    plot.reference_rows = {truth_brow, eye};
    plot.segment_rows = {{"Head", {{800.0, 1600.0, "nod"}, {2400.0, 3200.0, "turn left"}}, {}}};
    return plot;
}

}  // namespace

TEST_CASE("Table 7 colours", "[plot]") {
    const Rgb red{220, 40, 40}, white{255, 255, 255}, green{40, 180, 60}, yellow{240, 210, 40};
    CHECK(table7_colours("Eyebrow", {"lowered", "neutral", "raised"}) == std::vector<Rgb>{red, white, green});
    CHECK(table7_colours("eye", {"closed", "squint", "open", "wide"}) == std::vector<Rgb>{red, yellow, white, green});
    CHECK(table7_colours("V mouth", {"closed", "open", "wide"}) == std::vector<Rgb>{white, green, yellow});
    CHECK(table7_colours("mouth_h", {"relaxed", "narrow", "wide"}) == std::vector<Rgb>{white, yellow, green});
    const auto other = table7_colours("Cheeks", {"a", "b"});
    REQUIRE(other.size() == 2);
    CHECK(other[0] != other[1]);
    CHECK(event_colour("turn left") == event_colour("turn"));
    CHECK(event_colour("nod") != event_colour("shake"));
}

TEST_CASE("a timeline PNG with the states' colours where the frames are", "[plot][timeline]") {
    const auto dir = slface_test::scratch_dir("plot_timeline");
    const TimelinePlot plot = sample_plot(100);
    const TimelineOptions options;
    const TimelineLayout lay = timeline_layout(plot, options);
    // 100 frames at 4 px each fit: label column 120 + 400 + 2 margins of 12.
    CHECK(lay.data.width == 400);
    CHECK(lay.width == 544);
    CHECK(lay.start_ms == 0.0);
    CHECK(lay.end_ms == Approx(4000.0));
    REQUIRE(lay.rows.size() == 4);
    REQUIRE(lay.reference_rows.size() == 2);
    REQUIRE(lay.segment_rows.size() == 1);
    CHECK(lay.reference_rows[0].y > lay.rows[3].y + lay.rows[3].height);
    CHECK(lay.column_of(25 * kFrameMs) == lay.data.x + 100);

    const auto path = (dir / "timeline.png").string();
    write_timeline_png(plot, path, options);
    const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    REQUIRE_FALSE(img.empty());
    CHECK(img.cols == lay.width);
    CHECK(img.rows == lay.height);

    const auto brow = table7_colours("Eyebrow", {"lowered", "neutral", "raised"});
    const auto eye = table7_colours("Eye", {"closed", "squint", "open", "wide"});
    const auto vmouth = table7_colours("V mouth", {"closed", "open", "wide"});
    CHECK(frame_pixel(img, lay, lay.rows[0], 10) == brow[1]);  // neutral: white
    CHECK(frame_pixel(img, lay, lay.rows[0], 25) == brow[2]);  // raised: green
    CHECK(frame_pixel(img, lay, lay.rows[1], 41) == eye[0]);   // closed: red
    CHECK(frame_pixel(img, lay, lay.rows[1], 45) == eye[2]);   // open: white
    CHECK(frame_pixel(img, lay, lay.rows[2], 55) == vmouth[1]);  // open: green
    CHECK(frame_pixel(img, lay, lay.rows[2], 45) == vmouth[0]);  // closed: white
    CHECK(frame_pixel(img, lay, lay.reference_rows[0], 25) == brow[0]);  // truth: lowered, red
    // Unknown: grey (the fill or its darker hatching), never a state's colour.
    for (int i = 60; i < 70; ++i) {
        const Rgb c = frame_pixel(img, lay, lay.rows[3], i);
        CHECK(is_grey(c));
        CHECK((c == timeline_unknown_colour() || c.r < timeline_unknown_colour().r));
        CHECK(c != Rgb{255, 255, 255});
    }
    // The segment row: the nod's colour inside it, the background outside any segment.
    const auto& head = lay.segment_rows[0];
    CHECK(pixel(img, lay.column_of(1000.0), head.y + 2) == event_colour("nod"));
    CHECK(pixel(img, lay.column_of(2000.0), head.y + head.height / 2) == timeline_background_colour());
    CHECK(pixel(img, lay.column_of(3000.0), head.y + 2) == event_colour("turn"));
    // The background is dark, so white bars stand out.
    const Rgb bg = pixel(img, 1, 1);
    CHECK(bg == timeline_background_colour());
    CHECK(bg.r + bg.g + bg.b < 200);

    // Replacing needs overwrite; no temporary file is left behind.
    CHECK_THROWS_MATCHES(write_timeline_png(plot, path, options), Error,
                         Catch::Predicate<Error>([](const Error& e) { return e.code() == ErrorCode::exists; }));
    write_timeline_png(plot, path, options, true);
    int files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        (void)entry;
        ++files;
    }
    CHECK(files == 1);
}

TEST_CASE("a long video's timeline is capped in width and aggregated by majority", "[plot][timeline]") {
    const int n = 5000;
    TimelinePlot plot;
    plot.times_ms = frame_times(n);
    // 0, 0, 1 repeated: state 1 never covers most of a column of ~2.7 frames.
    TimelineRow row{"Eye", std::vector<int>(n), {"closed", "open"}, {}};
    for (int i = 0; i < n; ++i) row.states[i] = i % 3 == 2 ? 0 : 1;
    // Blocks of 100 frames: open, then unknown.
    TimelineRow blocks{"Eyebrow", std::vector<int>(n), {"lowered", "neutral", "raised"}, {}};
    for (int i = 0; i < n; ++i) blocks.states[i] = (i / 100) % 2 == 0 ? 2 : -1;
    plot.rows = {row, blocks};
    const TimelineOptions options;
    const TimelineLayout lay = timeline_layout(plot, options);
    CHECK(lay.width == 2000);
    CHECK(lay.data.width == 2000 - 120 - 24);
    const cv::Mat img = render_timeline(plot, options);
    REQUIRE(img.cols == 2000);
    const Rgb open = table7_colours("Eye", {"closed", "open"})[1];
    int open_columns = 0;
    for (int x = lay.data.x; x < lay.data.x + lay.data.width; ++x)
        if (pixel(img, x, lay.rows[0].y + lay.rows[0].height / 2) == open) ++open_columns;
    CHECK(open_columns == lay.data.width);
    const Rgb raised = table7_colours("Eyebrow", {"lowered", "neutral", "raised"})[2];
    for (int block = 0; block < n / 100; ++block) {
        const Rgb c = frame_pixel(img, lay, lay.rows[1], block * 100 + 50);
        if (block % 2 == 0) CHECK(c == raised);
        else CHECK(is_grey(c));
    }
}

TEST_CASE("timeline errors and degenerate inputs", "[plot][timeline]") {
    const auto is_code = [](ErrorCode code) {
        return Catch::Predicate<Error>([code](const Error& e) { return e.code() == code; });
    };
    CHECK_THROWS_MATCHES(render_timeline(TimelinePlot{}), Error, is_code(ErrorCode::invalid_argument));
    TimelinePlot mismatch = sample_plot(70);
    mismatch.rows[0].states.pop_back();
    CHECK_THROWS_MATCHES(render_timeline(mismatch), Error, is_code(ErrorCode::invalid_argument));
    TimelinePlot no_frames;
    no_frames.rows = {{"Eye", {}, {"closed", "open"}, {}}};
    CHECK_THROWS_MATCHES(render_timeline(no_frames), Error, is_code(ErrorCode::invalid_argument));
    CHECK_THROWS_MATCHES(write_timeline_png(sample_plot(70), "/nonexistent-slface-dir/t.png"), Error,
                         is_code(ErrorCode::io));
    // Only segments: the time span is theirs.
    TimelinePlot events;
    events.segment_rows = {{"Head", {{500.0, 900.0, "nod"}}, {}}};
    const auto lay = timeline_layout(events);
    CHECK(lay.start_ms == 500.0);
    CHECK(lay.end_ms == 900.0);
    CHECK(render_timeline(events).cols == lay.width);
}

TEST_CASE("box statistics as numpy and matplotlib compute them", "[plot][boxplot]") {
    const auto s = box_stats({9, 1, 5, 3, 7, 2, 8, 4, 6});
    REQUIRE(s);
    CHECK(s->count == 9);
    CHECK(s->median == 5.0);
    CHECK(s->q1 == 3.0);
    CHECK(s->q3 == 7.0);
    CHECK(s->whisker_low == 1.0);
    CHECK(s->whisker_high == 9.0);
    CHECK(s->outliers.empty());
    // 0.5 .. 0.6 and one far value: q1 0.51, q3 0.57 (numpy), fences 0.42 .. 0.66.
    const auto t = box_stats({0.5, 0.52, 0.54, 0.56, 0.58, 0.6, -0.4, NAN});
    REQUIRE(t);
    CHECK(t->count == 7);
    CHECK(t->median == Approx(0.54));
    CHECK(t->q1 == Approx(0.51));
    CHECK(t->q3 == Approx(0.57));
    CHECK(t->whisker_low == Approx(0.5));
    CHECK(t->whisker_high == Approx(0.6));
    REQUIRE(t->outliers.size() == 1);
    CHECK(t->outliers[0] == Approx(-0.4));
    CHECK_FALSE(box_stats({}));
    CHECK_FALSE(box_stats({NAN}));
    const auto one = box_stats({0.3});
    REQUIRE(one);
    CHECK(one->median == 0.3);
    CHECK(one->whisker_low == 0.3);
    CHECK(one->whisker_high == 0.3);
}

TEST_CASE("a box plot PNG", "[plot][boxplot]") {
    const auto dir = slface_test::scratch_dir("plot_boxplot");
    const std::vector<BoxGroup> groups = {
        {"eyebrow NB LEM", {0.31, 0.25, 0.42, 0.18, 0.35, 0.29, 0.4, 0.22, 0.27, 0.33, 0.38, -0.5}},
        {"eye SVM SDM", {0.7, 0.75, 0.62, 0.8, 0.68, 0.72}},
        {"one value", {0.1}},
        {"two values", {-0.2, 0.4}},
        {"none", {}},
    };
    BoxPlotOptions options;
    options.title = "MCC";
    const BoxPlotLayout lay = boxplot_layout(groups, options);
    CHECK(lay.width == 70 + 5 * 90 + 20);
    CHECK(lay.plot.height == 400);
    CHECK(lay.row_of(1.0) == lay.plot.y);
    CHECK(lay.row_of(-1.0) == lay.plot.y + lay.plot.height - 1);
    CHECK(lay.row_of(5.0) == lay.row_of(1.0));
    REQUIRE(lay.group_centres.size() == 5);

    const auto path = (dir / "mcc.png").string();
    write_boxplot_png(groups, path, options);
    const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    REQUIRE_FALSE(img.empty());
    CHECK(img.cols == lay.width);
    CHECK(img.rows == lay.height);
    // The median line (red) at each group's median; white outside the plot.
    const Rgb median_red{220, 30, 30};
    for (std::size_t g = 0; g < 4; ++g) {
        const auto s = box_stats(groups[g].values);
        REQUIRE(s);
        CHECK(pixel(img, lay.group_centres[g], lay.row_of(s->median)) == median_red);
    }
    CHECK(pixel(img, 2, 2) == Rgb{255, 255, 255});
    // The outlier of the first group: a dark circle around its value, not on it.
    const int oy = lay.row_of(-0.5), ox = lay.group_centres[0];
    const Rgb ring = pixel(img, ox, oy - 4);
    CHECK(ring.r < 128);

    const auto is_code = [](ErrorCode code) {
        return Catch::Predicate<Error>([code](const Error& e) { return e.code() == code; });
    };
    CHECK_THROWS_MATCHES(write_boxplot_png(groups, path, options), Error, is_code(ErrorCode::exists));
    CHECK_THROWS_MATCHES(write_boxplot_png(groups, "/nonexistent-slface-dir/b.png"), Error, is_code(ErrorCode::io));
    CHECK_THROWS_MATCHES(render_boxplot({}), Error, is_code(ErrorCode::invalid_argument));
    BoxPlotOptions flat;
    flat.y_min = flat.y_max = 0.0;
    CHECK_THROWS_MATCHES(render_boxplot(groups, flat), Error, is_code(ErrorCode::invalid_argument));
}
