// The fuzzers' inputs in the normal build: every file of fuzz/regressions/<target>/ (inputs that
// made a fuzz target crash, hang or break an oracle) and of the seed corpus fuzz/corpus/ goes
// through the same function the fuzz target runs (fuzz/fuzz_*.cpp, fuzz_capi_image.c, compiled
// here with SLFACE_FUZZ_NO_MAIN), with the same oracles: refusing an input with an slface::Error
// (the C ABI: a status code) is fine; a crash, an abort, another exception, a broken oracle or a
// run past a generous bound (120 s per input) fails the test, naming the input.
//
// Each input runs in a child process (fork), so that a crash is reported as such and the other
// inputs still run.
//
// Findings not fixed on this branch (saved findings, or seeds that show one) are listed in
// not_fixed_here with who fixes them; they are skipped (with a warning) unless SLFACE_FUZZ_ALL=1.
// Remove an entry once its fix is merged.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "../fuzz/fuzz_support.hpp"
#include "test_support.hpp"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv);  // fuzz/fuzz_capi_image.c
extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size);

namespace fs = std::filesystem;

namespace {

const fs::path fuzz_dir = fs::path(SLFACE_TEST_SOURCE_DIR) / ".." / "fuzz";

void capi_image_one(const unsigned char* data, std::size_t size) {
    LLVMFuzzerInitialize(nullptr, nullptr);
    LLVMFuzzerTestOneInput(data, size);
}

const std::map<std::string, std::function<void(const unsigned char*, std::size_t)>> targets = {
    {"fuzz_eaf_read", slface_fuzz::fuzz_eaf_read_one},   {"fuzz_eaf_merge", slface_fuzz::fuzz_eaf_merge_one},
    {"fuzz_eaf_check", slface_fuzz::fuzz_eaf_check_one}, {"fuzz_video_read", slface_fuzz::fuzz_video_read_one},
    {"fuzz_capi_image", capi_image_one},
};

// "<target>/<file>" -> why it is skipped here: findings whose fix is on another branch.
const std::map<std::string, std::string> not_fixed_here = {
    // Empty: the three merge_eaf findings (tier-without-id-or-type, dangling-time-slot-ref,
    // eng-id-taken-minimised / tier-named-eng, last-used-id-int64-max) are fixed in
    // exporters/elan/eaf_merge.cpp and run like every other regression.
};

std::vector<unsigned char> bytes_of(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs target(file) in a child; "" when it passed, else what went wrong.
std::string run_in_child(const std::function<void(const unsigned char*, std::size_t)>& target, const fs::path& file) {
    const std::vector<unsigned char> data = bytes_of(file);
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid < 0) return std::string("fork failed: ") + std::strerror(errno);
    if (pid == 0) {
        // Catch2's handlers would report a crash in the child as the parent's; let it end the child.
        for (const int sig : {SIGABRT, SIGSEGV, SIGILL, SIGFPE, SIGBUS, SIGTERM, SIGINT}) std::signal(sig, SIG_DFL);
        alarm(120);  // a generous bound: the fuzzers' timeouts are 10-20 s (scripts/fuzz.sh)
        int code = 0;
        try {
            target(data.data(), data.size());
        } catch (const slface_fuzz::Finding& f) {
            std::fprintf(stderr, "%s: %s\n", file.c_str(), f.what.c_str());
            code = 3;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "%s: escaped the harness: %s\n", file.c_str(), e.what());
            code = 4;
        }
        std::fflush(nullptr);
        _exit(code);
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFEXITED(status)) {
        switch (WEXITSTATUS(status)) {
        case 0: return {};
        case 3: return "broke an oracle (the message is above)";
        default: return "exited with " + std::to_string(WEXITSTATUS(status)) + " (see above)";
        }
    }
    if (WIFSIGNALED(status)) {
        const int sig = WTERMSIG(status);
        return sig == SIGALRM ? std::string("ran past 120 s") : "crashed: signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
    }
    return "ended oddly";
}

std::vector<fs::path> files_in(const fs::path& dir) {
    std::vector<fs::path> out;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
}

void run_all(const std::string& target, const std::vector<fs::path>& files, bool skip_unfixed) {
    // The analyzer of fuzz_capi_image is made once, here (children inherit it), as libFuzzer does.
    if (target == "fuzz_capi_image" && !files.empty()) LLVMFuzzerInitialize(nullptr, nullptr);
    const bool all = std::getenv("SLFACE_FUZZ_ALL") && std::string(std::getenv("SLFACE_FUZZ_ALL")) == "1";
    for (const auto& f : files) {
        const std::string key = target + "/" + f.filename().string();
        const auto unfixed = not_fixed_here.find(key);
        if (skip_unfixed && unfixed != not_fixed_here.end() && !all) {
            WARN("skipped (not fixed on this branch): " << key << ": " << unfixed->second);
            continue;
        }
        INFO(key);
        CHECK(run_in_child(targets.at(target), f) == "");
    }
}

}  // namespace

