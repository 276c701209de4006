// A small command-line parser for the slface subcommands: --name value, --name=value, flags,
// positionals, and one-line errors.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace slface::cli {

/// A mistake in the command line: printed as one line, exit code 2.
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

class Args {
public:
    /// `valued`: options that take a value (e.g. "--output", "-o"); `flags`: options that
    /// don't. Aliases map a short name to its long one.
    Args(const std::vector<std::string>& argv, const std::set<std::string>& valued, const std::set<std::string>& flags,
         const std::map<std::string, std::string>& aliases = {});

    bool flag(const std::string& name) const { return flags_.count(name) > 0; }
    /// The last value given for `name` (an option given twice keeps its last value).
    std::optional<std::string> value(const std::string& name) const;
    /// Every value given for `name`, in command-line order (for options that may repeat).
    std::vector<std::string> values(const std::string& name) const;
    std::string value_or(const std::string& name, const std::string& fallback) const;
    double number(const std::string& name, double fallback, double min, double max) const;
    long integer(const std::string& name, long fallback, long min, long max) const;
    const std::vector<std::string>& positionals() const { return positionals_; }

private:
    std::map<std::string, std::string> values_;
    std::map<std::string, std::vector<std::string>> repeated_;
    std::set<std::string> flags_;
    std::vector<std::string> positionals_;
};

int cmd_pose(const std::vector<std::string>& argv);
int cmd_annotate(const std::vector<std::string>& argv);
int cmd_bench(const std::vector<std::string>& argv);
int cmd_batch(const std::vector<std::string>& argv);
int cmd_check_eaf(const std::vector<std::string>& argv);
int cmd_train_pose(const std::vector<std::string>& argv);
int cmd_train_profile_yaw(const std::vector<std::string>& argv);
int cmd_eval_pose(const std::vector<std::string>& argv);
int cmd_eval_track(const std::vector<std::string>& argv);
int cmd_landmarks(const std::vector<std::string>& argv);
int cmd_eval_landmarks(const std::vector<std::string>& argv);
int cmd_train_states(const std::vector<std::string>& argv);
int cmd_eval_states(const std::vector<std::string>& argv);
int cmd_recognize(const std::vector<std::string>& argv);

/// True when standard error is a terminal (progress is drawn only there).
bool stderr_is_terminal();

}  // namespace slface::cli
