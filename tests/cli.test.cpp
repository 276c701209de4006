// The slface command line, run as a user runs it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "slface/io/eaf.hpp"
#include "slface/version.h"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
using slface_test::Run;
using slface_test::slurp;
using slface_test::run_slface;

using slface_test::count_lines;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
}  // namespace

TEST_CASE("every command has --help, and mistakes give one line and exit 2") {
    const auto dir = slface_test::scratch_dir("cli_help");
    for (const std::string cmd : {"--help", "pose --help", "annotate --help", "bench --help", "check-eaf --help"}) {
        INFO(cmd);
        const Run r = run_slface(cmd, dir);
        CHECK(r.status == 0);
        CHECK(r.out.find("usage: slface") != std::string::npos);
    }
    const Run v = run_slface("version", dir);
    CHECK(v.status == 0);
    CHECK(v.out == "slface " SLFACE_VERSION_STRING "\n");
    for (const std::string cmd : {"frobnicate", "annotate --bogus x.mp4 -o y.eaf", "annotate x.mp4", "pose",
                                  "annotate a.mp4 -o b.eaf --yaw-threshold ten"}) {
        INFO(cmd);
        const Run r = run_slface(cmd, dir);
        CHECK(r.status == 2);
        CHECK(count_lines(r.err) == 1);
    }
}

// The value after `label` on the line of `text` that starts (after spaces) with `label`; -1 when absent.
double value_after(const std::string& text, const std::string& label) {
    std::istringstream lines(text);
    for (std::string line; std::getline(lines, line);) {
        const auto start = line.find_first_not_of(' ');
        if (start == std::string::npos || line.compare(start, label.size(), label) != 0) continue;
        return std::strtod(line.c_str() + start + label.size(), nullptr);
    }
    return -1;
}

TEST_CASE("slface bench times both pipelines and says where each one's time goes") {
    const auto dir = slface_test::scratch_dir("cli_bench");
    const Run r = run_slface("bench " + q(slface_test::media("franck.mp4")) + " --max-frames 60", dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("60 frames") != std::string::npos);
    CHECK(r.out.find("face in 60 (100.0%)") != std::string::npos);
    const double slface_ms = value_after(r.out, "slface:");
    const double baseline_ms = value_after(r.out, "baseline:");
    REQUIRE(slface_ms > 0);
    REQUIRE(baseline_ms > 0);
    CHECK(value_after(r.out, "decode:") > 0);
    CHECK(value_after(r.out, "of decoding:") > 0);
    // The pipeline with and without the occlusion model, each twice, and what it costs.
    std::smatch occlusion;
    REQUIRE(std::regex_search(r.out, occlusion, std::regex("occlusion model: (-?[0-9.]+)% of slface's time \\(slface ([0-9.]+) and "
                                                           "([0-9.]+) ms/frame with it, ([0-9.]+) and ([0-9.]+) without")));
    for (int k = 2; k <= 5; ++k) CHECK(std::stod(occlusion[k]) > 0);
    CHECK(std::stod(occlusion[1]) < 100);
    // Each pipeline's stages and its rest are its whole time.
    const double detector = value_after(r.out, "baseline  HOG detector"), predictor = value_after(r.out, "68-point predictor");
    const double pnp = value_after(r.out, "solvePnP"), base_rest = value_after(r.out, "the rest");
    CHECK(detector > 0);
    CHECK(predictor > 0);
    CHECK(pnp > 0);
    CHECK(base_rest >= 0);
    CHECK(detector + predictor + pnp + base_rest == Approx(baseline_ms).margin(0.02));
    double staged = 0;
    const std::string slface_part = r.out.substr(r.out.find("slface    tracker"));
    for (const char* stage : {"slface    tracker", "visibility model", "pose, 22 points, features", "smoothing, callback", "the rest"}) {
        INFO(stage);
        const double ms = value_after(slface_part, stage);
        CHECK(ms >= 0);
        staged += ms;
    }
    const auto second_predictor = r.out.find("68-point predictor", r.out.find("slface    tracker"));
    REQUIRE(second_predictor != std::string::npos);
    staged += std::strtod(r.out.c_str() + second_predictor + std::string("68-point predictor").size(), nullptr);
    CHECK(staged == Approx(slface_ms).margin(0.02));
    // A face in every frame: a fit and a visibility call on each (two on a refit).
    std::smatch fits, calls;
    REQUIRE(std::regex_search(r.out, fits, std::regex("predictor +[0-9.]+ +[0-9.]+% +([0-9]+) fits")));
    REQUIRE(std::regex_search(r.out, calls, std::regex("visibility model +[0-9.]+ +[0-9.]+% +([0-9]+) calls")));
    CHECK(std::stoi(fits[1]) >= 60);
    CHECK(std::stoi(calls[1]) == std::stoi(fits[1]));
    CHECK(value_after(r.out, "detector, whole frame") <= value_after(r.out, "slface    tracker"));
}

