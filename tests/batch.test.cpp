// `slface batch` run as a corpus maintainer runs it: six real clips (one of them corrupt) from a
// manifest, one merged into a linguist's file; a rerun that skips what was done; a batch killed
// with SIGKILL half-way and run again; shards that partition the batch the same way whatever the
// listing order, gathered by --summary; the same tiers as `slface annotate`.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "slface/io/eaf.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using slface_test::Run;
using slface_test::slurp;

namespace {

using slface_test::run_slface;
std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// A clip of `frames` frames of a sample video from frame `start`, written with OpenCV.
fs::path make_clip(const fs::path& out, const std::string& media, int frames, int start) {
    fs::create_directories(out.parent_path());
    const Run r = slface_test::run_program(
        "slface_to_ppm", "--clip " + q(slface_test::media(media)) + " " + q(out) + " " + std::to_string(frames) + " " + std::to_string(start),
        out.parent_path());
    REQUIRE(r.status == 0);
    return out;
}

// The six clips of the batch in `dir`: five real ones and a corrupt one (the head of an MP4).
std::vector<fs::path> make_clips(const fs::path& dir) {
    fs::create_directories(dir);
    std::vector<fs::path> clips = {
        make_clip(dir / "franck_a.mp4", "franck.mp4", 60, 0),    make_clip(dir / "franck_b.mp4", "franck.mp4", 50, 1500),
        make_clip(dir / "franck_c.mp4", "franck.mp4", 70, 3000), make_clip(dir / "cap13_a.mp4", "cap13_edit2.mp4", 60, 0),
        make_clip(dir / "cap13_b.mp4", "cap13_edit2.mp4", 50, 300)};
    const std::string head = slurp(clips[0]).substr(0, 6000);
    std::ofstream(dir / "broken.mp4", std::ios::binary) << head;
    clips.push_back(dir / "broken.mp4");
    return clips;
}

struct Row {
    std::string status, error;
    long frames = 0;
};
// The summary CSV by video file name (its fields have no commas in these tests but the error).
std::map<std::string, Row> read_summary(const fs::path& csv) {
    std::map<std::string, Row> rows;
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    REQUIRE(line == "video,output,status,frames,faces,seconds,error");
    while (std::getline(in, line)) {
        std::vector<std::string> f;
        std::size_t start = 0;
        for (int i = 0; i < 6; ++i) {
            const auto at = line.find(',', start);
            f.push_back(line.substr(start, at - start));
            start = at + 1;
        }
        rows[fs::path(f[0]).filename().string()] = Row{f[2], line.substr(start), std::stol(f[3])};
    }
    return rows;
}

std::size_t count_of(const std::map<std::string, Row>& rows, const std::string& status) {
    return std::size_t(std::count_if(rows.begin(), rows.end(), [&](const auto& r) { return r.second.status == status; }));
}

fs::file_time_type mtime(const fs::path& p) { return fs::last_write_time(p); }

// Every .eaf under `dir` (not the hidden temporaries).
std::set<std::string> eafs_in(const fs::path& dir) {
    std::set<std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.path().extension() == ".eaf" && e.path().filename().string()[0] != '.') out.insert(e.path().filename().string());
    return out;
}

}  // namespace

