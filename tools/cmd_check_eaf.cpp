#include <iostream>

#include "args.hpp"
#include "slface/io/eaf.hpp"

namespace slface::cli {

int cmd_check_eaf(const std::vector<std::string>& argv) {
    const Args args(argv, {}, {"--help", "--strict"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << "usage: slface check-eaf [--strict] FILE.eaf...\n\n"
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
                     "Exit status: 0 when no file has an error (warnings only are fine), 1 when one\n"
                     "has (with --strict: an error or a warning), 2 for a usage error.\n"
                     "(Schema validation is another check: xmllint --schema EAFv3.0.xsd.)\n";
        return 0;
    }
    if (args.positionals().empty()) throw UsageError("no file given (see --help)");
    const bool strict = args.flag("--strict");
    int bad = 0;
    for (const auto& path : args.positionals()) {
        const EafCheckReport report = check_eaf_report(path);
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
