// The complete export end to end through the command line: every tier, --merge into a
// linguist's file keeping all of it, the timeline and overlay outputs, and train-states /
// eval-states on the hand annotations in data/annotations.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "slface/io/eaf.hpp"
#include "slface/states/states.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using slface_test::Run;

namespace {

using slface_test::run_slface;
std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
fs::path annotations() { return fs::path(SLFACE_TEST_SOURCE_DIR).parent_path() / "data" / "annotations"; }

// Against the EAF 3.0 schema, ../shared's or the project's own copy (always there).
void check_schema(const fs::path& eaf) {
    const std::string cmd = "xmllint --noout --schema " + q(fs::path(slface_test::schema_path())) + " " + q(eaf) + " 2>/dev/null";
    CHECK(std::system(cmd.c_str()) == 0);
}

// tier id -> (annotation count, first value, last end) of an .eaf, for comparing contents.
std::map<std::string, std::tuple<std::size_t, std::string, double>> tier_summary(const slface::EafContents& c) {
    std::map<std::string, std::tuple<std::size_t, std::string, double>> out;
    for (const auto& t : c.tiers)
        out[t.id] = {t.annotations.size(), t.annotations.empty() ? "" : t.annotations.front().value,
                     t.annotations.empty() ? 0.0 : t.annotations.back().end_ms};
    return out;
}

const char* our_tiers[] = {"HeadYaw", "HeadPitch", "HeadRoll", "HeadMovement", "Eyebrows",
                           "Eyes", "MouthVertical", "MouthHorizontal", "Blink"};

}  // namespace

