// What `slface annotate` may write, run as a user runs it: an output is never an input or another
// output, whatever the flags; --force replaces only earlier outputs; refusals come before the
// analysis; the outputs of a run appear together or not at all, also when it is killed.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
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

using slface_test::count_lines;

// Every name in `dir` (hidden ones too: the temporaries start with a dot), but the files the
// runs' own output goes to.
std::set<std::string> names_in(const fs::path& dir) {
    std::set<std::string> out;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string n = e.path().filename().string();
        if (n != "stdout.txt" && n != "stderr.txt" && n != "spawn.out" && n != "spawn.err") out.insert(n);
    }
    return out;
}

// A copy of the sample video in `dir`: a run that wrongly replaced it must not touch the shared media.
fs::path copy_video(const fs::path& dir, const std::string& name = "franck.mp4") {
    const fs::path v = dir / name;
    fs::copy_file(slface_test::media("franck.mp4"), v);
    return v;
}

// A linguist's file of our own making: one hand-made tier, as ELAN would hold it.
void write_linguist_eaf(const fs::path& path, const fs::path& video) {
    slface::EafDocument doc;
    doc.media_path = video.string();
    doc.author = "a linguist";
    slface::EafTier gloss;
    gloss.id = "Gloss";
    gloss.annotator = "a linguist";
    gloss.segments = {slface::Segment{0.0, 400.0, "INDEX"}, slface::Segment{400.0, 1200.0, "HOUSE"}};
    doc.tiers.push_back(gloss);
    slface::write_eaf(doc, path.string());
}

// The refusal came before the analysis: with --progress a run that reached the analysis prints
// "frame 10/60" on standard error before any output is written (the successful run below checks
// that it does); a refusal prints its one line and nothing else.
void check_refused_before_analysis(const Run& r) {
    INFO(r.err);
    CHECK(r.status != 0);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("frame ") == std::string::npos);
    CHECK(r.out.empty());
}

const std::string short_run = " --max-frames 60 --progress";

pid_t spawn_slface(const std::vector<std::string>& args, const fs::path& dir) {
    return slface_test::spawn_program("slface", args, dir);
}

// Waits (up to a minute) until `ready()`; false when the process ended first or the minute passed.
bool wait_until(const std::function<bool()>& ready, pid_t pid) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < until) {
        if (ready()) return true;
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
}

}  // namespace