TEST_CASE("every saved fuzz finding runs cleanly through its fuzz target's entry point", "[fuzz]") {
    const fs::path regressions = fuzz_dir / "regressions";
    REQUIRE(fs::is_directory(regressions));
    std::size_t count = 0;
    for (const auto& dir : fs::directory_iterator(regressions)) {
        if (!dir.is_directory()) continue;
        const std::string target = dir.path().filename().string();
        {
            INFO("fuzz/regressions/" << target << " names no fuzz target");
            REQUIRE(targets.count(target) == 1);
        }
        const auto files = files_in(dir.path());
        count += files.size();
        run_all(target, files, true);
    }
    // Every entry of not_fixed_here names a file that exists (no stale marks).
    for (const auto& [key, why] : not_fixed_here) {
        INFO(key << " is listed as not fixed but is neither in fuzz/regressions nor a seed");
        const std::string file = fs::path(key).filename().string();
        CHECK((fs::is_regular_file(regressions / key) || fs::is_regular_file(fuzz_dir / "corpus" / "eaf" / file)));
    }
    SUCCEED(count << " saved findings");
}

TEST_CASE("the seed corpus runs cleanly through every fuzz target", "[fuzz]") {
    const fs::path corpus = fuzz_dir / "corpus";
    const auto eaf = files_in(corpus / "eaf");
    REQUIRE(eaf.size() >= 5);
    for (const char* t : {"fuzz_eaf_read", "fuzz_eaf_merge", "fuzz_eaf_check"}) {
        SECTION(t) { run_all(t, eaf, true); }
    }
    SECTION("fuzz_video_read") {
        const auto files = files_in(corpus / "fuzz_video_read");
        REQUIRE(files.size() >= 2);
        run_all("fuzz_video_read", files, true);
    }
    SECTION("fuzz_capi_image") {
        const auto files = files_in(corpus / "fuzz_capi_image");
        REQUIRE(files.size() >= 2);
        run_all("fuzz_capi_image", files, true);
    }
}

TEST_CASE("the harness itself reports what it must", "[fuzz]") {
    // A file that is not XML is refused with an slface::Error: not a finding.
    const std::string junk = "<ANNOTATION_DOCUMENT><TIER";
    CHECK_NOTHROW(slface_fuzz::fuzz_eaf_read_one(reinterpret_cast<const unsigned char*>(junk.data()), junk.size()));
    // Any other exception from the code under test is a finding.
    CHECK_THROWS_AS(slface_fuzz::expect_only_slface_errors("t", [] { throw std::out_of_range("x"); }), slface_fuzz::Finding);
    CHECK_NOTHROW(slface_fuzz::expect_only_slface_errors("t", [] { throw slface::Error(slface::ErrorCode::decode, "x"); }));
    // A crash in a child is reported as one.
    const fs::path any = fuzz_dir / "corpus" / "eaf" / "pympi_style.eaf";
    CHECK_THAT(run_in_child([](const unsigned char*, std::size_t) { std::abort(); }, any), Catch::Contains("crashed: signal 6"));
}

TEST_CASE("scripts/fuzz.sh explains itself and refuses bad arguments before building anything", "[fuzz]") {
    const fs::path script = fs::path(SLFACE_TEST_SOURCE_DIR) / ".." / "scripts" / "fuzz.sh";
    const fs::path dir = slface_test::scratch_dir("fuzz_script");
    auto run = [&](const std::string& args) {
        const std::string cmd = "bash '" + script.string() + "' " + args + " >'" + (dir / "out.txt").string() + "' 2>'" +
                                (dir / "err.txt").string() + "' </dev/null";
        const int raw = std::system(cmd.c_str());
        return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    };
    CHECK(run("--help") == 0);
    const std::string help = slface_test::slurp(dir / "out.txt");
    for (const char* word : {"--time", "--parallel", "--keep-going", "fuzz_eaf_read", "fuzz_eaf_merge", "fuzz_eaf_check",
                             "fuzz_capi_image", "fuzz_video_read", ".cache/fuzz/artifacts"})
        CHECK_THAT(help, Catch::Contains(word));
    CHECK(run("--time 0") == 2);
    CHECK_THAT(slface_test::slurp(dir / "err.txt"), Catch::Contains("--time must be a positive number"));
    CHECK(run("--parallel x") == 2);
    CHECK(run("fuzz_nothing") == 2);
    CHECK_THAT(slface_test::slurp(dir / "err.txt"), Catch::Contains("unknown target 'fuzz_nothing'"));
    CHECK(run("--frobnicate") == 2);
}
