// The Track carries all analysis: the pipeline computes the direction segments, head movements,
// blinks and state runs once (analyze_track), and the EAF, the per-frame CSV and the timeline
// map them, so one run's outputs agree, also with non-default event options. And frames pushed
// through a FrameStream give the same Track as analyze() on the file.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "slface/io/csv.hpp"
#include "slface/io/eaf.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "slface/views/track_views.hpp"
#include "test_support.hpp"

using namespace slface;
namespace fs = std::filesystem;

namespace {

// Non-default options everywhere an exporter used to choose its own: thresholds that make
// more (and different) events than the defaults on a webcam talking head.
TrackAnalysisOptions unusual_options() {
    TrackAnalysisOptions o;
    o.directions[std::size_t(Angle::yaw)] = {4.0, 1.0, 120.0};
    o.directions[std::size_t(Angle::pitch)] = {3.0, 1.0, 120.0};
    o.directions[std::size_t(Angle::roll)] = {2.0, 0.5, 120.0};
    o.head_events.nod_swing_deg = 2.0;
    o.head_events.shake_swing_deg = 2.0;
    o.head_events.tilt_deg = 2.5;
    o.head_events.turn_deg = 3.0;
    o.head_events.min_hold_ms = 160.0;
    o.blinks.min_blink_ms = 30.0;
    o.blinks.max_blink_ms = 250.0;
    return o;
}

const Track& cap13_track() {
    static const Track track = [] {
        AnalyzerOptions options;
        options.analysis = unusual_options();
        options.max_frames = 600;
        VideoAnalyzer analyzer(options);
        return analyzer.analyze(slface_test::media("cap13_edit2.mp4"));
    }();
    return track;
}

bool same_segments(const std::vector<Segment>& a, const std::vector<Segment>& b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](const Segment& x, const Segment& y) {
               return x.start_ms == y.start_ms && x.end_ms == y.end_ms && x.value == y.value;
           });
}

const EafTier* tier_of(const EafDocument& doc, const std::string& id) {
    for (const auto& t : doc.tiers)
        if (t.id == id) return &t;
    return nullptr;
}

// The value of the segment covering `ms`, "" where none does.
std::string value_at(const std::vector<Segment>& segments, double ms) {
    for (const auto& s : segments)
        if (s.start_ms <= ms && ms < s.end_ms) return s.value;
    return "";
}

std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
    std::vector<std::vector<std::string>> rows;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        std::vector<std::string> cells;
        std::size_t start = 0;
        for (;;) {
            const std::size_t comma = line.find(',', start);
            cells.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        rows.push_back(std::move(cells));
    }
    return rows;
}

}  // namespace

TEST_CASE("the Track carries the analysis, made with the options it records", "[track]") {
    const Track& track = cap13_track();
    REQUIRE(track.frames.size() == 600);
    REQUIRE(track.faces_found() > 500);
    CHECK(track.analysis.head_events.nod_swing_deg == 2.0);
    CHECK(track.analysis.blinks.max_blink_ms == 250.0);
    // Per frame: the 68 points, the 22 with their sources, the features, the pose.
    for (const TrackFrame& f : track.frames) {
        REQUIRE(f.box.has_value() == f.shape.has_value());
        REQUIRE(f.box.has_value() == f.extended.has_value());
        REQUIRE(f.box.has_value() == f.features.has_value());
        if (f.box) {  // the nose tip inside the face box
            const Point2 nose = (*f.shape)[30];
            CHECK((nose.x > f.box->x && nose.x < f.box->x + f.box->width && nose.y > f.box->y &&
                   nose.y < f.box->y + f.box->height));
        }
    }
    // The options made a difference, so the agreement below is not the defaults' by chance.
    Track defaults = track;
    analyze_track(defaults);
    const bool differs = defaults.head_events.size() != track.head_events.size() ||
                         !same_segments(defaults.blinks, track.blinks) ||
                         !same_segments(defaults.directions[0], track.directions[0]);
    CHECK(differs);
    CHECK(!track.head_events.empty());
    CHECK(!track.directions[std::size_t(Angle::yaw)].empty());
}