TEST_CASE("an output is never an input, not even with --force, and a refusal changes nothing") {
    const auto dir = slface_test::scratch_dir("cli_outputs_inputs");
    const fs::path video = copy_video(dir);
    const std::string video_bytes = slurp(video);
    fs::create_symlink(video.filename(), dir / "link.mp4");
    fs::create_hard_link(video, dir / "hard.mp4");
    // The models and the state models are inputs too (a copy, so that nothing real is at risk).
    const fs::path models = dir / "m";
    fs::create_directory(models);
    const fs::path shipped = fs::path(SLFACE_TEST_SOURCE_DIR).parent_path() / "models";
    for (const char* m : {"mean_face_68.txt", "svr_pose.txt", "states.txt"}) fs::copy_file(shipped / m, models / m);
    const std::string states_bytes = slurp(models / "states.txt"), svr_bytes = slurp(models / "svr_pose.txt");
    const fs::path truth = dir / "truth.eaf";
    write_linguist_eaf(truth, video);
    const std::string truth_bytes = slurp(truth);
    const auto before = names_in(dir);

    const std::string v = q(video), eaf = q(dir / "out.eaf");
    struct Case {
        std::string args, output, input;
    };
    const std::vector<Case> cases = {
        {"-o " + v, video.string(), video.string()},
        {"-o " + eaf + " --csv " + v, video.string(), video.string()},
        {"-o " + eaf + " --overlay " + v, video.string(), video.string()},
        {"-o " + eaf + " --timeline " + v, video.string(), video.string()},
        // The same file under another spelling, through a symbolic link, through a hard link.
        {"-o " + q(dir / "." / "m" / ".." / "franck.mp4"), (dir / "." / "m" / ".." / "franck.mp4").string(), video.string()},
        {"-o " + q(dir / "link.mp4"), (dir / "link.mp4").string(), video.string()},
        {"-o " + eaf + " --csv " + q(dir / "hard.mp4"), (dir / "hard.mp4").string(), video.string()},
        // Other inputs: --truth, --states, a model of --models.
        {"-o " + q(truth) + " --timeline " + q(dir / "t.png") + " --truth " + q(truth), truth.string(), truth.string()},
        {"-o " + eaf + " --states " + q(models / "states.txt") + " --csv " + q(models / "states.txt"),
         (models / "states.txt").string(), (models / "states.txt").string()},
        {"-o " + eaf + " --models " + q(models) + " --overlay " + q(models / "svr_pose.txt"),
         (models / "svr_pose.txt").string(), (models / "svr_pose.txt").string()},
    };
    for (const auto& c : cases)
        for (const std::string force : {"", " --force"}) {
            const std::string args = "annotate " + v + " " + c.args + force + short_run;
            INFO(args);
            const Run r = run_slface(args, dir);
            check_refused_before_analysis(r);
            // One line naming both files.
            CHECK(r.err.find(c.output + " (") != std::string::npos);
            CHECK(r.err.find("is the same file as " + c.input + " (") != std::string::npos);
            CHECK(slurp(video) == video_bytes);
            CHECK(slurp(truth) == truth_bytes);
            CHECK(slurp(models / "states.txt") == states_bytes);
            CHECK(slurp(models / "svr_pose.txt") == svr_bytes);
            CHECK(names_in(dir) == before);
        }
    CHECK(fs::is_symlink(dir / "link.mp4"));
    CHECK(fs::hard_link_count(video) == 2);
}

TEST_CASE("two outputs of one run are never the same file") {
    const auto dir = slface_test::scratch_dir("cli_outputs_twice");
    const fs::path video = copy_video(dir);
    std::ofstream(dir / "earlier.csv") << "an earlier output\n";
    fs::create_symlink("earlier.csv", dir / "also.csv");
    const auto before = names_in(dir);
    const std::string v = q(video);
    const std::vector<std::string> cases = {
        "-o " + q(dir / "a.eaf") + " --csv " + q(dir / "a.eaf"),
        "-o " + q(dir / "a.eaf") + " --csv " + q(dir / "x.csv") + " --timeline " + q(dir / "." / "x.csv"),
        // --csv on the time-series CSV the .eaf links to.
        "-o " + q(dir / "a.eaf") + " --csv " + q(dir / "a_timeseries.csv"),
        // Two names of one existing file (a symbolic link), with --force.
        "-o " + q(dir / "a.eaf") + " --csv " + q(dir / "earlier.csv") + " --timeline " + q(dir / "also.csv") + " --force",
    };
    for (const auto& c : cases) {
        INFO(c);
        const Run r = run_slface("annotate " + v + " " + c + short_run, dir);
        check_refused_before_analysis(r);
        CHECK(r.err.find("each output needs a file of its own") != std::string::npos);
        CHECK(names_in(dir) == before);
        CHECK(slurp(dir / "earlier.csv") == "an earlier output\n");
    }
}