TEST_CASE("a manifest batch: five outputs, the linguist's file intact, one clear failure; a rerun skips", "[batch]") {
    const fs::path dir = slface_test::scratch_dir("batch_manifest");
    make_clips(dir / "clips");
    const fs::path linguist = dir / "linguist.eaf";
    fs::copy_file(slface_test::linguist_eaf(), linguist);
    const std::string linguist_before = slurp(linguist);
    {
        std::ofstream m(dir / "list.csv");
        m << "video,output,merge,options\n";
        m << "clips/franck_a.mp4,,,\n";
        m << "clips/franck_b.mp4,,linguist.eaf,\n";              // merged into a copy: out/franck_b.eaf
        m << "\"clips/franck_c.mp4\",,,\"--pose svr --min-hold 300\"\n";
        m << "clips/cap13_a.mp4,,,\nclips/cap13_b.mp4,,,\nclips/broken.mp4,,,\n";
    }
    const Run first = run_slface("batch --manifest " + q(dir / "list.csv") + " --out-dir " + q(dir / "out") + " --jobs 2 --csv", dir);
    INFO(first.out << first.err);
    CHECK(first.status == 3);  // some failed
    CHECK(first.err.find("broken.mp4: not a video") != std::string::npos);
    CHECK(eafs_in(dir / "out") == std::set<std::string>{"franck_a.eaf", "franck_b.eaf", "franck_c.eaf", "cap13_a.eaf", "cap13_b.eaf"});
    for (const auto& name : eafs_in(dir / "out")) {
        const Run check = run_slface("check-eaf " + q(dir / "out" / name), dir);
        CHECK(check.status == 0);
        CHECK(fs::exists(dir / "out" / (fs::path(name).stem().string() + ".csv")));
    }
    CHECK(slurp(linguist) == linguist_before);  // the merge wrote a copy
    const auto merged = slface::read_eaf((dir / "out" / "franck_b.eaf").string());
    const auto original = slface::read_eaf(linguist.string());
    std::set<std::string> merged_tiers;
    for (const auto& t : merged.tiers) merged_tiers.insert(t.id);
    for (const auto& t : original.tiers) CHECK(merged_tiers.count(t.id) == 1);
    CHECK(merged_tiers.count("HeadYaw") == 1);

    auto rows = read_summary(dir / "out" / ".slface-batch" / "summary.csv");
    CHECK(rows.size() == 6);
    CHECK(count_of(rows, "done") == 5);
    CHECK(rows["broken.mp4"].status == "failed");
    CHECK(rows["broken.mp4"].error.find("not a video") != std::string::npos);
    CHECK(rows["franck_c.mp4"].frames == 70);
    const std::string jsonl = slurp(dir / "out" / ".slface-batch" / "summary.jsonl");
    CHECK(std::count(jsonl.begin(), jsonl.end(), '\n') == 6);

    const auto before = mtime(dir / "out" / "franck_a.eaf");
    const Run again = run_slface("batch --manifest " + q(dir / "list.csv") + " --out-dir " + q(dir / "out") + " --jobs 2 --csv", dir);
    CHECK(again.status == 3);
    rows = read_summary(dir / "out" / ".slface-batch" / "summary.csv");
    CHECK(count_of(rows, "skipped") == 5);
    CHECK(mtime(dir / "out" / "franck_a.eaf") == before);

    // Changed options redo only the video they change; a linguist's edit of an output is refused.
    { std::ofstream(dir / "out" / "cap13_a.eaf", std::ios::app) << "<!-- edited in ELAN -->\n"; }
    const Run edited = run_slface("batch --manifest " + q(dir / "list.csv") + " --out-dir " + q(dir / "out") + " --csv", dir);
    CHECK(edited.err.find("cap13_a.eaf: file exists, and no earlier batch run left it as it is now") != std::string::npos);
    CHECK(slurp(dir / "out" / "cap13_a.eaf").find("edited in ELAN") != std::string::npos);
}