TEST_CASE("the EAF, the per-frame CSV and the timeline of one Track agree", "[track]") {
    const Track& track = cap13_track();
    const EafDocument doc = track_document(track);
    const EafTier* head = tier_of(doc, "HeadMovement");
    const EafTier* blink = tier_of(doc, "Blink");
    REQUIRE(head);
    REQUIRE(blink);
    CHECK(same_segments(head->segments, head_event_segments(track.head_events, true)));
    CHECK(same_segments(blink->segments, track.blinks));
    const EafTier* yaw = tier_of(doc, "HeadYaw");
    REQUIRE(yaw);
    CHECK(same_segments(yaw->segments, track.directions[std::size_t(Angle::yaw)]));
    // The vocabulary states the thresholds the segments were made with.
    bool states_threshold = false;
    for (const auto& cv : doc.vocabularies)
        if (cv.id == "HeadYawDirection") states_threshold = cv.description.find("Threshold 4 degrees") != std::string::npos;
    CHECK(states_threshold);

    // The timeline: the same head movements and blinks, the same per-frame states.
    const TimelinePlot plot = track_timeline(track);
    REQUIRE(plot.segment_rows.size() == 2);
    CHECK(same_segments(plot.segment_rows[0].segments, head->segments));
    CHECK(same_segments(plot.segment_rows[1].segments, blink->segments));

    // The CSV: each frame's head_movement, blink and state cells are the EAF's annotation at
    // that frame's time.
    const auto dir = slface_test::scratch_dir("track_exports_csv");
    const auto csv = dir / "frames.csv";
    write_frames_csv(track, csv.string());
    const auto rows = csv_rows(slface_test::slurp(csv));
    REQUIRE(rows.size() == track.frames.size() + 1);
    REQUIRE(rows[0].size() == 12);
    CHECK(rows[0][10] == "head_movement");
    CHECK(rows[0][11] == "blink");
    const char* state_tiers[] = {"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal"};
    std::size_t event_cells = 0, mismatches = 0;
    for (std::size_t i = 0; i < track.frames.size(); ++i) {
        const double t = track.frames[i].time_ms;
        const auto& row = rows[i + 1];
        REQUIRE(row.size() == 12);
        mismatches += row[10] != value_at(head->segments, t);
        mismatches += row[11] != value_at(blink->segments, t);
        event_cells += !row[10].empty() + !row[11].empty();
        for (int e = 0; e < facial_element_count; ++e) {
            const EafTier* st = tier_of(doc, state_tiers[e]);
            if (st) mismatches += row[std::size_t(6 + e)] != value_at(st->segments, t);
        }
    }
    CHECK(mismatches == 0);
    CHECK(event_cells > 0);
}

TEST_CASE("frames pushed through a FrameStream and finish_track give analyze()'s Track", "[track]") {
    AnalyzerOptions options;
    options.analysis = unusual_options();
    VideoAnalyzer analyzer(options);
    const std::string path = slface_test::media("cap13_edit2.mp4");
    const std::int64_t frames = 300;

    AnalyzerOptions limited = options;
    limited.max_frames = frames;
    VideoAnalyzer whole(limited);
    const Track expected = whole.analyze(path);

    std::vector<TrackFrame> pushed;
    FrameStream stream(analyzer, [&](const FrameResult& f) { pushed.push_back(track_frame(f)); });
    VideoReader reader(path, false, frames);
    DecodedFrame frame;
    while (reader.read(frame)) stream.push(frame.bgr, frame.time_ms);
    stream.finish();
    VideoInfo info = reader.info();
    info.frame_count = std::int64_t(pushed.size());
    const Track got = analyzer.finish_track(info, std::move(pushed));

    REQUIRE(got.frames.size() == expected.frames.size());
    for (std::size_t i = 0; i < got.frames.size(); ++i) {
        const TrackFrame &a = got.frames[i], &b = expected.frames[i];
        REQUIRE(a.time_ms == b.time_ms);
        REQUIRE(a.box.has_value() == b.box.has_value());
        if (!a.box) continue;
        CHECK(a.smoothed->yaw == b.smoothed->yaw);
        CHECK((*a.shape)[48].x == (*b.shape)[48].x);
        CHECK((*a.extended)[20].y == (*b.extended)[20].y);
        for (int e = 0; e < facial_element_count; ++e) CHECK(a.states[std::size_t(e)].state == b.states[std::size_t(e)].state);
    }
    CHECK(got.duration_ms == expected.duration_ms);
    CHECK(same_segments(track_document(got).tiers[0].segments, track_document(expected).tiers[0].segments));
    CHECK(got.head_events.size() == expected.head_events.size());
    CHECK(same_segments(got.blinks, expected.blinks));
}

TEST_CASE("slface annotate with non-default event options: its .eaf and its --csv agree", "[track][cli]") {
    const auto dir = slface_test::scratch_dir("track_exports_cli");
    const auto eaf = dir / "cap13.eaf", csv = dir / "cap13.csv", png = dir / "cap13.png";
    const slface_test::Run run = slface_test::run_program(
        "slface",
        "annotate '" + slface_test::media("cap13_edit2.mp4") + "' --max-frames 300 --yaw-threshold 4 --nod-swing 2 "
        "--shake-swing 2 --tilt-threshold 2.5 --turn-threshold 3 --min-hold 160 --min-blink 30 --max-blink 250 "
        "--median-window 3 --quiet -o '" + eaf.string() + "' --csv '" + csv.string() + "' --timeline '" + png.string() + "'",
        dir);
    INFO(run.err);
    REQUIRE(run.status == 0);
    CHECK(fs::exists(png));
    const EafContents contents = read_eaf(eaf.string());
    const auto rows = csv_rows(slface_test::slurp(csv));
    REQUIRE(rows.size() == 301);
    const char* tiers[] = {"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal", "HeadMovement", "Blink"};
    const std::size_t columns[] = {6, 7, 8, 9, 10, 11};
    std::size_t mismatches = 0, filled = 0;
    for (int k = 0; k < 6; ++k) {
        const EafReadTier* tier = contents.tier(tiers[k]);
        REQUIRE(tier);
        const std::vector<Segment> segments = tier->segments();
        for (std::size_t r = 1; r < rows.size(); ++r) {
            const double t = std::stod(rows[r][1]);
            mismatches += rows[r][columns[k]] != value_at(segments, t);
            filled += !rows[r][columns[k]].empty();
        }
    }
    CHECK(mismatches == 0);
    CHECK(filled > 300);
    // The vocabulary says which threshold made the tier.
    const ControlledVocabulary* cv = contents.vocabulary("HeadYawDirection");
    REQUIRE(cv);
    CHECK(cv->description.find("Threshold 4 degrees") != std::string::npos);
}
