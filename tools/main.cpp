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
    "  eval-pose ...               the paper's Tables 1 and 2 on ground truth\n"
    "  eval-track VIDEO --truth T  the paper's Table 3 against a per-frame ground truth\n"
  "  landmarks IMAGE...          the 22 extended landmarks (LEM, dlib or the ensemble)\n"
  "  eval-landmarks              landmark errors against hand-placed points\n"
  "  train-states ... -o DIR     train the facial-state classifiers from ELAN tiers\n"
  "  eval-states ...             leave-one-video-out MCC of the facial-state classifiers\n"
  "  eval-occlusion ...          hands over the face and far turns against their truth\n"
    "  version                     print the version\n"
    "\n"
    "Run 'slface <command> --help' for a command's options.\n";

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
        if (command == "--help" || command == "-h" || command == "help") {
            std::cout << usage;
            return 0;
        }
        if (command == "--version" || command == "version") {
            std::cout << "slface " << slface::version() << "\n";
            return 0;
        }
        if (command == "pose") return slface::cli::cmd_pose(args);
        if (command == "annotate") return slface::cli::cmd_annotate(args);
        if (command == "recognize") return slface::cli::cmd_recognize(args);
        if (command == "batch") return slface::cli::cmd_batch(args);
        if (command == "bench") return slface::cli::cmd_bench(args);
        if (command == "check-eaf") return slface::cli::cmd_check_eaf(args);
        if (command == "train-pose") return slface::cli::cmd_train_pose(args);
        if (command == "eval-pose") return slface::cli::cmd_eval_pose(args);
        if (command == "eval-track") return slface::cli::cmd_eval_track(args);
        if (command == "landmarks") return slface::cli::cmd_landmarks(args);
        if (command == "eval-landmarks") return slface::cli::cmd_eval_landmarks(args);
        if (command == "train-states") return slface::cli::cmd_train_states(args);
        if (command == "eval-states") return slface::cli::cmd_eval_states(args);
        if (command == "eval-occlusion") return slface::cli::cmd_eval_occlusion(args);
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