TEST_CASE("a successful run writes every output at once; an existing one is refused, and --force replaces it") {
    const auto dir = slface_test::scratch_dir("cli_outputs_all");
    const fs::path video = copy_video(dir);
    const std::string args = "annotate " + q(video) + " -o " + q(dir / "a.eaf") + " --csv " + q(dir / "a.csv") +
                             " --timeline " + q(dir / "a.png") + " --overlay " + q(dir / "a.mp4") + short_run;
    Run r = run_slface(args, dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.err.find("frame 10/60") != std::string::npos);  // what check_refused_before_analysis relies on
    const std::set<std::string> all = {"franck.mp4", "a.eaf", "a_timeseries.csv", "a_tsconf.xml", "a.csv", "a.png", "a.mp4"};
    CHECK(names_in(dir) == all);
    CHECK(slface::check_eaf((dir / "a.eaf").string()).empty());
    // The links name the files where they are, not the temporary files they were written as.
    const auto eaf = slface::read_eaf((dir / "a.eaf").string());
    REQUIRE(eaf.linked_files.size() == 2);
    CHECK(fs::equivalent(eaf.linked_files[0].path, dir / "a_timeseries.csv"));
    CHECK(fs::equivalent(eaf.linked_files[1].path, dir / "a_tsconf.xml"));
    CHECK(slurp(dir / "a_tsconf.xml").find("source-url=\"file://" + fs::canonical(dir / "a_timeseries.csv").generic_string() +
                                           "\"") != std::string::npos);
    CHECK(slurp(dir / "a.eaf").find(".slface-tmp") == std::string::npos);
    CHECK(slurp(dir / "a.eaf").find("RELATIVE_MEDIA_URL=\"./franck.mp4\"") != std::string::npos);

    // Each existing output alone is refused without --force, before the analysis, and nothing changes.
    std::ofstream(dir / "a.csv") << "an earlier output\n";
    ::chmod((dir / "a.csv").c_str(), 0640);
    const std::string eaf_text = slurp(dir / "a.eaf");
    for (const char* existing : {"a.eaf", "a_timeseries.csv", "a_tsconf.xml", "a.csv", "a.png", "a.mp4"}) {
        INFO(existing);
        // Only `existing` is there: the others are moved away for the run and back after it.
        for (const auto& n : all)
            if (n != existing && n != "franck.mp4") fs::rename(dir / n, dir / (n + ".aside"));
        r = run_slface(args, dir);
        for (const auto& n : all)
            if (n != existing && n != "franck.mp4") fs::rename(dir / (n + ".aside"), dir / n);
        check_refused_before_analysis(r);
        CHECK(r.err.find(std::string(existing) + ": file exists") != std::string::npos);
        CHECK(names_in(dir) == all);
    }
    CHECK(slurp(dir / "a.eaf") == eaf_text);
    CHECK(slurp(dir / "a.csv") == "an earlier output\n");

    // --force replaces the earlier outputs, keeping their permissions.
    r = run_slface(args + " --force", dir);
    REQUIRE(r.status == 0);
    CHECK(names_in(dir) == all);
    CHECK(slurp(dir / "a.csv").rfind("frame,time_ms,face,", 0) == 0);
    struct stat st {};
    REQUIRE(::stat((dir / "a.csv").c_str(), &st) == 0);
    CHECK((st.st_mode & 0777) == 0640);
}

