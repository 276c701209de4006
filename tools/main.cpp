// slface: the command line of libslface.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "args.hpp"
#include "slface/core/types.hpp"
#include "slface/core/version.hpp"

namespace slface::cli {
int cmd_eval_occlusion(const std::vector<std::string>& argv);  // cmd_occlusion.cpp
}

namespace {

// The general usage: also the source of the man page's command list and of the bash
// completion's commands (cmake/SlfaceDocs.cmake reads `slface help`), so every command
// listed here must answer `slface help CMD`.
const char* usage =
    "usage: slface <command> [options]\n"
    "\n"
    "Head pose and facial states of a signer in sign-language video, as ELAN tiers.\n"
    "\n"
    "commands:\n"
    "  annotate VIDEO -o OUT.eaf   analyse a video and write ELAN tiers (and a per-frame CSV)\n"
    "  recognize                   ELAN's Recognizer mode: parameters on stdin, tiers to ELAN's files\n"
    "  batch FOLDER --out-dir DIR  annotate many videos (a folder or a manifest), resumable, on\n"
    "                              several cores, in shards, or as a Slurm job array\n"
    "  pose IMAGE...               head pose of every face in still images\n"
    "  bench VIDEO                 speed of the tracker against detecting on every frame\n"
    "  check-eaf FILE.eaf...       check an .eaf file as ELAN reads it (errors, warnings)\n"
    "  train-pose ... -o MODEL     train the SVR head pose on ground truth\n"
    "  train-profile-yaw ... -o M  train the approximate yaw of far turns (profile boxes)\n"
    "  eval-pose ...               the paper's Tables 1 and 2 on ground truth\n"
    "  eval-track VIDEO --truth T  the paper's Table 3 against a per-frame ground truth\n"
    "  landmarks IMAGE...          the 22 extended landmarks (LEM, dlib or the ensemble)\n"
    "  eval-landmarks              landmark errors against hand-placed points\n"
    "  train-states ... -o DIR     train the facial-state classifiers from ELAN tiers\n"
    "  eval-states ...             leave-one-video-out MCC of the facial-state classifiers\n"
    "  eval-occlusion ...          hands over the face and far turns against their truth\n"
    "  help [COMMAND]              this text, or a command's options (as slface COMMAND --help)\n"
    "  version                     print the version\n"
    "\n"
    "Run 'slface <command> --help' for a command's options.\n";

int cmd_version(const std::vector<std::string>& argv) {
    const slface::cli::Args args(argv, {}, {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface version\n\nPrints the version of slface and libslface.\n";
        return 0;
    }
    if (!args.positionals().empty())
        throw slface::cli::UsageError("unexpected argument '" + args.positionals().front() + "'");
    std::cout << "slface " << slface::version() << "\n";
    return 0;
}

using Command = int (*)(const std::vector<std::string>&);
struct Entry {
    const char* name;
    Command run;
};

// Every command of the usage above but help.
const Entry commands[] = {
    {"pose", slface::cli::cmd_pose},
    {"annotate", slface::cli::cmd_annotate},
    {"recognize", slface::cli::cmd_recognize},
    {"batch", slface::cli::cmd_batch},
    {"bench", slface::cli::cmd_bench},
    {"check-eaf", slface::cli::cmd_check_eaf},
    {"train-pose", slface::cli::cmd_train_pose},
    {"train-profile-yaw", slface::cli::cmd_train_profile_yaw},
    {"eval-pose", slface::cli::cmd_eval_pose},
    {"eval-track", slface::cli::cmd_eval_track},
    {"landmarks", slface::cli::cmd_landmarks},
    {"eval-landmarks", slface::cli::cmd_eval_landmarks},
    {"train-states", slface::cli::cmd_train_states},
    {"eval-states", slface::cli::cmd_eval_states},
    {"eval-occlusion", slface::cli::cmd_eval_occlusion},
    {"version", cmd_version},
};

Command find_command(const std::string& name) {
    for (const Entry& e : commands)
        if (name == e.name) return e.run;
    return nullptr;
}

const char* help_help =
    "usage: slface help [COMMAND]\n"
    "\n"
    "Prints the general usage, or with COMMAND the same text as 'slface COMMAND --help'.\n";

// `slface help [COMMAND]`: a command's own --help, so that the two never differ.
int cmd_help(const std::vector<std::string>& argv) {
    if (argv.empty()) {
        std::cout << usage;
        return 0;
    }
    if (argv.size() > 1) throw slface::cli::UsageError("expected at most one COMMAND (see slface help help)");
    const std::string& name = argv.front();
    if (name == "help" || name == "--help" || name == "-h") {
        std::cout << help_help;
        return 0;
    }
    const Command run = find_command(name);
    if (!run) throw slface::cli::UsageError("unknown command '" + name + "' (see slface help)");
    return run({"--help"});
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) {
        std::cerr << usage;
        return 2;
    }
    const std::string command = args.front();
    args.erase(args.begin());
    try {
        if (command == "--help" || command == "-h") return cmd_help({});
        if (command == "help") return cmd_help(args);
        if (command == "--version") return cmd_version({});
        if (const Command run = find_command(command)) return run(args);
        std::cerr << "slface: unknown command '" << command << "' (see slface --help)\n";
        return 2;
    } catch (const slface::cli::UsageError& e) {
        std::cerr << "slface " << command << ": " << e.what() << "\n";
        return 2;
    } catch (const slface::Error& e) {
        std::cerr << "slface " << command << ": " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "slface " << command << ": internal error: " << e.what() << "\n";
        return 1;
    }
}
