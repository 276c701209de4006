// slface recognize: libslface as an ELAN local recognizer. ELAN's side of the protocol, as its
// source has it (LocalRecognizer, its ReaderThread, the recognizer panel, XmlTierIO and
// CsvTimeSeriesIO), is written up in docs/ELAN_RECOGNIZER.md; tests/elan_recognizer.test.cpp
// plays it.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "annotate_job.hpp"
#include "args.hpp"
#include "outputs.hpp"
#include "slface/io/avatech.hpp"
#include "slface/io/track_eaf.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {
const char* recognize_help =
    "usage: slface recognize [--params FILE]\n"
    "\n"
    "libslface as an ELAN recognizer (ELAN's Recognizer mode, annotation mode's Recognizers tab).\n"
    "ELAN starts it through the extension folder share/slface/elan-recognizer (slface.cmdi and\n"
    "the slface-recognizer script; see the README for where that folder goes) and writes the\n"
    "parameters to standard input as <PARAM><param name=\"...\">value</param>...</PARAM>. It\n"
    "analyses the video of the 'source' parameter exactly as `slface annotate` does, with the\n"
    "same options and defaults (pose, landmarks, smoothing, cutoff, yaw-threshold,\n"
    "pitch-threshold, roll-threshold, hysteresis, min-duration, nod-swing, shake-swing,\n"
    "min-swings, tilt-threshold, turn-threshold, min-hold, min-blink, max-blink), and writes each\n"
    "output ELAN asked for to the path ELAN gave: states (Eyebrows, Eyes, MouthVertical,\n"
    "MouthHorizontal), head_movement (HeadMovement), blink (Blink), directions (HeadYaw,\n"
    "HeadPitch, HeadRoll) and occlusion (Occlusion) as AVATecH tier XML, timeseries as an\n"
    "AVATecH CSV time series (the columns of annotate's OUT_timeseries.csv). Times are integer\n"
    "milliseconds; the tiers are annotate's tiers, segment for segment.\n"
    "\n"
    "On standard output: 'PROGRESS: F message' lines (F from 0 to 1) while it works, then\n"
    "'RESULT: DONE.' (exit 0) or, after a one-line error on standard error, 'RESULT: FAILED.'\n"
    "(exit 1). An output path may be an empty file (ELAN creates them) or an earlier output of\n"
    "a recognizer (AVATecH XML or CSV), which is replaced; any other existing file is refused.\n"
    "The outputs are written to temporary files and appear together at the end, or not at all.\n"
    "\n"
    "  --params FILE   read the parameters from FILE instead of standard input (to rerun by\n"
    "                  hand what ELAN ran: ELAN's report shows the parameters it sent)\n";

// The outputs the extension offers (slface.cmdi): each a parameter naming a file.
struct OutputKind {
    const char* param;
    std::vector<std::string> tiers;  // empty: the time series
};

const std::vector<OutputKind>& output_kinds() {
    static const std::vector<OutputKind> kinds = {
        {"states", {"Eyebrows", "Eyes", "MouthVertical", "MouthHorizontal"}},
        {"head_movement", {"HeadMovement"}},
        {"blink", {"Blink"}},
        {"directions", {"HeadYaw", "HeadPitch", "HeadRoll"}},
        {"occlusion", {"Occlusion"}},
        {"timeseries", {}},
    };
    return kinds;
}

// Parameters that are annotate's options of the same name; "smoothing" is the one flag.
const std::vector<std::string>& option_params() {
    static const std::vector<std::string> names = {
        "pose",       "landmarks",   "cutoff",     "yaw-threshold",  "pitch-threshold", "roll-threshold",
        "hysteresis", "min-duration", "nod-swing", "shake-swing",    "min-swings",      "tilt-threshold",
        "turn-threshold", "min-hold", "min-blink", "max-blink"};
    return names;
}

// What ELAN writes and this program ignores: the call's context ("<recognizer id> <time>").
bool ignored_param(const std::string& name) { return name == "InvocationContext"; }

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

// Older ELAN (before its 2014 change that added InvocationContext) wrote the values without XML
// escaping (a path with "&" is then not XML): such a text is read line by line,
// <param name="N">V</param> per line, V as it is.
std::map<std::string, std::string> params_by_line(const std::string& text) {
    std::map<std::string, std::string> params;
    std::istringstream in(text);
    std::string line;
    const std::string open = "<param name=\"", close = "</param>";
    while (std::getline(in, line)) {
        const auto a = line.find(open);
        if (a == std::string::npos) continue;
        const auto q = line.find('"', a + open.size());
        const auto gt = q == std::string::npos ? q : line.find('>', q);
        const auto end = gt == std::string::npos ? gt : line.rfind(close);
        if (end == std::string::npos || end < gt) continue;
        params[line.substr(a + open.size(), q - a - open.size())] = trim(line.substr(gt + 1, end - gt - 1));
    }
    return params;
}

