// The Track carries all analysis: the pipeline computes the direction segments, head movements,
// blinks and state runs once (analyze_track), and the EAF, the per-frame CSV and the timeline
// map them, so one run's outputs agree, also with non-default event options. And frames pushed
// through a FrameStream give the same Track as analyze() on the file. Issue 11: the confidence
// of every frame (face_source, pose_confidence, visibility) and the Occlusion tier agree in the
// CSV, the time series, the EAF, the timeline and the overlay.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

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

// ---- issue 11: the confidence of every frame and the Occlusion tier

namespace {

const char* const vis_columns[] = {"vis_mouth", "vis_left_eye", "vis_right_eye", "vis_left_brow", "vis_right_brow", "vis_face"};

// Runs of the same non-empty occlusion_label over consecutive frames, [first frame's time, next
// frame's time): what the pipeline puts in Track::occlusions, made here from the test's frames.
std::vector<Segment> label_runs(const Track& track) {
    std::vector<Segment> runs;
    for (std::size_t i = 0; i < track.frames.size(); ++i) {
        const TrackFrame& f = track.frames[i];
        const std::string label = f.visibility ? occlusion_label(*f.visibility) : "";
        const double end = i + 1 < track.frames.size() ? track.frames[i + 1].time_ms : track.duration_ms;
        if (label.empty()) continue;
        if (!runs.empty() && runs.back().value == label && runs.back().end_ms == f.time_ms) runs.back().end_ms = end;
        else runs.push_back({f.time_ms, end, label});
    }
    return runs;
}

// 16 frames at 25 fps: detected, then a hand over the mouth (the face held), over the mouth and
// the image-left eye, over both eyes and a brow, over the whole face, a frame without a face, a
// far turn (profile: a box and an approximate, flagged pose, no landmarks), and clean again.
Track confidence_track(const std::string& video) {
    Track t;
    t.video.path = video;
    t.video.fps = 25.0;
    for (int i = 0; i < 16; ++i) {
        TrackFrame f;
        f.index = i;
        f.time_ms = i * 40.0;
        if (i != 11) {
            f.box = Box{100, 80, 120, 120};
            f.pose = f.smoothed = HeadPose{2.0 * i, -1.0, 0.5};
            f.pose_confidence = 0.95 - 0.01 * i;
            f.face_source = i < 3 ? TrackSource::detected : i < 12 ? TrackSource::held : TrackSource::tracked;
        }
        if (i == 12 || i == 13) {
            f.face_source = TrackSource::profile;
            f.pose_confidence = 0.3;
        } else if (f.box) {
            Visibility v;
            for (auto& r : v) r.visible = 0.9f + 0.001f * float(i);
            auto cover = [&](FaceRegion r, float p) { v[std::size_t(r)].visible = p; };
            if (i >= 3 && i < 6) cover(FaceRegion::mouth, 0.1f);
            if (i == 6) cover(FaceRegion::mouth, 0.2f), cover(FaceRegion::left_eye, 0.3f);
            if (i == 7 || i == 8) cover(FaceRegion::left_eye, 0.2f), cover(FaceRegion::right_eye, 0.1f), cover(FaceRegion::right_brow, 0.4f);
            if (i == 9 || i == 10) cover(FaceRegion::face, 0.05f);
            if (i >= 7 && i < 11) f.pose_confidence = 0.2;  // estimated under the hand: flagged
            f.visibility = v;
        }
        t.frames.push_back(f);
    }
    t.duration_ms = 16 * 40.0;
    analyze_track(t);  // Track::occlusions among the rest
    return t;
}

std::string cell3(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

// The EAF 3.0 schema's verdict (../shared's copy, else the project's own).
void require_schema_valid(const fs::path& eaf) {
    const std::string log = eaf.string() + ".xmllint.log";
    const int rc = std::system(("xmllint --noout --schema '" + slface_test::schema_path() + "' '" + eaf.string() + "' > '" +
                                log + "' 2>&1")
                                   .c_str());
    INFO(slface_test::slurp(log));
    REQUIRE(rc == 0);
}

// Each frame's CSV cells of the confidence columns against the time-series CSV's row and the
// EAF's Occlusion tier; returns the mismatches. `csv` and `series` are rows with the header first.
std::size_t confidence_mismatches(const std::vector<std::vector<std::string>>& csv,
                                  const std::vector<std::vector<std::string>>& series, const std::vector<Segment>& occlusion,
                                  std::size_t* covered_cells) {
    REQUIRE(csv.size() == series.size());
    const auto& head = series[0];
    auto column = [&](const std::string& name) {
        const auto it = std::find(head.begin(), head.end(), name);
        REQUIRE(it != head.end());
        return std::size_t(it - head.begin());
    };
    std::size_t bad = 0;
    for (std::size_t r = 1; r < csv.size(); ++r) {
        const auto& row = csv[r];
        REQUIRE(row.size() == 21);
        const std::string& ts = series[r][column("pose_confidence")];
        bad += row[13] != (ts == "NaN" ? "" : ts);
        for (int k = 0; k < face_region_count; ++k) {
            const std::string& v = series[r][column(vis_columns[k])];
            bad += row[std::size_t(14 + k)] != (v == "NaN" ? "" : v);
            *covered_cells += !row[std::size_t(14 + k)].empty() && std::stod(row[std::size_t(14 + k)]) < 0.5;
        }
        bad += row[20] != value_at(occlusion, std::stod(row[1]));
    }
    return bad;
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
    const EafTier* occlusion = tier_of(doc, "Occlusion");
    REQUIRE(occlusion);
    CHECK(same_segments(occlusion->segments, track.occlusions));
    const TimelinePlot plot = track_timeline(track);
    REQUIRE(plot.segment_rows.size() == 3);
    CHECK(same_segments(plot.segment_rows[0].segments, head->segments));
    CHECK(same_segments(plot.segment_rows[1].segments, blink->segments));
    CHECK(same_segments(plot.segment_rows[2].segments, occlusion->segments));

    // The CSV: each frame's head_movement, blink and state cells are the EAF's annotation at
    // that frame's time.
    const auto dir = slface_test::scratch_dir("track_exports_csv");
    const auto csv = dir / "frames.csv";
    write_frames_csv(track, csv.string());
    const auto rows = csv_rows(slface_test::slurp(csv));
    REQUIRE(rows.size() == track.frames.size() + 1);
    REQUIRE(rows[0].size() == 21);
    CHECK(rows[0][10] == "head_movement");
    CHECK(rows[0][11] == "blink");
    CHECK(rows[0][20] == "occlusion");
    const char* state_tiers[] = {"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal"};
    std::size_t event_cells = 0, mismatches = 0;
    for (std::size_t i = 0; i < track.frames.size(); ++i) {
        const double t = track.frames[i].time_ms;
        const auto& row = rows[i + 1];
        REQUIRE(row.size() == 21);
        mismatches += row[10] != value_at(head->segments, t);
        mismatches += row[11] != value_at(blink->segments, t);
        mismatches += row[20] != value_at(occlusion->segments, t);
        // The confidence cells: there exactly where the frame has the value.
        const TrackFrame& f = track.frames[i];
        mismatches += row[12].empty() != (f.face_source == TrackSource::none);
        mismatches += row[13].empty() != !f.pose;
        for (int k = 0; k < face_region_count; ++k) mismatches += row[std::size_t(14 + k)].empty() != !f.visibility;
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
    const char* tiers[] = {"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal", "HeadMovement", "Blink", "Occlusion"};
    const std::size_t columns[] = {6, 7, 8, 9, 10, 11, 20};
    std::size_t mismatches = 0, filled = 0;
    for (int k = 0; k < 7; ++k) {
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
    REQUIRE(contents.vocabulary("occlusion"));
    CHECK(contents.vocabulary("occlusion")->entries.size() == occlusion_vocabulary().size());

    // The linked time series and the CSV: the same pose confidence and visibilities, frame by
    // frame, and the Occlusion tier's value in the CSV's occlusion column.
    auto series = csv_rows(slface_test::slurp(dir / "cap13_timeseries.csv"));
    REQUIRE(!series.empty());
    series[0][0] = "time_s";
    std::size_t covered = 0;
    CHECK(confidence_mismatches(rows, series, contents.tier("Occlusion")->segments(), &covered) == 0);
    std::size_t with_visibility = 0, with_source = 0;
    for (std::size_t r = 1; r < rows.size(); ++r) {
        with_visibility += !rows[r][14].empty();
        with_source += !rows[r][12].empty();
    }
    CHECK(with_source > 250);      // the face is there in nearly every frame
    CHECK(with_visibility > 250);  // and its landmarks, so what of it was seen
    CHECK(slface_test::slurp(dir / "cap13_tsconf.xml").find("name=\"vis_mouth\"") != std::string::npos);
}

TEST_CASE("slface annotate --no-occlusion: no Occlusion tier, the visibility columns stay", "[track][cli][occlusion]") {
    const auto dir = slface_test::scratch_dir("track_exports_no_occlusion");
    const auto eaf = dir / "a.eaf", csv = dir / "a.csv";
    const slface_test::Run run = slface_test::run_program(
        "slface",
        "annotate '" + slface_test::media("cap13_edit2.mp4") + "' --max-frames 24 --states none --no-occlusion --quiet -o '" +
            eaf.string() + "' --csv '" + csv.string() + "'",
        dir);
    INFO(run.err);
    REQUIRE(run.status == 0);
    const EafContents contents = read_eaf(eaf.string());
    CHECK(contents.tier("Blink"));
    CHECK(!contents.tier("Occlusion"));
    CHECK(!contents.vocabulary("occlusion"));
    const auto rows = csv_rows(slface_test::slurp(csv));
    REQUIRE(rows.size() == 25);
    CHECK(rows[0][14] == "vis_mouth");
    CHECK(slface_test::slurp(dir / "a_timeseries.csv").find(",vis_face") != std::string::npos);
    // --help names it.
    const slface_test::Run help = slface_test::run_program("slface", "annotate --help", dir);
    CHECK(help.out.find("--no-occlusion") != std::string::npos);
}


TEST_CASE("the confidence of every frame and the Occlusion tier: CSV, time series, EAF and timeline map the Track",
          "[track][occlusion]") {
    const auto dir = slface_test::scratch_dir("track_exports_confidence");
    const Track track = confidence_track((dir / "v.mp4").string());
    REQUIRE(same_segments(track.occlusions, label_runs(track)));
    REQUIRE(track.occlusions.size() == 4);
    CHECK(track.occlusions[0].value == "mouth");
    CHECK(track.occlusions[1].value == "mouth + left eye");
    CHECK(track.occlusions[2].value == "eyes + right brow");
    CHECK(track.occlusions[3].value == "face");

    // The EAF: the Occlusion tier holds Track::occlusions, with the whole vocabulary.
    const EafDocument doc = track_document(track);
    const EafTier* occlusion = tier_of(doc, "Occlusion");
    REQUIRE(occlusion);
    CHECK(occlusion->vocabulary_id == "occlusion");
    CHECK(same_segments(occlusion->segments, track.occlusions));
    const ControlledVocabulary cv = occlusion_tier_vocabulary();
    REQUIRE(cv.entries.size() == occlusion_vocabulary().size());
    CHECK(cv.entries.size() == 32);
    std::set<std::string> descriptions;
    for (std::size_t i = 0; i < cv.entries.size(); ++i) {
        CHECK(cv.entries[i].value == occlusion_vocabulary()[i]);
        CHECK(descriptions.insert(cv.entries[i].description).second);
    }
    for (const auto& e : cv.entries)
        if (e.value == "mouth + left eye")
            CHECK(e.description == "covered: the mouth, the eye on the image's left (the signer's right; the eye state comes "
                                   "from the other eye); the states of what is covered are unknown");
    TrackDocumentOptions without;
    without.occlusion = false;
    const EafDocument no_occlusion = track_document(track, without);
    CHECK(!tier_of(no_occlusion, "Occlusion"));
    CHECK(std::none_of(no_occlusion.vocabularies.begin(), no_occlusion.vocabularies.end(),
                       [](const ControlledVocabulary& v) { return v.id == "occlusion"; }));
    CHECK(no_occlusion.tiers.size() + 1 == doc.tiers.size());

    // The time series: pose_confidence and the six visibilities, no value where the frame has none.
    const TimeSeries series = track_time_series(track).held();
    std::map<std::string, const TimeSeriesColumn*> by_name;
    for (const auto& c : series.columns) by_name[c.name] = &c;
    REQUIRE(by_name.count("pose_confidence"));
    for (std::size_t i = 0; i < track.frames.size(); ++i) {
        const TrackFrame& f = track.frames[i];
        const auto& pose = by_name["pose_confidence"]->values[i];
        CHECK(pose.has_value() == f.pose.has_value());
        if (pose) CHECK(*pose == f.pose_confidence);
        for (int k = 0; k < face_region_count; ++k) {
            REQUIRE(by_name.count(vis_columns[k]));
            const TimeSeriesColumn& c = *by_name[vis_columns[k]];
            CHECK((c.min == 0.0 && c.max == 1.0));
            REQUIRE(c.values[i].has_value() == f.visibility.has_value());
            if (f.visibility) CHECK(*c.values[i] == double((*f.visibility)[std::size_t(k)].visible));
        }
    }

    // Written and read back: valid, the same segments, and the CSV agrees frame by frame.
    const auto eaf = dir / "v.eaf", csv = dir / "v.csv";
    EafDocument written = doc;
    written.linked_files = write_time_series_files(series, eaf.string());
    write_eaf(written, eaf.string());
    write_frames_csv(track, csv.string());
    require_schema_valid(eaf);
    const EafCheckReport report = check_eaf_report(eaf.string());
    CHECK(report.errors.empty());
    CHECK(report.warnings.empty());
    const EafContents back = read_eaf(eaf.string());
    REQUIRE(back.tier("Occlusion"));
    CHECK(same_segments(back.tier("Occlusion")->segments(), track.occlusions));
    REQUIRE(back.vocabulary("occlusion"));
    CHECK(back.vocabulary("occlusion")->entries.size() == 32);
    const std::string tsconf = slface_test::slurp(dir / "v_tsconf.xml");
    CHECK(tsconf.find("<track derivative=\"0\" name=\"vis_left_eye\">") != std::string::npos);
    CHECK(tsconf.find("<track derivative=\"0\" name=\"pose_confidence\">") != std::string::npos);

    const auto rows = csv_rows(slface_test::slurp(csv));
    std::vector<std::vector<std::string>> ts_rows = csv_rows(slface_test::slurp(dir / "v_timeseries.csv"));
    REQUIRE(!ts_rows.empty());
    ts_rows[0][0] = "time_s";  // "# time_s"
    REQUIRE(rows.size() == 17);
    std::size_t covered = 0;
    CHECK(confidence_mismatches(rows, ts_rows, back.tier("Occlusion")->segments(), &covered) == 0);
    CHECK(covered == 3 + 2 + 3 * 2 + 2);
    CHECK(rows[1][12] == "detected");
    CHECK(rows[5][12] == "held");
    CHECK(rows[12][12] == "");
    CHECK(rows[13][12] == "profile");
    CHECK(rows[16][12] == "tracked");
    CHECK(rows[8][13] == "0.200");
    CHECK(rows[8][15] == cell3(0.2f));

    // The timeline: an Occlusion row with the same segments.
    const TimelinePlot plot = track_timeline(track);
    REQUIRE(plot.segment_rows.size() == 3);
    CHECK(plot.segment_rows[2].name == "Occlusion");
    CHECK(same_segments(plot.segment_rows[2].segments, track.occlusions));
}

TEST_CASE("the overlay outlines covered regions in red and marks held and profile boxes", "[track][occlusion][views]") {
    const auto dir = slface_test::scratch_dir("track_exports_overlay");
    // A real clip of 4 frames, analysed, with what the test says was covered and how the face
    // was found.
    const fs::path clip = dir / "clip.avi";
    std::vector<cv::Mat> originals;
    {
        VideoReader reader(slface_test::media("cap13_edit2.mp4"), false, 4);
        cv::VideoWriter writer;
        DecodedFrame frame;
        while (reader.read(frame)) {
            if (!writer.isOpened())
                REQUIRE(writer.open(clip.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, frame.bgr.size()));
            writer.write(frame.bgr);
        }
    }
    AnalyzerOptions options;
    options.state_models = "none";
    Track track = VideoAnalyzer(options).analyze(clip.string());
    REQUIRE(track.frames.size() == 4);
    for (const auto& f : track.frames) REQUIRE(f.shape.has_value());
    {
        VideoReader reader(clip.string(), false);
        DecodedFrame frame;
        while (reader.read(frame)) originals.push_back(frame.bgr.clone());
    }
    const TrackSource sources[] = {TrackSource::detected, TrackSource::held, TrackSource::tracked, TrackSource::profile};
    for (std::size_t i = 0; i < 4; ++i) {
        Visibility v;
        if (i == 0) v[std::size_t(FaceRegion::mouth)].visible = 0.1f;
        if (i == 2) v[std::size_t(FaceRegion::left_eye)].visible = 0.1f;
        track.frames[i].visibility = v;
        track.frames[i].face_source = sources[i];
    }
    OverlayOptions drawn;
    drawn.landmarks = false;
    drawn.states = false;
    const fs::path out = dir / "overlay.avi";
    write_overlay_video(clip.string(), track, out.string(), drawn);
    std::vector<cv::Mat> frames;
    {
        VideoReader reader(out.string(), false);
        DecodedFrame frame;
        while (reader.read(frame)) frames.push_back(frame.bgr.clone());
    }
    REQUIRE(frames.size() == 4);

    // Pixels of a colour (BGR within `tol`) inside `area`, drawn minus there before.
    auto added = [&](std::size_t i, const cv::Rect& area, const cv::Scalar& bgr, double tol) {
        auto count = [&](const cv::Mat& img) {
            cv::Mat mask;
            cv::inRange(img(area & cv::Rect(0, 0, img.cols, img.rows)), bgr - cv::Scalar::all(tol), bgr + cv::Scalar::all(tol), mask);
            return cv::countNonZero(mask);
        };
        return count(frames[i]) - count(originals[i]);
    };
    auto around = [&](std::size_t i, int first, int last) {
        std::vector<cv::Point> p;
        for (int k = first; k <= last; ++k) p.emplace_back(int((*track.frames[i].shape)[std::size_t(k)].x), int((*track.frames[i].shape)[std::size_t(k)].y));
        const cv::Rect r = cv::boundingRect(p);
        return cv::Rect(r.x - 4, r.y - 4, r.width + 8, r.height + 8);
    };
    const cv::Scalar red(0, 0, 255), orange(0, 140, 255), magenta(255, 0, 255);
    const cv::Rect mouth0 = around(0, 48, 67), mouth1 = around(1, 48, 67), eye2 = around(2, 36, 41), eye0 = around(0, 36, 41);
    CHECK(added(0, mouth0, red, 70) > mouth0.width);  // the covered mouth's outline
    CHECK(added(1, mouth1, red, 70) < 5);             // a visible mouth: nothing red
    CHECK(added(2, eye2, red, 70) > eye2.width / 2);
    CHECK(added(0, eye0, red, 70) < 5);
    auto top_edge = [&](std::size_t i) {
        const Box& b = *track.frames[i].box;
        return cv::Rect(int(b.x), int(b.y) - 2, int(b.width), 5);
    };
    CHECK(added(1, top_edge(1), orange, 60) > track.frames[1].box->width / 2);   // held
    CHECK(added(3, top_edge(3), magenta, 70) > track.frames[3].box->width / 2);  // profile
    CHECK(added(0, top_edge(0), orange, 60) < 5);
    CHECK(added(0, top_edge(0), magenta, 70) < 5);
}