TEST_CASE("slface pose prints a CSV row per face; no face is no row; unreadable files fail") {
    const auto dir = slface_test::scratch_dir("cli_pose");
    const Run r = run_slface("pose --csv " + q(slface_test::astronaut()) + " " + q(slface_test::grace_hopper()), dir);
    CHECK(r.status == 0);
    std::istringstream lines(r.out);
    std::string header, row;
    std::getline(lines, header);
    CHECK(header == "image,face,x,y,w,h,yaw,pitch,roll");
    int rows = 0;
    while (std::getline(lines, row)) {
        ++rows;
        CHECK(std::count(row.begin(), row.end(), ',') == 8);
    }
    CHECK(rows == 2);

    const fs::path blank = dir / "blank.png";
    cv::imwrite(blank.string(), cv::Mat(200, 200, CV_8UC3, cv::Scalar(200, 200, 200)));
    const Run none = run_slface("pose --csv " + q(blank), dir);
    CHECK(none.status == 0);
    CHECK(none.out == "image,face,x,y,w,h,yaw,pitch,roll\n");

    const fs::path text = dir / "photo.jpg";
    std::ofstream(text) << "not a photo";
    for (const fs::path& bad : {dir / "missing.jpg", text}) {
        INFO(bad);
        const Run b = run_slface("pose --csv " + q(bad), dir);
        CHECK(b.status != 0);
        CHECK(count_lines(b.err) == 1);
        CHECK(b.err.find(bad.string()) != std::string::npos);
    }
}

