// Issue 3 end to end, as a user runs it: render ground truth, train the SVR, evaluate it
// (Tables 1 and 2) and follow a rendered trajectory (Table 3).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "slface/headpose/head_pose.hpp"
#include "slface/headpose/profile_yaw.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
using slface_test::Run;
using slface_test::slurp;
Run run(const std::string& program, const std::string& args, const fs::path& dir) {
    return slface_test::run_program(program, args, dir);
}
std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// The correlation printed for `angle` by eval-track.
double correlation(const std::string& out, const std::string& angle) {
    std::smatch m;
    const std::regex row("\n" + angle + R"(\s+([-0-9.]+))");
    REQUIRE(std::regex_search(out, m, row));
    return std::stod(m[1].str());
}
}  // namespace

TEST_CASE("train-pose, eval-pose and eval-track on rendered heads") {
    const fs::path dir = slface_test::scratch_dir("pose_cli");
    const fs::path grid = dir / "grid";
    Run r = run("slface-synth", "grid --out " + q(grid) + " --heads makehuman,cyber1 --per-cell 2 --seed 5", dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const fs::path truth = grid / "truth.csv";
    REQUIRE(fs::exists(truth));

    // Train: a model file with its provenance; a second run refuses to overwrite it.
    const fs::path models = dir / "models";
    fs::create_directories(models);
    const fs::path model = models / "svr_pose.txt";
    r = run("slface", "train-pose --truth " + q(truth) + " --yaw-variant 9 --pitch-variant 1 -o " + q(model), dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const std::string text = slurp(model);
    CHECK(text.rfind("# slface svr head pose v1\n# trained by: slface train-pose", 0) == 0);
    CHECK(run("slface", "train-pose --truth " + q(truth) + " -o " + q(model), dir).status != 0);
    CHECK(slurp(model) == text);

    // The trained SVR turns with the head: yaw sign and order on fresh renders.
    const slface::SvrHeadPose svr(model.string());
    CHECK(svr.yaw_variant().index() == 8);
    double yaw_at[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
        const fs::path png = dir / ("turn" + std::to_string(k) + ".png");
        REQUIRE(run("slface-synth", "render --out " + q(png) + " --yaw " + (k ? "25" : "-25") + " --seed 9", dir).status == 0);
        const Run p = run("slface", "pose --csv --pose svr --models " + q(models) + " " + q(png), dir);
        REQUIRE(p.status == 0);
        std::istringstream lines(p.out);
        std::string header, row;
        std::getline(lines, header);
        REQUIRE(std::getline(lines, row));
        std::vector<std::string> cells;
        std::stringstream cs(row);
        for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
        REQUIRE(cells.size() == 9);
        yaw_at[k] = std::stod(cells[6]);
    }
    INFO("yaw at -25: " << yaw_at[0] << ", at +25: " << yaw_at[1]);
    CHECK(yaw_at[0] < -8);
    CHECK(yaw_at[1] > 8);

    // Tables 1 and 2, leave one identity out, for two variants.
    r = run("slface", "eval-pose --truth " + q(truth) + " --variants 1,9", dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("leave one identity out") != std::string::npos);
    CHECK(r.out.find("Table 1") != std::string::npos);
    CHECK(r.out.find("8 x x(y)") != std::string::npos);
    CHECK(r.out.find("PnP (mean face)") != std::string::npos);

    // Table 3 on a rendered trajectory with every angle moving.
    const fs::path track = dir / "track";
    REQUIRE(run("slface-synth", "track --out " + q(track) + " --head makehuman --motion mixed --frames 80 --seed 4", dir).status == 0);
    r = run("slface", "eval-track " + q(track / "makehuman_mixed.mp4") + " --truth " + q(track / "truth.csv") + " --pose pnp", dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    CHECK(correlation(r.out, "yaw") > 0.9);
    CHECK(correlation(r.out, "pitch") > 0.8);
    CHECK(correlation(r.out, "roll") > 0.9);

    // Bad input: a missing truth file, a truth file of the wrong shape.
    CHECK(run("slface", "eval-pose --truth " + q(dir / "missing.csv"), dir).status != 0);
    std::ofstream(dir / "wrong.csv") << "a,b\n1,2\n";
    const Run wrong = run("slface", "train-pose --truth " + q(dir / "wrong.csv") + " -o " + q(dir / "x.txt"), dir);
    CHECK(wrong.status != 0);
    CHECK(wrong.err.find("header") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "x.txt"));
}

TEST_CASE("train-profile-yaw on rendered far turns: a model that loads and turns with the head, its errors by head") {
    const fs::path dir = slface_test::scratch_dir("profile_yaw_cli");
    const fs::path grid = dir / "grid";
    Run r = run("slface-synth", "grid --out " + q(grid) + " --heads makehuman,cyber2 --yaw 40:10:80 --pitch 0 --per-cell 2 --seed 5 --plain 0.5",
                dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const fs::path truth = grid / "truth.csv";
    const fs::path model = dir / "profile_yaw.txt";
    fs::remove(model);
    r = run("slface", "train-profile-yaw --truth " + q(truth) + " --folds 2 -o " + q(model), dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    // Two heads, two folds: each head is left out once, and its error is printed.
    CHECK(r.out.find("  makehuman ") != std::string::npos);
    CHECK(r.out.find("  cyber2 ") != std::string::npos);
    CHECK(r.out.find("cross-validated |yaw| MAE") != std::string::npos);
    CHECK(r.out.find("folds: of whole identities") != std::string::npos);
    const std::string text = slurp(model);
    CHECK(text.rfind("# slface profile yaw v1\n# trained by: slface train-profile-yaw", 0) == 0);
    const slface::ProfileYaw loaded(model.string());
    CHECK(loaded.min_abs_yaw() >= 35);
    CHECK(loaded.max_abs_yaw() <= 85);
    // An existing model is kept; bad input gets one line and no file.
    const Run again = run("slface", "train-profile-yaw --truth " + q(truth) + " -o " + q(model), dir);
    CHECK(again.status != 0);
    CHECK(again.err.find("exists") != std::string::npos);
    CHECK(slurp(model) == text);
    std::ofstream(dir / "wrong.csv") << "a,b\n1,2\n";
    const Run wrong = run("slface", "train-profile-yaw --truth " + q(dir / "wrong.csv") + " -o " + q(dir / "y.txt"), dir);
    CHECK(wrong.status != 0);
    CHECK(wrong.err.find("header") != std::string::npos);
    CHECK(std::count(wrong.err.begin(), wrong.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(dir / "y.txt"));
    CHECK(run("slface", "train-profile-yaw -o " + q(dir / "y.txt"), dir).status == 2);
    CHECK(run("slface-synth", "grid --out " + q(dir / "g2") + " --plain 2", dir).status != 0);
}
