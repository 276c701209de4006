// slface-synth hands and slface eval-occlusion as a user runs them (issue 11): hands over
// 200 frames of cap13_edit2.mp4, the truth they come with, the evaluation's CSV; a video
// evaluated against itself; the far-turn figures; bad input.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
    std::vector<std::vector<std::string>> rows;
    std::istringstream in(slface_test::slurp(p));
    for (std::string line; std::getline(in, line);) {
        std::vector<std::string> cells;
        std::stringstream ss(line);
        for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
        if (!line.empty() && line.back() == ',') cells.emplace_back();
        rows.push_back(cells);
    }
    return rows;
}

/// section,item,metric -> value of an eval-occlusion CSV.
std::map<std::string, std::string> figures(const fs::path& csv) {
    std::map<std::string, std::string> out;
    const auto rows = read_csv(csv);
    REQUIRE(!rows.empty());
    CHECK(rows[0] == std::vector<std::string>{"section", "item", "metric", "value", "frames"});
    for (size_t i = 1; i < rows.size(); ++i) {
        REQUIRE(rows[i].size() == 5);
        out[rows[i][0] + "," + rows[i][1] + "," + rows[i][2]] = rows[i][3];
    }
    return out;
}

/// `slface-synth hands` over the first FRAMES frames of VIDEO with SEED, into DIR/m; requires
/// that it succeeded.
slface_test::Run synth_hands(const fs::path& dir, const std::string& video, int frames, int seed) {
    auto r = slface_test::run_program("slface-synth", "hands --video " + q(video) + " --out " + q(dir / "m") + " --frames " +
                                                          std::to_string(frames) + " --seed " + std::to_string(seed),
                                      dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    return r;
}

/// `slface-synth track --motion farturn SYNTH_ARGS` rendered into a scratch folder NAME, then
/// `slface eval-occlusion --turn-video` on it: its CSV's figures.
std::map<std::string, std::string> evaluate_turn(const std::string& name, const std::string& synth_args) {
    const fs::path dir = slface_test::scratch_dir(name);
    auto r = slface_test::run_program("slface-synth", "track --out " + q(dir) + " --motion farturn " + synth_args, dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    r = slface_test::run_program("slface", "eval-occlusion --turn-video " + q(dir / "makehuman_farturn.mp4") + " --turn-truth " +
                                               q(dir / "truth.csv") + " --csv " + q(dir / "turn.csv"),
                                 dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    return figures(dir / "turn.csv");
}

const char* const kRegions[] = {"mouth", "left_eye", "right_eye", "left_brow", "right_brow", "face"};
const char* const kElements[] = {"eyebrow", "eye", "v_mouth", "h_mouth"};

}  // namespace

TEST_CASE("slface-synth hands over 200 frames of cap13_edit2 and their evaluation", "[occlusion]") {
    const fs::path dir = slface_test::scratch_dir("eval_occlusion");
    const std::string video = slface_test::media("cap13_edit2.mp4");
    auto r = synth_hands(dir, video, 200, 1);
    CHECK(r.out.find("hand-free frames decoding identical to the input") != std::string::npos);
    const fs::path occluded = dir / "m" / "cap13_edit2_hands.mkv";
    REQUIRE(fs::exists(occluded));

    // The truth: one row per frame, two episodes (seed 1: left_eye, then right_eye), covered
    // where the episode says, nothing outside the episodes.
    const auto truth = read_csv(dir / "m" / "truth.csv");
    REQUIRE(truth.size() == 201);
    CHECK(truth[0].size() == 10);
    std::map<std::string, double> max_cov;
    int eye_frames = 0;
    for (size_t i = 1; i < truth.size(); ++i) {
        REQUIRE(truth[i].size() == 10);
        CHECK(std::stol(truth[i][0]) == long(i - 1));
        const int ep = std::stoi(truth[i][1]);
        if (ep < 0) {
            CHECK(truth[i][2] == "none");
            for (int k = 3; k < 10; ++k) CHECK(std::stod(truth[i][size_t(k)]) == 0.0);
            continue;
        }
        CHECK(ep <= 1);
        CHECK(truth[i][2] == (ep == 0 ? "left_eye" : "right_eye"));
        const double cov = std::stod(truth[i][ep == 0 ? 4 : 5]);
        max_cov[truth[i][2]] = std::max(max_cov[truth[i][2]], cov);
        eye_frames += cov >= 0.5;
        CHECK(std::stod(truth[i][3]) < 0.05);  // the mouth is not under an eye's hand
    }
    CHECK(max_cov["left_eye"] > 0.9);
    CHECK(max_cov["right_eye"] > 0.9);
    CHECK(eye_frames >= 10);

    // Lossless: a frame without the hand decodes exactly like the input's; a held one does not.
    cv::VideoCapture a(video), b(occluded.string());
    cv::Mat fa, fb;
    int same = 0, differ = 0;
    for (size_t i = 1; i < truth.size() && a.read(fa) && b.read(fb); ++i) {
        const bool hand = truth[i][9] == "1";
        const double d = cv::norm(fa, fb, cv::NORM_INF);
        if (!hand && d == 0) ++same;
        if (hand && d > 0) ++differ;
        if (!hand) CHECK(d == 0);
    }
    CHECK(same > 100);
    CHECK(differ > 20);

    // The evaluation: every section's rows.
    r = slface_test::run_program("slface", "eval-occlusion --clean " + q(video) + " --occluded " + q(occluded) + " --truth " +
                                               q(dir / "m" / "truth.csv") + " --labels " +
                                               q(std::string(SLFACE_TEST_SOURCE_DIR) + "/../data/annotations/cap13_edit2.labels.csv") +
                                               " --csv " + q(dir / "eval.csv"),
                                 dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("Track continuity per episode") != std::string::npos);
    const auto f = figures(dir / "eval.csv");
    for (const char* reg : kRegions) {
        CHECK(f.count(std::string("covered,") + reg + ",recall"));
        CHECK(f.count(std::string("false_alarm,") + reg + ",clean_video"));
        CHECK(f.count(std::string("false_alarm,") + reg + ",occluded_clean_frames"));
    }
    for (const char* el : kElements) {
        CHECK(f.count(std::string("unknown,") + el + ",rate"));
        CHECK(f.count(std::string("mcc,") + el + ",clean_all_labelled"));
        CHECK(f.count(std::string("mcc,") + el + ",delta"));
        // ... and its range over the other check intervals (the default's value inside it).
        const std::string key = std::string("schedules,unknown:") + el + ":rate,";
        REQUIRE(f.count(key + "min"));
        REQUIRE(f.count(key + "max"));
        const std::string ours = f.at(std::string("unknown,") + el + ",rate");
        if (!ours.empty() && !f.at(key + "min").empty()) {
            CHECK(std::stod(f.at(key + "min")) <= std::stod(ours));
            CHECK(std::stod(ours) <= std::stod(f.at(key + "max")));
        }
    }
    CHECK(r.out.find("The same figures with the tracker's check interval 6,7,9,10") != std::string::npos);
    // The other runs do enter the ranges: the schedule moves some figure of these 200 frames.
    long moved = 0;
    for (const auto& [key, value] : f)
        if (key.rfind("schedules,", 0) == 0 && key.size() > 4 && key.compare(key.size() - 4, 4, ",min") == 0) {
            const std::string max = f.at(key.substr(0, key.size() - 4) + ",max");
            moved += !value.empty() && !max.empty() && value != max;
        }
    CHECK(moved > 0);
    CHECK(f.count("episode,0:left_eye,held"));
    CHECK(f.count("episode,1:right_eye,recovery_frames"));
    CHECK(f.at("episodes,all,held").size() > 0);
    CHECK(f.count("events,head,matched"));
    long pose_rows = 0;
    for (const auto& row : read_csv(dir / "eval.csv")) pose_rows += row[0] == "pose" ? 1 : 0;
    // header, covered, false alarms, unknown, mcc, episodes, their summary, events; then the
    // range over the other schedules (min and max) of all but the pose, the per-episode rows,
    // the recovery and truth_no_visibility.
    CHECK(read_csv(dir / "eval.csv").size() - size_t(pose_rows) == 1 + 18 + 12 + 5 + 16 + 10 + 2 + 3 + 2 * (12 + 12 + 5 + 16 + 1 + 3));
    // The pose section: the uncovered frames are the same pictures in both videos, so their
    // poses differ little; an eye under the hand has its own row.
    REQUIRE(f.count("pose,none,yaw_mad"));
    CHECK(std::stod(f.at("pose,none,yaw_mad")) < 1.0);
    CHECK(f.count("pose,none,flagged"));
    CHECK((f.count("pose,left eye,yaw_mad") || f.count("pose,right eye,yaw_mad") || f.count("pose,eyes,yaw_mad")));
    // The measure of the points sees the hand: a hand over an eye moves the 68 points in some
    // of the episode's frames (dlib fits the hand's edge), never in more frames than it has.
    CHECK(std::stod(f.at("episode,0:left_eye,frames_points_off")) > 0);
}

TEST_CASE("fingers across both eyes and brows: both eyes covered, the eye state unknown", "[occlusion]") {
    // Seed 1's third episode over cap13_edit2.mp4 (frames 220-236): the fingers lie along the
    // eye line across both brows, the 68 points stay on the eyes and the eye patches are only
    // somewhat unlike the signer's eyes (z 4-5.4 where 8 is needed alone); under the covered
    // brows they count as covered (the eye state was unknown in none of these frames before).
    const fs::path dir = slface_test::scratch_dir("eval_occlusion_eyes");
    const std::string video = slface_test::media("cap13_edit2.mp4");
    auto r = synth_hands(dir, video, 240, 1);
    r = slface_test::run_program("slface", "eval-occlusion --clean " + q(video) + " --occluded " + q(dir / "m" / "cap13_edit2_hands.mkv") +
                                               " --truth " + q(dir / "m" / "truth.csv") + " --schedules none --csv " + q(dir / "eval.csv"),
                                 dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const auto f = figures(dir / "eval.csv");
    const auto rows = read_csv(dir / "eval.csv");
    const auto frames = [&](const std::string& key) {
        for (const auto& row : rows)
            if (row[0] + "," + row[1] + "," + row[2] == key) return std::stol(row[4]);
        return -1L;
    };
    // The truth: both eyes at least half covered on 7 frames (225-231); the model: all unknown.
    CHECK(frames("unknown,eye,rate") == 7);
    for (const auto& row : rows) CHECK(row[0] != "schedules");  // --schedules none: no other runs
    CHECK(std::stod(f.at("unknown,eye,rate")) == 1.0);
    for (const char* reg : kRegions) {
        INFO(reg);
        CHECK(std::stod(f.at(std::string("false_alarm,") + reg + ",clean_video")) <= 0.02);
        CHECK(std::stod(f.at(std::string("false_alarm,") + reg + ",occluded_clean_frames")) <= 0.02);
    }
}

/// `slface annotate` of DIR/m's hands video with the tracker checking every `interval` frames:
/// of the frames of the episode kind `kind` whose truth column `cov` is at least 0.5, how many
/// (first) and how many with the CSV column `state` unknown (second).
static std::pair<int, int> unknown_under_hand(const fs::path& dir, int interval, const std::string& kind, int cov, int state) {
    const auto r = slface_test::run_program("slface", "annotate " + q(dir / "m" / "cap13_edit2_hands.mkv") + " -o " + q(dir / "out.eaf") +
                                                          " --csv " + q(dir / "out.csv") + " --verify-interval " +
                                                          std::to_string(interval) + " --no-timeseries --force",
                                            dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const auto truth = read_csv(dir / "m" / "truth.csv");
    const auto rows = read_csv(dir / "out.csv");
    REQUIRE(rows.size() == truth.size());
    REQUIRE(rows[0][7] == "eye");
    REQUIRE(rows[0][8] == "mouth_v");
    int covered = 0, unknown = 0;
    for (size_t i = 1; i < truth.size(); ++i) {
        if (truth[i][2] != kind || std::stod(truth[i][size_t(cov)]) < 0.5) continue;
        ++covered;
        unknown += rows[i][size_t(state)].empty() || rows[i][size_t(state)] == "unknown";
    }
    return {covered, unknown};
}

TEST_CASE("a hand that leaves the band around the face calm: the mouth, or the whole face, is unknown", "[occlusion]") {
    const std::string video = slface_test::media("cap13_edit2.mp4");
    SECTION("over the mouth") {
        // Seed 1's last episode over cap13_edit2.mp4 (frames 673-693, the mouth at least half
        // covered on 679-687). With the tracker's check interval at 7 the band stays calm there
        // (z 1.9-2.2, under the 3 that says something crossed the outline) while the mouth is
        // far unlike its own looks (z 20-22) with its contour weakened (74-76% of usual): the
        // mouth's state was known on all 9 frames (scripts/occlusion.sh's schedules table, cap13
        // s1's mouth 72.2%), now on at most one.
        const fs::path dir = slface_test::scratch_dir("eval_occlusion_mouth");
        synth_hands(dir, video, 700, 1);
        const auto [covered, unknown] = unknown_under_hand(dir, 7, "mouth", 3, 8);
        CHECK(covered == 9);
        CHECK(unknown >= 8);
    }
    SECTION("over the whole face") {
        // Seed 5's second episode (frames 139-148, the face at least half covered on 140-148): at check interval 7 the band reads 1.9-2.5 under the held box while the face
        // region is 27-31 spreads from its looks; the eye state was known on 7 of the 9 frames
        // (cap13 s5's eye 66.7% in the schedules table), now on none.
        const fs::path dir = slface_test::scratch_dir("eval_occlusion_face");
        synth_hands(dir, video, 160, 5);
        const auto [covered, unknown] = unknown_under_hand(dir, 7, "face", 8, 7);
        CHECK(covered == 9);
        CHECK(unknown == 9);
    }
}

TEST_CASE("a video evaluated against itself without hands has the clean run's figures", "[occlusion]") {
    const fs::path dir = slface_test::scratch_dir("eval_occlusion_self");
    const std::string video = slface_test::media("cap13_edit2.mp4");
    {
        std::ofstream t(dir / "truth.csv");
        t << "frame,episode,kind,cov_mouth,cov_left_eye,cov_right_eye,cov_left_brow,cov_right_brow,cov_face,hand_near\n";
        // 600 frames: the video's turns (frames 503-580) give HeadMovement events to list.
        for (int i = 0; i < 600; ++i) t << i << ",-1,none,0,0,0,0,0,0,0\n";
    }
    // --schedules 8: the videos again with the default check interval, the same analysis: every
    // figure's range is the figure itself.
    const auto r = slface_test::run_program("slface", "eval-occlusion --clean " + q(video) + " --occluded " + q(video) + " --truth " +
                                                          q(dir / "truth.csv") + " --labels " +
                                                          q(std::string(SLFACE_TEST_SOURCE_DIR) + "/../data/annotations/cap13_edit2.labels.csv") +
                                                          " --schedules 8 --verify-interval 8 --csv " + q(dir / "eval.csv"),
                                            dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const auto f = figures(dir / "eval.csv");
    for (const char* reg : kRegions)
        CHECK(f.at(std::string("false_alarm,") + reg + ",occluded_clean_frames") == f.at(std::string("false_alarm,") + reg + ",clean_video"));
    for (const char* el : kElements) {
        CHECK(f.at(std::string("mcc,") + el + ",occluded_uncovered") == f.at(std::string("mcc,") + el + ",clean_same_frames"));
        CHECK(f.at(std::string("mcc,") + el + ",clean_same_frames") == f.at(std::string("mcc,") + el + ",clean_all_labelled"));
    }
    CHECK(f.at("events,head,matched") == f.at("events,head,clean"));
    // Each clean event is listed with what became of it: here all matched.
    long listed = 0;
    for (const std::string& line : slface_test::lines_of(r.out))
        listed += line.size() > 9 && line.compare(line.size() - 9, 9, "  matched") == 0;
    CHECK(listed == std::stol(f.at("events,head,clean")));
    CHECK(listed > 0);
    CHECK(r.out.find("missed; its pose flagged") == std::string::npos);
    long ranges = 0;
    for (const auto& [key, value] : f) {
        if (key.rfind("schedules,", 0) != 0) continue;
        // schedules,SECTION:ITEM:METRIC,min|max -> SECTION,ITEM,METRIC
        std::string figure = key.substr(10, key.rfind(',') - 10);
        std::replace(figure.begin(), figure.end(), ':', ',');
        INFO(key);
        REQUIRE(f.count(figure));
        CHECK(value == f.at(figure));
        ++ranges;
    }
    CHECK(ranges == 2 * (12 + 12 + 5 + 16 + 1 + 3));
    CHECK(std::stod(f.at("pose,none,yaw_mad")) == 0.0);  // the same frames: the same poses
    CHECK(std::stod(f.at("pose,none,roll_mad")) == 0.0);
}

TEST_CASE("eval-occlusion reports far turns by yaw bin", "[occlusion]") {
    const auto f = evaluate_turn("eval_occlusion_turn", "--frames 25 --fps 5 --size 320x240");
    for (const char* bin : {"0-30", "30-60", "60-75", "75-90", "all"}) {
        CHECK(f.count(std::string("turn,") + bin + ",present"));
        CHECK(f.count(std::string("turn,") + bin + ",sign_right"));
        CHECK(f.count(std::string("turn,") + bin + ",yaw_mae"));
    }
    // 5 fps over 5 s: frames at |yaw| < 30 are a frontal-ish rendered head, found.
    CHECK(std::stod(f.at("turn,0-30,present")) > 0.5);
}

TEST_CASE("a rendered turn to +-75 degrees: past 60 the yaw is the profile's, not a failed fit held as covered", "[occlusion]") {
    // scripts/occlusion.sh's +-75 turn. Coming back from the left profile the frontal detector
    // fires on the face still turned about 57 degrees; the 68 points placed on it fall back to a
    // frontal shape, the visibility model calls the face covered, and the tracker used to hold
    // that box for 50 frames with a yaw of -18 to -35 (60-75: MAE 21.8 degrees).
    const auto f = evaluate_turn("eval_occlusion_turn75", "--max-yaw 75 --frames 250");
    CHECK(std::stod(f.at("turn,all,present")) >= 0.95);
    CHECK(std::stod(f.at("turn,all,sign_right")) >= 0.95);
    CHECK(std::stod(f.at("turn,60-75,yaw_mae")) <= 8.0);  // measured 3.96 (21.8 before)
    // The target, within +-60: met with the profile box's yaw (models/profile_yaw.txt),
    // 11.3 with the fixed 70 degrees of every profile frame. MakeHuman, this turning head, is
    // among the model's training heads (other renders); left out of the training the MAE here
    // is 10.6 (docs/RESULTS.md): this holds the shipped model on a head it knows.
    CHECK(std::stod(f.at("turn,all,yaw_mae")) <= 8.0);
}

TEST_CASE("eval-occlusion refuses bad input with a one-line reason", "[occlusion]") {
    const fs::path dir = slface_test::scratch_dir("eval_occlusion_bad");
    const std::string video = slface_test::media("cap13_edit2.mp4");
    {
        std::ofstream(dir / "bad.csv") << "frame,yaw\n0,1\n";
        std::ofstream t(dir / "truth.csv");
        t << "frame,episode,kind,cov_mouth,cov_left_eye,cov_right_eye,cov_left_brow,cov_right_brow,cov_face,hand_near\n0,-1,none,0,0,0,0,0,0,0\n";
        std::ofstream(dir / "labels.csv") << "tier,first_frame,last_frame,value\nNoses,0,3,long\n";
    }
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"", "give --clean, --occluded and --truth"},
        {"--clean " + q(video) + " --truth " + q(dir / "truth.csv"), "go together"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "bad.csv"), "not a slface-synth hands truth"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --labels " + q(dir / "labels.csv"),
         "labels.csv:2: unknown tier 'Noses'"},
        {"--turn-video " + q(video) + " --turn-truth " + q(dir / "bad.csv"), "not a slface-synth track truth"},
        {"--turn-video " + q(video) + " --turn-truth " + q(dir / "bad.csv") + " --schedules 7", "--schedules needs --clean"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --schedules 7,0",
         "'0' is not a check interval"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --schedules 7,", "ends without an interval"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --verify-interval 0", "--verify-interval"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --schedules +7",
         "'+7' is not a check interval"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "truth.csv") + " --schedules 7,,8",
         "'' is not a check interval"},
        {"--clean " + q(video) + " --occluded " + q(video) + " --truth " + q(dir / "none.csv"), "cannot read --truth"},
    };
    for (const auto& c : cases) {
        const auto r = slface_test::run_program("slface", "eval-occlusion " + c.args, dir);
        INFO(c.args << "\n" << r.err);
        CHECK(r.status == 2);
        CHECK(r.err.find(c.message) != std::string::npos);
        CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    }
    const auto r = slface_test::run_program("slface-synth", "hands --video " + q(dir / "missing.mp4") + " --out " + q(dir / "x"), dir);
    CHECK(r.status == 2);
    CHECK(r.err.find("no such video") != std::string::npos);
}