TEST_CASE("an in-place merge keeps a backup, refuses its earlier linked files without --force, before the analysis") {
    const auto dir = slface_test::scratch_dir("cli_outputs_in_place");
    const fs::path video = copy_video(dir);
    const fs::path L = dir / "L.eaf";
    write_linguist_eaf(L, video);
    const std::string original = slurp(L);
    // Files of an earlier run beside it.
    std::ofstream(dir / "L_timeseries.csv") << "an earlier time series\n";
    std::ofstream(dir / "L_tsconf.xml") << "<timeseries/>\n";
    const std::string in_place = "annotate " + q(video) + " -o " + q(L) + " --merge " + q(L) + short_run;
    auto before = names_in(dir);

    Run r = run_slface(in_place, dir);
    check_refused_before_analysis(r);
    CHECK(r.err.find("L_timeseries.csv: file exists") != std::string::npos);
    CHECK(slurp(L) == original);
    CHECK(slurp(dir / "L_timeseries.csv") == "an earlier time series\n");
    CHECK(slurp(dir / "L_tsconf.xml") == "<timeseries/>\n");
    CHECK(names_in(dir) == before);

    // With --force the earlier time series is replaced; the original .eaf is kept as L.eaf.bak.
    r = run_slface(in_place + " --force", dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("original kept as " + L.string() + ".bak\n") != std::string::npos);
    CHECK(slurp(dir / "L.eaf.bak") == original);
    CHECK(slurp(dir / "L_timeseries.csv").rfind("# time_s,", 0) == 0);
    CHECK(slface::check_eaf(L.string()).empty());
    const auto merged = slface::read_eaf(L.string());
    CHECK(merged.tier("Gloss") != nullptr);
    CHECK(merged.tier("HeadYaw") != nullptr);
    CHECK(merged.linked_files.size() == 2);
    const std::string merged_text = slurp(L);

    // Our tiers are there now: merging again is refused before the analysis, even with --force.
    before = names_in(dir);
    const std::string series = slurp(dir / "L_timeseries.csv");
    r = run_slface(in_place + " --force", dir);
    check_refused_before_analysis(r);
    CHECK(r.err.find("tier \"HeadYaw\" already exists") != std::string::npos);
    CHECK(slurp(L) == merged_text);
    CHECK(slurp(dir / "L_timeseries.csv") == series);
    CHECK(names_in(dir) == before);

    // With --replace-ours: a second backup beside the first, which is never replaced.
    r = run_slface(in_place + " --force --replace-ours", dir);
    REQUIRE(r.status == 0);
    CHECK(slurp(dir / "L.eaf.bak") == original);
    CHECK(slurp(dir / "L.eaf.bak.1") == merged_text);
    CHECK(slface::read_eaf(L.string()).tier("Gloss") != nullptr);
    CHECK(slface::check_eaf(L.string()).empty());
}

TEST_CASE("a --merge file the merge would refuse (clash, not EAF, not UTF-8, no HEADER), and a folder that cannot take the outputs, are refused before the analysis") {
    const auto dir = slface_test::scratch_dir("cli_outputs_early");
    const fs::path video = copy_video(dir);
    const std::string v = q(video);
    // A file that already has one of our tier names (a linguist's own HeadYaw tier).
    slface::EafDocument clash;
    clash.media_path = video.string();
    slface::EafTier own;
    own.id = "HeadYaw";
    own.annotator = "a linguist";
    own.segments = {slface::Segment{0.0, 500.0, "left"}};
    clash.tiers.push_back(own);
    slface::write_eaf(clash, (dir / "clash.eaf").string());
    std::ofstream(dir / "notes.eaf") << "some notes, not EAF\n";
    // EAF in Latin-1 (merge takes UTF-8 only), and one without HEADER and TIME_ORDER.
    std::ofstream(dir / "latin1.eaf", std::ios::binary)
        << "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n<ANNOTATION_DOCUMENT AUTHOR=\"Jos\xe9\" "
           "DATE=\"2020-01-01T00:00:00+00:00\" FORMAT=\"3.0\" VERSION=\"3.0\"><HEADER MEDIA_FILE=\"\" "
           "TIME_UNITS=\"milliseconds\"/><TIME_ORDER/><LINGUISTIC_TYPE GRAPHIC_REFERENCES=\"false\" "
           "LINGUISTIC_TYPE_ID=\"default-lt\" TIME_ALIGNABLE=\"true\"/></ANNOTATION_DOCUMENT>\n";
    std::ofstream(dir / "noheader.eaf")
        << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ANNOTATION_DOCUMENT AUTHOR=\"\" "
           "DATE=\"2020-01-01T00:00:00+00:00\" FORMAT=\"3.0\" VERSION=\"3.0\"><LINGUISTIC_TYPE "
           "GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"default-lt\" TIME_ALIGNABLE=\"true\"/></ANNOTATION_DOCUMENT>\n";
    std::ofstream(dir / "afile") << "a file, not a folder\n";
    const auto before = names_in(dir);

    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "clash.eaf"), "clash.eaf: tier \"HeadYaw\" already exists"},
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "clash.eaf") + " --replace-ours",
         "clash.eaf: tier \"HeadYaw\" already exists"},
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "notes.eaf"), "notes.eaf"},
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "missing.eaf"), "missing.eaf"},
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "latin1.eaf"), "latin1.eaf"},
        {"-o " + q(dir / "out.eaf") + " --merge " + q(dir / "noheader.eaf"), "noheader.eaf"},
        {"-o " + q(dir / "no" / "such" / "out.eaf"), "folder " + (dir / "no" / "such").string() + " does not exist"},
        {"-o " + q(dir / "out.eaf") + " --csv " + q(dir / "no" / "f.csv"), "does not exist"},
        {"-o " + q(dir / "afile" / "out.eaf"), "afile is not a folder"},
        {"-o " + q(dir), "a folder is there"},
    };
    for (const auto& c : cases) {
        INFO(c.args);
        const Run r = run_slface("annotate " + v + " " + c.args + short_run, dir);
        check_refused_before_analysis(r);
        CHECK(r.err.find(c.message) != std::string::npos);
        CHECK(names_in(dir) == before);
    }

    // A folder that takes no new files: read-only for a normal user; for root (whom permissions
    // do not stop) a read-only file system, when there is one.
    fs::path locked = dir / "locked";
    fs::create_directory(locked);
    ::chmod(locked.c_str(), 0555);
    const std::string probe = (locked / "probe").string();
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd >= 0) {
        ::close(fd);
        ::unlink(probe.c_str());
        locked = "/sys";
    }
    const int fd2 = ::open((locked / "slface-probe").c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd2 >= 0) {
        ::close(fd2);
        ::unlink((locked / "slface-probe").c_str());
        WARN("no unwritable folder to test with (root without a read-only /sys)");
    } else {
        const Run r = run_slface("annotate " + v + " -o " + q(locked / "out.eaf") + short_run, dir);
        INFO(r.err);
        check_refused_before_analysis(r);
        CHECK(r.err.find("cannot write into folder " + locked.string()) != std::string::npos);
        CHECK_FALSE(fs::exists(locked / "out.eaf"));
    }
    ::chmod((dir / "locked").c_str(), 0755);
}

