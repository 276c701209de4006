#include <cerrno>
#include <cstring>
#include <iostream>
#include <string>

#include <sys/mman.h>
#include <unistd.h>

#include "args.hpp"
#include "slface/io/eaf.hpp"

namespace slface::cli {

namespace {
// `text` with every `from` replaced by `to`.
std::string replace_all(std::string text, const std::string& from, const std::string& to) {
    for (std::size_t at = text.find(from); !from.empty() && at != std::string::npos; at = text.find(from, at + to.size()))
        text.replace(at, from.size(), to);
    return text;
}

// A file descriptor closed when it goes out of scope.
struct Fd {
    int fd = -1;
    ~Fd() {
        if (fd >= 0) ::close(fd);
    }
};

// check-eaf -: standard input copied into an anonymous in-memory file (nothing is left on disk,
// whatever stops the run), checked through its /proc/self/fd path, the messages naming "-".
// Without a folder of its own, relative media and linked-file URLs resolve to nothing (only
// absolute ones are looked at). Reads at most one byte more than the checker's 512 MiB limit,
// so that the checker's own one-line refusal comes for a larger input.
EafCheckReport check_standard_input() {
    Fd mem{::memfd_create("slface-check-eaf-stdin", MFD_CLOEXEC)};
    if (mem.fd < 0) throw Error(ErrorCode::io, std::string("-: cannot hold standard input: ") + std::strerror(errno));
    const std::size_t limit = (std::size_t{512} << 20) + 1;
    std::size_t total = 0;
    char buf[1 << 16];
    while (total < limit) {
        const ssize_t n = ::read(STDIN_FILENO, buf, std::min(sizeof buf, limit - total));
        if (n == 0) break;
        if (n < 0) {
            if (errno == EINTR) continue;
            throw Error(ErrorCode::io, std::string("-: cannot read standard input: ") + std::strerror(errno));
        }
        for (ssize_t done = 0; done < n;) {
            const ssize_t w = ::write(mem.fd, buf + done, std::size_t(n - done));
            if (w < 0 && errno == EINTR) continue;
            if (w < 0) throw Error(ErrorCode::io, std::string("-: cannot hold standard input: ") + std::strerror(errno));
            done += w;
        }
        total += std::size_t(n);
    }
    const std::string path = "/proc/self/fd/" + std::to_string(mem.fd);
    EafCheckReport report = check_eaf_report(path);
    for (auto* list : {&report.errors, &report.warnings})
        for (auto& line : *list) line = replace_all(line, path, "-");
    return report;
}
}  // namespace

int cmd_check_eaf(const std::vector<std::string>& argv) {
    const Args args(argv, {}, {"--help", "--strict"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface check-eaf [--strict] FILE.eaf...   ('-': standard input)\n\n"
                     "Checks ELAN files as ELAN reads them (from ELAN's own source). Prints one line\n"
                     "per problem, \"FILE: error: ...\" or \"FILE: warning: ...\", and \"FILE: ok\"\n"
                     "when there is no error (with --strict: no warning either).\n\n"
                     "  errors    what ELAN refuses to open or misreads: not well-formed XML, a\n"
                     "            reference that does not resolve (time slot, parent annotation,\n"
                     "            linguistic type, parent tier), duplicate IDs, parent tiers or\n"
                     "            PREVIOUS_ANNOTATION links that loop, a non-integer or negative\n"
                     "            time, an annotation ending before it starts or not fitting its\n"
                     "            tier's type.\n"
                     "  warnings  what ELAN opens as meant and tolerates: time slots out of time\n"
                     "            order, a missing or low lastUsedAnnotationId (files written by\n"
                     "            pympi-ling often have both), values outside their vocabulary,\n"
                     "            overlapping annotations, times past the end of the media,\n"
                     "            unknown languages, percent-encoded file URLs ELAN will not find,\n"
                     "            a _tsconf.xml whose source-url is not the CSV's LINK_URL.\n\n"
                     "  --strict  count warnings as errors.\n\n"
                     "FILE '-' reads the file from standard input (once); its relative media and\n"
                     "linked-file URLs are not looked for, having no folder to start from.\n\n"
                     "Exit status: 0 when no file has an error (warnings only are fine), 1 when one\n"
                     "has (with --strict: an error or a warning), 2 for a usage error.\n"
                     "(Schema validation is another check: xmllint --schema EAFv3.0.xsd.)\n";
        return 0;
    }
    if (args.positionals().empty()) throw UsageError("no file given (see --help)");
    const bool strict = args.flag("--strict");
    int bad = 0, from_stdin = 0;
    for (const auto& path : args.positionals()) from_stdin += path == "-";
    if (from_stdin > 1) throw UsageError("'-' (standard input) can be given once");
    for (const auto& path : args.positionals()) {
        const EafCheckReport report = path == "-" ? check_standard_input() : check_eaf_report(path);
        for (const auto& e : report.errors) std::cout << path << ": error: " << e << "\n";
        for (const auto& w : report.warnings) std::cout << path << ": warning: " << w << "\n";
        if (report.errors.empty() && !(strict && !report.warnings.empty()))
            std::cout << path << ": ok" << (report.warnings.empty() ? "" : " (" + std::to_string(report.warnings.size()) + " warnings)")
                      << "\n";
        if (!report.errors.empty() || (strict && !report.warnings.empty())) ++bad;
    }
    return bad ? 1 : 0;
}

}  // namespace slface::cli