std::map<std::string, std::string> parse_params(const std::string& text) {
    pugi::xml_document xml;
    if (!xml.load_string(text.c_str(), pugi::parse_default)) {
        auto params = params_by_line(text);
        if (params.empty()) throw Error(ErrorCode::invalid_argument, "the parameters are not ELAN's <PARAM> XML");
        return params;
    }
    const pugi::xml_node root = xml.child("PARAM");
    if (!root) throw Error(ErrorCode::invalid_argument, "the parameters have no <PARAM> element");
    std::map<std::string, std::string> params;
    for (const pugi::xml_node p : root.children("param")) params[p.attribute("name").value()] = trim(p.child_value());
    return params;
}

// A path as ELAN may pass it: a "file:" URL's protocol part is dropped (ELAN drops "file:"
// itself; this also takes "file://").
std::string file_path(std::string v) {
    if (v.rfind("file://", 0) == 0) v.erase(0, 7);
    else if (v.rfind("file:", 0) == 0) v.erase(0, 5);
    return v;
}

// ELAN writes a number parameter as a Java float ("10.0", "1.0E-4"): a whole number becomes
// "10", so that annotate's integer options (min-swings) take it.
std::string number_text(const std::string& v) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !std::isfinite(x)) return v;
    if (x == std::floor(x) && std::fabs(x) < 1e15) return std::to_string((long long)x);
    return v;
}

// annotate's command line for the parameters; unknown parameters are named on stderr.
std::vector<std::string> annotate_argv(const std::map<std::string, std::string>& params) {
    std::vector<std::string> argv;
    for (const auto& [name, value] : params) {
        if (value.empty() || ignored_param(name) || name == "source") continue;
        bool is_output = false;
        for (const auto& k : output_kinds()) is_output |= name == k.param;
        if (is_output) continue;
        if (name == "smoothing") {
            if (value == "off") argv.push_back("--no-smoothing");
            else if (value != "on") throw UsageError("smoothing is on or off, not '" + value + "'");
            continue;
        }
        if (std::find(option_params().begin(), option_params().end(), name) == option_params().end()) {
            std::fprintf(stderr, "slface recognize: ignoring the unknown parameter '%s'\n", name.c_str());
            continue;
        }
        argv.push_back("--" + name);
        argv.push_back(number_text(value));
    }
    return argv;
}

// An existing file at an output path may be replaced only when it is empty (ELAN creates the
// output files before it starts the recognizer) or what a recognizer wrote before.
void check_replaceable(const std::string& path, const std::string& param) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) return;
    if (std::filesystem::is_directory(path, ec)) throw Error(ErrorCode::invalid_argument, path + " (" + param + ") is a folder");
    if (std::filesystem::file_size(path, ec) == 0 && !ec) return;
    std::ifstream in(path, std::ios::binary);
    std::string head(512, '\0');
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
    const bool xml = head.rfind("<?xml", 0) == 0 && (head.find("<TIER") != std::string::npos);
    const bool csv = head.rfind("#timestamp;", 0) == 0;
    if (!xml && !csv)
        throw Error(ErrorCode::exists, path + " (" + param + ") exists and is not an earlier recognizer output; "
                                              "choose another file");
}

std::string read_all(std::istream& in) {
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.size() > (std::size_t(1) << 20)) throw Error(ErrorCode::invalid_argument, "the parameters exceed 1 MiB");
    return text;
}

// ELAN's progress bar: "PROGRESS: F message", F rising from 0 to 1; a line about every second.
ProgressCallback progress_lines() {
    auto last = std::make_shared<std::chrono::steady_clock::time_point>();
    return [last](const Progress& p) {
        const auto now = std::chrono::steady_clock::now();
        if (now - *last < std::chrono::seconds(1) && p.frames_done < p.frames_total) return true;
        *last = now;
        if (p.frames_total > 0)
            std::printf("PROGRESS: %.3f frame %lld of %lld\n", 0.05 + 0.9 * double(p.frames_done) / double(p.frames_total),
                        (long long)p.frames_done, (long long)p.frames_total);
        else
            std::printf("PROGRESS: 0.05 frame %lld\n", (long long)p.frames_done);
        std::fflush(stdout);
        return true;
    };
}