TEST_CASE("a run killed during the analysis or while writing leaves no output and no temporary file") {
    const auto dir = slface_test::scratch_dir("cli_outputs_killed");
    const fs::path video = copy_video(dir);
    const fs::path out = dir / "out";
    fs::create_directory(out);
    const std::vector<std::string> outputs = {"-o",         (out / "a.eaf").string(), "--csv",     (out / "a.csv").string(),
                                              "--timeline", (out / "a.png").string(), "--overlay", (out / "a.mp4").string()};
    // The first progress line: in the middle of the analysis.
    const auto analysing = [&] { return slurp(dir / "spawn.err").find("frame 10/2000") != std::string::npos; };
    // A video file with something in it: the overlay (the whole video again) is being written,
    // after every other output.
    const auto writing = [&] {
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(out, ec))
            if (e.path().extension() == ".mp4" && e.file_size(ec) > 0) return true;
        return false;
    };
    struct Case {
        std::function<bool()> ready;
        int sig;
        std::string frames;
    };
    for (const Case& c : {Case{analysing, SIGTERM, "2000"}, Case{writing, SIGINT, "30"}, Case{analysing, SIGHUP, "2000"}}) {
        INFO("max frames " << c.frames << ", signal " << c.sig);
        std::vector<std::string> args = {"annotate", video.string(), "--progress", "--max-frames", c.frames};
        args.insert(args.end(), outputs.begin(), outputs.end());
        const pid_t pid = spawn_slface(args, dir);
        REQUIRE(pid > 0);
        CHECK(wait_until(c.ready, pid));
        ::kill(pid, c.sig);
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        INFO(slurp(dir / "spawn.err"));
        CHECK(WIFSIGNALED(status));
        if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == c.sig);
        CHECK(names_in(out).empty());
        CHECK(names_in(dir) == std::set<std::string>{"franck.mp4", "out"});
    }
}