TEST_CASE("a batch killed with SIGKILL half-way finishes on the rerun without redoing what was done", "[batch]") {
    const fs::path dir = slface_test::scratch_dir("batch_kill");
    make_clips(dir / "clips");
    fs::remove(dir / "clips" / "broken.mp4");
    const std::vector<std::string> args = {"batch", (dir / "clips").string(), "--out-dir", (dir / "out").string(),
                                           "--jobs", "1", "--progress"};
    const pid_t pid = slface_test::spawn_program("slface", args, dir);
    auto done_events = [&] {
        const std::string err = slurp(dir / "spawn.err");
        std::size_t n = 0;
        for (std::size_t at = 0; (at = err.find("\"status\":\"done\"", at)) != std::string::npos; ++at) ++n;
        return n;
    };
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
    while (done_events() < 2 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    REQUIRE(done_events() >= 2);
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    REQUIRE(WIFSIGNALED(status));
    const std::size_t finished = done_events();
    INFO(slurp(dir / "spawn.err"));
    REQUIRE(finished < 5);  // killed half-way, not after the end

    // What is there is whole: every .eaf reads, and it has its time series beside it.
    std::map<std::string, fs::file_time_type> kept;
    for (const auto& name : eafs_in(dir / "out")) {
        CHECK_NOTHROW(slface::read_eaf((dir / "out" / name).string()));
        CHECK(fs::exists(dir / "out" / (fs::path(name).stem().string() + "_timeseries.csv")));
        kept[name] = mtime(dir / "out" / name);
    }
    CHECK(kept.size() >= finished);

    const Run rerun = run_slface("batch " + q(dir / "clips") + " --out-dir " + q(dir / "out") + " --jobs 2", dir);
    INFO(rerun.out << rerun.err);
    CHECK(rerun.status == 0);
    const auto rows = read_summary(dir / "out" / ".slface-batch" / "summary.csv");
    CHECK(rows.size() == 5);
    CHECK(count_of(rows, "skipped") >= finished);
    CHECK(count_of(rows, "skipped") + count_of(rows, "done") == 5);
    CHECK(eafs_in(dir / "out").size() == 5);
    for (const auto& [name, when] : kept)
        if (rows.at(fs::path(name).stem().string() + ".mp4").status == "skipped") CHECK(mtime(dir / "out" / name) == when);
}

TEST_CASE("shards partition the batch the same way whatever the listing order; --summary gathers them", "[batch]") {
    const fs::path dir = slface_test::scratch_dir("batch_shards");
    make_clips(dir / "clips");
    const std::vector<std::string> names = {"franck_a", "franck_b", "franck_c", "cap13_a", "cap13_b", "broken"};
    for (int order = 0; order < 2; ++order) {
        std::ofstream m(dir / ("list" + std::to_string(order) + ".csv"));
        m << "video\n";
        for (std::size_t i = 0; i < names.size(); ++i) m << "clips/" << names[order ? names.size() - 1 - i : i] << ".mp4\n";
    }
    std::map<std::string, int> shard_of;
    for (int k = 1; k <= 3; ++k) {
        std::set<std::string> listed[2];
        for (int order = 0; order < 2; ++order) {
            const Run r = run_slface("batch --dry-run --shard " + std::to_string(k) + "/3 --manifest " +
                                     q(dir / ("list" + std::to_string(order) + ".csv")) + " --out-dir " + q(dir / "out"),
                                 dir);
            REQUIRE(r.status == 0);
            std::istringstream lines(r.out);
            for (std::string line; std::getline(lines, line);) listed[order].insert(fs::path(line).stem().string());
        }
        CHECK(listed[0] == listed[1]);
        for (const auto& v : listed[0]) CHECK(shard_of.emplace(v, k).second);  // in one shard only
        CHECK(!listed[0].empty());  // six videos over three shards by size: none empty
    }
    CHECK(shard_of.size() == names.size());

    // Two shards run, gathered; a missing shard is reported.
    for (int k = 1; k <= 2; ++k)
        run_slface("batch --shard " + std::to_string(k) + "/2 --manifest " + q(dir / "list0.csv") + " --out-dir " + q(dir / "out"), dir);
    const Run gathered = run_slface("batch --summary " + q(dir / "out"), dir);
    INFO(gathered.out << gathered.err);
    CHECK(gathered.status == 3);  // broken.mp4 failed
    const auto rows = read_summary(dir / "out" / ".slface-batch" / "summary.csv");
    CHECK(rows.size() == 6);
    CHECK(count_of(rows, "done") == 5);
    fs::remove(dir / "out" / ".slface-batch" / "summary-shard-2-of-2.csv");
    const Run missing = run_slface("batch --summary " + q(dir / "out"), dir);
    CHECK(missing.status == 3);
    CHECK(missing.err.find("no summary from shard 2 of 2") != std::string::npos);
}

TEST_CASE("batch writes the tiers annotate writes, with two videos at a time on one analyzer", "[batch]") {
    const fs::path dir = slface_test::scratch_dir("batch_same");
    make_clip(dir / "clips" / "one.mp4", "franck.mp4", 80, 600);
    make_clip(dir / "clips" / "two.mp4", "cap13_edit2.mp4", 80, 120);
    const Run batch = run_slface("batch " + q(dir / "clips") + " --out-dir " + q(dir / "out") + " --jobs 2 --csv", dir);
    REQUIRE(batch.status == 0);
    for (const char* name : {"one", "two"}) {
        const fs::path ref = dir / (std::string(name) + "_ref.eaf");
        REQUIRE(run_slface("annotate " + q(dir / "clips" / (std::string(name) + ".mp4")) + " -o " + q(ref) + " --csv " +
                           q(dir / (std::string(name) + "_ref.csv")),
                       dir)
                    .status == 0);
        const Run cmp = slface_test::run_program("slface_eaf_compare", q(ref) + " " + q(dir / "out" / (std::string(name) + ".eaf")), dir);
        INFO(cmp.out << cmp.err);
        CHECK(cmp.status == 0);
        CHECK(slurp(dir / (std::string(name) + "_ref.csv")) == slurp(dir / "out" / (std::string(name) + ".csv")));
    }
}

TEST_CASE("batch refuses a bad command line with a usage error", "[batch]") {
    const fs::path dir = slface_test::scratch_dir("batch_usage");
    fs::create_directories(dir / "clips" / "sub");
    std::ofstream(dir / "clips" / "a.mp4") << "x";
    std::ofstream(dir / "clips" / "a.MOV") << "x";
    const Run same = run_slface("batch " + q(dir / "clips") + " --out-dir " + q(dir / "out"), dir);
    CHECK(same.status == 2);
    CHECK(same.err.find("written for both") != std::string::npos);
    CHECK(run_slface("batch " + q(dir / "clips"), dir).status == 2);  // no --out-dir
    CHECK(run_slface("batch " + q(dir / "clips") + " --out-dir x --shard 3/2", dir).status == 2);
    std::ofstream(dir / "bad.csv") << "movie,output\nx.mp4,y.eaf\n";
    const Run header = run_slface("batch --manifest " + q(dir / "bad.csv") + " --out-dir " + q(dir / "out"), dir);
    CHECK(header.status == 2);
    CHECK(header.err.find("unknown column 'movie'") != std::string::npos);
    CHECK(run_slface("batch --summary " + q(dir / "nowhere"), dir).status == 1);
}