TEST_CASE("slface annotate writes a valid .eaf and CSV, refuses to overwrite, and leaves nothing on failure") {
    const auto dir = slface_test::scratch_dir("cli_annotate");
    const std::string video = slface_test::media("franck.mp4");
    const fs::path eaf = dir / "franck.eaf", csv = dir / "franck.csv";
    const std::string args = "annotate " + q(video) + " -o " + q(eaf) + " --csv " + q(csv) + " --max-frames 120";
    const Run r = run_slface(args, dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("face found in 120 (100.0%)") != std::string::npos);
    REQUIRE(fs::exists(eaf));
    CHECK(slface::check_eaf(eaf.string()).empty());
    const std::string text = slurp(eaf);
    // Every tier of the complete export (the shipped state models are in models/).
    for (const char* tier : {"HeadYaw", "HeadPitch", "HeadRoll", "HeadMovement", "Eyebrows", "Eyes", "MouthVertical",
                             "MouthHorizontal", "Blink"})
        CHECK(text.find("TIER_ID=\"" + std::string(tier) + "\"") != std::string::npos);
    CHECK(text.find("LINKED_FILE_DESCRIPTOR") != std::string::npos);
    CHECK(fs::exists(dir / "franck_timeseries.csv"));
    CHECK(fs::exists(dir / "franck_tsconf.xml"));
    CHECK(text.find("RELATIVE_MEDIA_URL") != std::string::npos);
    // Against the EAF 3.0 schema, ../shared's or the project's own copy (always there).
    const std::string schema = "xmllint --noout --schema " + q(fs::path(slface_test::schema_path())) + " " + q(eaf) + " 2>/dev/null";
    CHECK(std::system(schema.c_str()) == 0);
    const std::string rows = slurp(csv);
    CHECK(rows.rfind("frame,time_ms,face,yaw,pitch,roll,eyebrow,eye,mouth_v,mouth_h,head_movement,blink,face_source,"
                     "pose_confidence,vis_mouth,vis_left_eye,vis_right_eye,vis_left_brow,vis_right_brow,vis_face,occlusion\n",
                     0) == 0);
    CHECK(count_lines(rows) == 121);
    // The state columns are filled with Table 4 names for frames with a face.
    const std::string second = rows.substr(rows.find('\n') + 1, rows.find('\n', rows.find('\n') + 1) - rows.find('\n') - 1);
    CHECK(std::count(second.begin(), second.end(), ',') == 20);
    std::vector<std::string> cells;
    std::istringstream fields(second);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    REQUIRE(cells.size() >= 10);
    for (std::size_t c = 6; c < 10; ++c) CHECK(!cells[c].empty());

    // A second run without --force refuses and keeps both files as they were.
    const Run again = run_slface(args, dir);
    CHECK(again.status != 0);
    CHECK(again.err.find("exists") != std::string::npos);
    CHECK(slurp(eaf) == text);
    CHECK(slurp(csv) == rows);
    CHECK(run_slface(args + " --force", dir).status == 0);

    // Bad input: a clear error, a non-zero exit, no output file.
    const fs::path text_video = dir / "notes.mp4";
    std::ofstream(text_video) << "a text file named like a video\n";
    for (const fs::path& bad : {dir / "missing.mp4", text_video}) {
        INFO(bad);
        const fs::path out = dir / "bad.eaf";
        const Run b = run_slface("annotate " + q(bad) + " -o " + q(out), dir);
        CHECK(b.status != 0);
        CHECK(b.err.find(bad.string()) != std::string::npos);
        CHECK_FALSE(fs::exists(out));
    }
    const Run nowhere = run_slface("annotate " + q(video) + " -o " + q(dir / "no" / "such" / "x.eaf"), dir);
    CHECK(nowhere.status != 0);
    for (const auto& entry : fs::directory_iterator(dir)) {
        const std::string name = entry.path().filename().string();
        CHECK((name == "franck.eaf" || name == "franck.csv" || name == "notes.mp4" || name == "stdout.txt" ||
               name == "stderr.txt" || name == "franck_timeseries.csv" || name == "franck_tsconf.xml"));
    }
}

TEST_CASE("slface annotate --assume-visible leaves the occlusion model out") {
    const auto dir = slface_test::scratch_dir("cli_assume_visible");
    const std::string video = slface_test::media("cap13_edit2.mp4");
    const fs::path csv = dir / "cap13.csv";
    const Run r = run_slface("annotate " + q(video) + " -o " + q(dir / "cap13.eaf") + " --csv " + q(csv) +
                                 " --max-frames 80 --assume-visible --no-timeseries",
                             dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const std::vector<std::string> lines = slface_test::lines_of(slurp(csv));
    REQUIRE(lines.size() == 81);
    const auto split = [](const std::string& line) {  // the slface CSV: plain commas, no quoting
        std::vector<std::string> out;
        std::istringstream in(line);
        for (std::string cell; std::getline(in, cell, ',');) out.push_back(cell);
        if (!line.empty() && line.back() == ',') out.emplace_back();
        return out;
    };
    const std::vector<std::string> head = split(lines[0]);
    const auto column = [&](const std::string& name) {
        return std::size_t(std::find(head.begin(), head.end(), name) - head.begin());
    };
    REQUIRE(column("occlusion") < head.size());
    REQUIRE(column("vis_mouth") < head.size());
    for (std::size_t i = 1; i < lines.size(); ++i) {
        const std::vector<std::string> row = split(lines[i]);
        INFO(lines[i]);
        REQUIRE(row.size() == head.size());
        for (const char* name : {"vis_mouth", "vis_left_eye", "vis_right_eye", "vis_left_brow", "vis_right_brow", "vis_face"})
            CHECK(row[column(name)] == "1.000");
        CHECK(row[column("occlusion")].empty());
        CHECK(row[column("pose_confidence")] == "1.000");
    }
}