struct Requested {
    const OutputKind* kind;
    std::string path;
    std::size_t slot = 0;
};

std::vector<Requested> requested_outputs(const std::map<std::string, std::string>& params) {
    std::vector<Requested> out;
    for (const auto& k : output_kinds()) {
        const auto it = params.find(k.param);
        if (it == params.end() || it->second.empty()) continue;
        out.push_back({&k, file_path(it->second)});
        check_replaceable(out.back().path, k.param);
    }
    if (out.empty())
        throw Error(ErrorCode::invalid_argument,
                    "no output was asked for: give a file for at least one of states, head_movement, blink, "
                    "directions, occlusion, timeseries");
    return out;
}

// The tiers of `doc` an output carries, in the output's order.
std::vector<EafTier> tiers_of(const EafDocument& doc, const OutputKind& kind) {
    std::vector<EafTier> tiers;
    for (const auto& id : kind.tiers)
        for (const auto& t : doc.tiers)
            if (t.id == id) tiers.push_back(t);
    return tiers;
}

void recognize(const std::map<std::string, std::string>& params) {
    const auto source = params.find("source");
    if (source == params.end() || source->second.empty())
        throw Error(ErrorCode::invalid_argument, "no video: the 'source' parameter is empty");
    const std::string video = file_path(source->second);
    std::vector<Requested> outputs = requested_outputs(params);
    const std::vector<std::string> argv = annotate_argv(params);
    const AnalyzerOptions options = analyzer_options(Args(argv, analysis_valued_options(), analysis_flag_options()));
    for (const auto& r : outputs)
        if (std::string(r.kind->param) == "states" && options.state_models == "none")
            throw Error(ErrorCode::model, "the states output needs the state models, and none are installed");
    OutputSet files(true);  // check_replaceable allowed what may be replaced
    files.add_input(video, "the video");
    files.add_input_folder(options.models_dir.empty() ? default_models_dir() : options.models_dir, "a model");
    if (options.state_models != "none") files.add_input(options.state_models, "the state models");
    for (auto& r : outputs) r.slot = files.add_output(r.path, std::string("the ") + r.kind->param + " output");
    files.prepare();
    std::printf("PROGRESS: 0.01 loading the models\n");
    std::fflush(stdout);
    VideoAnalyzer analyzer(options);
    const Track track = analyzer.analyze(video, progress_lines());
    std::printf("PROGRESS: 0.96 writing the outputs\n");
    std::fflush(stdout);
    const EafDocument doc = track_document(track, {});
    for (const auto& r : outputs) {
        if (r.kind->tiers.empty()) {
            const TimeSeries series = track_time_series(track);
            files.write(r.slot, [&](const std::string& tmp) { write_avatech_time_series(series, tmp, true); });
        } else {
            const std::vector<EafTier> tiers = tiers_of(doc, *r.kind);
            files.write(r.slot, [&](const std::string& tmp) { write_avatech_tiers(tiers, tmp, true); });
        }
    }
    files.commit();
    std::fprintf(stderr, "slface recognize: %s: %lld frames, %zu outputs written\n", video.c_str(),
                 (long long)track.frames.size(), outputs.size());
}

}  // namespace

int cmd_recognize(const std::vector<std::string>& argv) {
    const Args args(argv, {"--params"}, {"--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << recognize_help;
        return 0;
    }
    if (!args.positionals().empty()) throw UsageError("takes no arguments: ELAN sends the parameters on standard input");
    try {
        std::string text;
        if (const auto file = args.value("--params")) {
            std::ifstream in(*file, std::ios::binary);
            if (!in) throw Error(ErrorCode::io, *file + ": cannot be read");
            text = read_all(in);
        } else {
            if (::isatty(0))
                std::fprintf(stderr, "slface recognize: reading ELAN's <PARAM> XML on standard input (see --help)\n");
            text = read_all(std::cin);
        }
        recognize(parse_params(text));
    } catch (const std::exception& e) {
        std::fflush(stdout);
        std::fprintf(stderr, "slface recognize: %s\n", e.what());
        std::printf("RESULT: FAILED.\n");
        std::fflush(stdout);
        return 1;
    }
    std::printf("RESULT: DONE.\n");
    std::fflush(stdout);
    return 0;
}

}  // namespace slface::cli
