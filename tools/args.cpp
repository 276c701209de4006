#include "args.hpp"

#include <cmath>
#include <unistd.h>

namespace slface::cli {

Args::Args(const std::vector<std::string>& argv, const std::set<std::string>& valued, const std::set<std::string>& flags,
           const std::map<std::string, std::string>& aliases) {
    bool only_positionals = false;
    for (std::size_t i = 0; i < argv.size(); ++i) {
        std::string a = argv[i];
        if (only_positionals || a.size() < 2 || a[0] != '-') {
            positionals_.push_back(a);
            continue;
        }
        if (a == "--") {
            only_positionals = true;
            continue;
        }
        std::optional<std::string> inline_value;
        if (const auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
            inline_value = a.substr(eq + 1);
            a = a.substr(0, eq);
        }
        if (const auto it = aliases.find(a); it != aliases.end()) a = it->second;
        if (valued.count(a)) {
            if (inline_value) {
                values_[a] = *inline_value;
            } else {
                if (i + 1 >= argv.size()) throw UsageError(a + " needs a value");
                values_[a] = argv[++i];
            }
            repeated_[a].push_back(values_[a]);
        } else if (flags.count(a)) {
            if (inline_value) throw UsageError(a + " takes no value");
            flags_.insert(a);
        } else {
            throw UsageError("unknown option " + a + " (see --help)");
        }
    }
}

std::optional<std::string> Args::value(const std::string& name) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return std::nullopt;
    return it->second;
}

std::vector<std::string> Args::values(const std::string& name) const {
    const auto it = repeated_.find(name);
    return it == repeated_.end() ? std::vector<std::string>{} : it->second;
}

std::string Args::value_or(const std::string& name, const std::string& fallback) const {
    return value(name).value_or(fallback);
}

double Args::number(const std::string& name, double fallback, double min, double max) const {
    const auto v = value(name);
    if (!v) return fallback;
    std::size_t used = 0;
    double d = 0;
    try {
        d = std::stod(*v, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != v->size() || !std::isfinite(d))
        throw UsageError(name + ": '" + *v + "' is not a number");
    if (d < min || d > max)
        throw UsageError(name + ": " + *v + " is outside " + std::to_string(min) + " .. " + std::to_string(max));
    return d;
}

long Args::integer(const std::string& name, long fallback, long min, long max) const {
    const auto v = value(name);
    if (!v) return fallback;
    std::size_t used = 0;
    long n = 0;
    try {
        n = std::stol(*v, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != v->size()) throw UsageError(name + ": '" + *v + "' is not a whole number");
    if (n < min || n > max)
        throw UsageError(name + ": " + *v + " is outside " + std::to_string(min) + " .. " + std::to_string(max));
    return n;
}

bool stderr_is_terminal() { return ::isatty(2) == 1; }

}  // namespace slface::cli
