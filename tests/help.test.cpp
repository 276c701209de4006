// `slface help`, `slface help CMD` and `slface CMD --help`: one text each, whichever way asked.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
using slface_test::Run;
using slface_test::run_slface;

using slface_test::count_lines;

// The commands the general usage lists: the first word of each line "  NAME ..." under "commands:".
std::vector<std::string> listed_commands(const std::string& usage) {
    std::vector<std::string> names;
    std::istringstream lines(usage);
    bool in_list = false;
    const std::regex item("^  ([a-z][a-z-]*)( .*)?$");
    for (std::string line; std::getline(lines, line);) {
        if (line == "commands:") {
            in_list = true;
            continue;
        }
        if (!in_list) continue;
        if (line.empty()) break;
        std::smatch m;
        if (std::regex_match(line, m, item)) names.push_back(m[1]);
    }
    return names;
}
}  // namespace

TEST_CASE("slface help is the general usage, the same as slface --help") {
    const auto dir = slface_test::scratch_dir("help_general");
    const Run help = run_slface("help", dir);
    const Run dashes = run_slface("--help", dir);
    CHECK(help.status == 0);
    CHECK(dashes.status == 0);
    CHECK(help.out == dashes.out);
    CHECK(help.err.empty());
    CHECK(help.out.rfind("usage: slface <command>", 0) == 0);
}

TEST_CASE("slface help CMD prints what slface CMD --help prints, for every listed command") {
    const auto dir = slface_test::scratch_dir("help_commands");
    const std::vector<std::string> names = listed_commands(run_slface("help", dir).out);
    REQUIRE(names.size() >= 14);
    CHECK(std::find(names.begin(), names.end(), "annotate") != names.end());
    CHECK(std::find(names.begin(), names.end(), "help") != names.end());
    for (const std::string& name : names) {
        INFO(name);
        const Run via_help = run_slface("help " + name, dir);
        const Run via_flag = run_slface(name + " --help", dir);
        CHECK(via_help.status == 0);
        CHECK(via_flag.status == 0);
        CHECK(via_help.err.empty());
        CHECK(via_help.out == via_flag.out);
        CHECK(via_help.out.rfind("usage: slface " + name, 0) == 0);
    }
}

TEST_CASE("slface help with an unknown command or two commands: one line, exit 2") {
    const auto dir = slface_test::scratch_dir("help_errors");
    for (const std::string args : {"help nosuch", "help pose annotate", "help --bogus"}) {
        INFO(args);
        const Run r = run_slface(args, dir);
        CHECK(r.status == 2);
        CHECK(r.out.empty());
        CHECK(count_lines(r.err) == 1);
    }
    const Run r = run_slface("help nosuch", dir);
    CHECK(r.err == "slface help: unknown command 'nosuch' (see slface help)\n");
}