TEST_CASE("annotate --merge adds every tier to a linguist's file and keeps all of it") {
    const auto dir = slface_test::scratch_dir("annotate_merge");
    const std::string video = slface_test::media("franck.mp4");
    // The linguist's file: the project's own ELAN fixture, the same with or without ../shared
    // (a copy: the in-place merge below writes beside it).
    const fs::path original = dir / "linguist.eaf";
    fs::copy_file(fs::path(slface_test::linguist_eaf()), original);
    const std::string before = slface_test::slurp(original);
    const auto before_tiers = tier_summary(slface::read_eaf(original.string()));

    // Into a new file: the original is untouched.
    const fs::path merged = dir / "merged.eaf";
    const std::string common = " --max-frames 96 --quiet --timeline " + q(dir / "t.png") + " --overlay " + q(dir / "o.mp4");
    Run r = run_slface("annotate " + q(video) + " -o " + q(merged) + " --merge " + q(original) + common, dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    CHECK(slface_test::slurp(original) == before);
    CHECK(slface::check_eaf(merged.string()).empty());
    check_schema(merged);
    const auto after = slface::read_eaf(merged.string());
    const auto after_tiers = tier_summary(after);
    for (const auto& [id, summary] : before_tiers) {
        INFO(id);
        REQUIRE(after_tiers.count(id) == 1);
        CHECK(after_tiers.at(id) == summary);
    }
    for (const char* t : our_tiers) {
        INFO(t);
        CHECK(after.tier(t) != nullptr);
    }
    // The state tiers carry their Table 4 vocabularies.
    const auto* eyes = after.tier("Eyes");
    REQUIRE(eyes);
    REQUIRE(after.vocabulary(eyes->vocabulary_id));
    std::set<std::string> values;
    for (const auto& e : after.vocabulary(eyes->vocabulary_id)->entries) values.insert(e.value);
    // Progressive or absolute, whichever set the shipped eye model was trained on.
    CHECK((values == std::set<std::string>{"closed", "squint", "open", "wide"} ||
           values == std::set<std::string>{"closed", "open"}));
    for (const auto& a : eyes->annotations) CHECK(values.count(a.value) == 1);

    // The timeline and the overlay exist and are real images / video of the clip.
    const cv::Mat png = cv::imread((dir / "t.png").string());
    CHECK(png.cols > 400);
    cv::VideoCapture cap((dir / "o.mp4").string());
    REQUIRE(cap.isOpened());
    CHECK(cap.get(cv::CAP_PROP_FRAME_COUNT) >= 96);

    // Merging again into the same file is refused (the tiers are there) and changes nothing.
    const std::string merged_text = slface_test::slurp(merged);
    r = run_slface("annotate " + q(video) + " -o " + q(merged) + " --merge " + q(merged) + " --max-frames 48 --quiet", dir);
    CHECK(r.status != 0);
    CHECK(r.err.find("HeadYaw") != std::string::npos);
    CHECK(slface_test::slurp(merged) == merged_text);

    // In place with --replace-ours: our tiers are replaced, the original kept as a backup; the
    // time-series files of the first merge are earlier outputs, replaced only with --force.
    r = run_slface("annotate " + q(video) + " -o " + q(merged) + " --merge " + q(merged) +
                       " --replace-ours --max-frames 48 --quiet",
                   dir);
    CHECK(r.status != 0);
    CHECK(r.err.find("merged_timeseries.csv: file exists") != std::string::npos);
    CHECK(slface_test::slurp(merged) == merged_text);
    CHECK_FALSE(fs::exists(dir / "merged.eaf.bak"));
    r = run_slface("annotate " + q(video) + " -o " + q(merged) + " --merge " + q(merged) +
                       " --replace-ours --force --max-frames 48 --quiet",
                   dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(slface_test::slurp(dir / "merged.eaf.bak") == merged_text);
    CHECK(slface::check_eaf(merged.string()).empty());
    check_schema(merged);
    const auto again = tier_summary(slface::read_eaf(merged.string()));
    for (const auto& [id, summary] : before_tiers) CHECK(again.at(id) == summary);
    CHECK(again.size() == after_tiers.size());

    // A file that is not EAF is refused before the analysis, and nothing is written.
    std::ofstream(dir / "notes.eaf") << "not xml at all\n";
    r = run_slface("annotate " + q(video) + " -o " + q(dir / "x.eaf") + " --merge " + q(dir / "notes.eaf"), dir);
    CHECK(r.status != 0);
    CHECK(r.err.find("notes.eaf") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "x.eaf"));
}

TEST_CASE("train-states and eval-states on the hand annotations") {
    const auto dir = slface_test::scratch_dir("train_states");
    const fs::path cap13_eaf = annotations() / "cap13_edit2.eaf", franck_eaf = annotations() / "franck.eaf";
    REQUIRE(fs::exists(cap13_eaf));
    REQUIRE(fs::exists(franck_eaf));
    const std::string pairs = " --video " + q(slface_test::media("cap13_edit2.mp4")) + " --eaf " + q(cap13_eaf) +
                              " --video " + q(slface_test::media("franck.mp4")) + " --eaf " + q(franck_eaf) +
                              " --max-frames 300 --quiet";
    Run r = run_slface("train-states" + pairs + " --element-labels eye=absolute -o " + q(dir / "m"), dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const auto set = slface::StateClassifier::load((dir / "m" / "states.txt").string());
    REQUIRE(set.get(slface::FacialElement::eye) != nullptr);
    CHECK(set.get(slface::FacialElement::eye)->labels() == slface::LabelSet::absolute);
    CHECK(set.get(slface::FacialElement::vertical_mouth) != nullptr);
    // Refuses to overwrite.
    r = run_slface("train-states" + pairs + " -o " + q(dir / "m"), dir);
    CHECK(r.status != 0);
    CHECK(r.err.find("exists") != std::string::npos);
    // A tier map naming tiers the file does not have is a clear error before any analysis.
    r = run_slface("train-states --video " + q(slface_test::media("cap13_edit2.mp4")) + " --eaf " + q(cap13_eaf) +
                       " --tier eye=Nope --tier eyebrow=Nope --tier mouth_v=Nope --tier mouth_h=Nope -o " + q(dir / "n"),
                   dir);
    CHECK(r.status != 0);
    CHECK(r.err.find("Nope") != std::string::npos);
    r = run_slface("train-states" + pairs + " --element-labels eye=sideways -o " + q(dir / "n"), dir);
    CHECK(r.status == 2);
    // Unpaired inputs.
    r = run_slface("train-states --video a.mp4 -o " + q(dir / "n"), dir);
    CHECK(r.status == 2);

    // eval-states: one row per configuration, an MCC per held-out video, a box plot.
    r = run_slface("eval-states" + pairs + " --landmarks dlib --classifiers nb --label-sets absolute --plot " +
                       q(dir / "box.png") + " --csv " + q(dir / "mcc.csv"),
                   dir);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const std::string csv = slface_test::slurp(dir / "mcc.csv");
    CHECK(csv.rfind("element,labels,classifier,landmarks,cap13_edit2,franck,mean\n", 0) == 0);
    CHECK(csv.find("eye,absolute,nb,dlib,") != std::string::npos);
    CHECK(cv::imread((dir / "box.png").string()).cols > 100);
}

// The shipped model is what its documented command writes (README's model table, docs/STATES.md):
// scripts/states.sh train into a scratch folder, compared with models/states.txt word by word,
// numbers to within 1e-7, relative above 1 and absolute below (the same code on another CPU may
// round a last bit differently; the standardised means, about 1e-15, are rounding noise).
// A change to the tracker, the points or the features moves the features the model is trained
// on, and this fails until models/states.txt is trained again (and the figures that use it are
// measured again: docs/RESULTS.md).
TEST_CASE("the shipped models/states.txt is what scripts/states.sh train writes") {
    const auto dir = slface_test::scratch_dir("states_reproduced");
    const fs::path source = fs::path(SLFACE_TEST_SOURCE_DIR).parent_path();
    const fs::path build = fs::path(slface_test::bin_dir()).parent_path();
    slface_test::media("cap13_edit2.mp4");  // both videos there (media() says what is missing)
    const std::string media = fs::path(slface_test::media("franck.mp4")).parent_path().string();
    const std::string cmd = "SLFACE_MEDIA_DIR=" + q(media) + " sh " + q(source / "scripts" / "states.sh") + " train " +
                            q(build) + " " + q(dir) + " >" + q(dir / "out.txt") + " 2>&1";
    const int status = std::system(cmd.c_str());
    INFO(slface_test::slurp(dir / "out.txt"));
    REQUIRE(status == 0);
    const auto words = [](const fs::path& p) {
        std::istringstream in(slface_test::slurp(p));
        std::vector<std::string> out;
        for (std::string w; in >> w;) out.push_back(w);
        return out;
    };
    REQUIRE(fs::exists(dir / "states.txt"));
    REQUIRE(fs::exists(source / "models" / "states.txt"));
    const auto made = words(dir / "states.txt"), shipped = words(source / "models" / "states.txt");
    {
        std::size_t first = 0;  // the first word that differs, for the message
        while (first < std::min(made.size(), shipped.size()) && made[first] == shipped[first]) ++first;
        INFO("written " << made.size() << " words, shipped " << shipped.size() << "; the first to differ: word " << first);
        REQUIRE(made.size() == shipped.size());
    }
    std::size_t numbers = 0, differing = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < made.size(); ++i) {
        char* end_a = nullptr;
        char* end_b = nullptr;
        const double a = std::strtod(made[i].c_str(), &end_a), b = std::strtod(shipped[i].c_str(), &end_b);
        const bool both_numbers = *end_a == '\0' && *end_b == '\0' && end_a != made[i].c_str() && end_b != shipped[i].c_str();
        if (!both_numbers) {
            INFO("word " << i << ": " << made[i] << " written, " << shipped[i] << " shipped");
            CHECK(made[i] == shipped[i]);
            continue;
        }
        ++numbers;
        const double off = std::abs(a - b) / std::max(1.0, std::max(std::abs(a), std::abs(b)));
        worst = std::max(worst, off);
        if (!(off <= 1e-7)) ++differing;  // NaN (a "nan" word) counts as differing
    }
    INFO(numbers << " numbers, " << differing << " differ by more than 1e-7 of their size (worst " << worst << ")");
    CHECK(numbers > 1000);
    CHECK(differing == 0);
}
