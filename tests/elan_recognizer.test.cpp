// ELAN's side of the local-recognizer protocol, played by the test as ELAN's source has it
// (docs/ELAN_RECOGNIZER.md names the classes): the extension folder is found by its .cmdi
// (AvailabilityDetector), the descriptor read as RecognizerParser reads it, the parameters
// written as LocalRecognizer.start() writes them (Java float numbers, XML-escaped text, the
// InvocationContext first), the program started by its runLinux command split on white space in
// the extension's folder with standard error merged into standard output, its lines read as
// ReaderThread reads them, and the outputs loaded as the recognizer panel loads them (newer
// than the start, rounded down to the second) with XmlTierIO's and CsvTimeSeriesIO's rules.
// What ELAN would make of them must equal what `slface annotate` writes for the same video.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <pugixml.hpp>

#include "slface/io/avatech.hpp"
#include "slface/io/eaf.hpp"
#include "slface/pipeline/analyzer.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace slface_test;

namespace {

// ---- the descriptor, as RecognizerParser reads it -------------------------------------------
struct CmdiParam {
    enum Kind { number, text, file } kind = text;
    std::string id, def, content_type;  // content_type: "video", "tier", "multitier", "csvtimeseries", ...
    bool output = false, optional = false;
    std::vector<std::string> convoc;
};

struct Cmdi {
    std::string name, run_linux, help_file;
    bool linux_supported = false;
    std::vector<CmdiParam> params;
};

std::vector<std::string> split_ws(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> out;
    for (std::string t; in >> t;) out.push_back(t);
    return out;
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    return b == std::string::npos ? "" : s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

// The folder's descriptor: a file ending in .cmdi (any case), not hidden, with a RECOGNIZER element.
fs::path find_cmdi(const fs::path& folder) {
    for (const auto& e : fs::directory_iterator(folder)) {
        std::string name = e.path().filename().string(), lower = name;
        for (auto& c : lower) c = char(std::tolower((unsigned char)c));
        if (lower.size() < 5 || lower.substr(lower.size() - 5) != ".cmdi" || name[0] == '.') continue;
        pugi::xml_document xml;
        if (xml.load_file(e.path().c_str()) && xml.select_node("//RECOGNIZER")) return e.path();
    }
    return {};
}

Cmdi parse_cmdi(const fs::path& file) {
    pugi::xml_document xml;
    REQUIRE(xml.load_file(file.c_str()));
    Cmdi c;
    const pugi::xml_node rec = xml.select_node("//recognizer").node();
    REQUIRE(rec);
    c.name = trim(rec.child_value());
    c.linux_supported = bool(rec.attribute("runLinux"));  // curOsSupported = (runLinux != null)
    c.run_linux = rec.attribute("runLinux").value();
    REQUIRE(std::string(rec.attribute("recognizerType").value()) == "local");
    c.help_file = trim(xml.select_node("//documentation").node().child_value());
    for (const pugi::xpath_node& n : xml.select_nodes("//RECOGNIZER/*")) {
        const pugi::xml_node e = n.node();
        const std::string tag = e.name();
        CmdiParam p;
        if (tag == "numparam") p.kind = CmdiParam::number;
        else if (tag == "textparam") p.kind = CmdiParam::text;
        else if (tag == "input" || tag == "output") p.kind = CmdiParam::file;
        else continue;
        p.id = trim(e.child_value());
        p.def = e.attribute("default").value();
        p.output = tag == "output";
        p.content_type = e.attribute("type").value();
        p.optional = std::string(e.attribute("optional").value()) == "true";  // Boolean.valueOf
        p.convoc = split_ws(e.attribute("convoc").value());
        c.params.push_back(p);
    }
    return c;
}

// ---- the parameters, as LocalRecognizer.start() writes them ---------------------------------

// Java's Float.toString for the values a descriptor has (1e-3 <= |v| < 1e7): the fewest digits
// that read back as the same float, with at least one digit after the point.
std::string java_float(float v) {
    REQUIRE((v == 0.0f || (std::fabs(v) >= 1e-3f && std::fabs(v) < 1e7f)));
    for (int digits = 1; digits <= 9; ++digits) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.*g", digits, double(v));
        if (std::strtof(buf, nullptr) != v) continue;
        std::string s = buf;
        if (s.find('e') != std::string::npos) {  // %g went exponential for a whole number: print it plainly
            std::snprintf(buf, sizeof buf, "%.0f", double(v));
            s = buf;
        }
        if (s.find('.') == std::string::npos) s += ".0";
        return s;
    }
    FAIL("no float text for " << v);
    return "";
}

std::string xml_escape(const std::string& s) {  // XMLEscape: & < > " '
    std::string out;
    for (const char c : s) {
        if (c == '&') out += "&amp;";
        else if (c == '<') out += "&lt;";
        else if (c == '>') out += "&gt;";
        else if (c == '"') out += "&quot;";
        else if (c == '\'') out += "&apos;";
        else out += c;
    }
    return out;
}

// `values`: what the user set (paths for files, text, numbers as text); everything else its default.
std::string param_xml(const Cmdi& c, const std::map<std::string, std::string>& values) {
    std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                    "<PARAM xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
                    "xsi:noNamespaceSchemaLocation=\"file:avatech-call.xsd\">\n";
    x += "<param name=\"InvocationContext\">" + xml_escape(c.name) + " 2026-12-22 09:00:00+0000</param>\n";
    for (const CmdiParam& p : c.params) {
        const auto it = values.find(p.id);
        x += "<param name=\"" + p.id + "\">";
        if (p.kind == CmdiParam::number)
            x += java_float(std::strtof(it != values.end() ? it->second.c_str() : p.def.c_str(), nullptr));
        else if (it != values.end())
            x += xml_escape(it->second);
        else if (p.kind == CmdiParam::text)
            x += xml_escape(p.def);
        x += "</param>\n";
    }
    return x + "</PARAM>\n";
}

// ---- running it, as LocalRecognizer and its ReaderThread do ---------------------------------
struct Session {
    std::vector<std::string> lines;      // everything read (ELAN's report)
    std::vector<float> progress;         // each setProgress value (after the never-backwards rule)
    std::vector<std::string> messages;   // each progress message
    std::string result;                  // "done", "failed", "eot" (end of transmission), "eof"
    long long start_ms = 0;              // lastStartTime: after start(), rounded down to the second
    int exit_status = -1;
};

float convert_to_float(const std::string& v) {
    try {
        if (!v.empty() && v.back() == '%') return std::stof(v.substr(0, v.size() - 1)) / 100.0f;
        std::size_t used = 0;
        const float f = std::stof(v, &used);
        return used == v.size() ? f : -1.0f;
    } catch (...) {
        return -1.0f;
    }
}

void read_line(Session& s, const std::string& line, float& last) {
    s.lines.push_back(line);
    if (line == "RESULT: DONE.") s.result = "done";
    else if (line == "RESULT: FAILED.") s.result = "failed";
    else if (line.rfind("PROGRESS:", 0) == 0 || line.rfind("INFO: PROGRESS:", 0) == 0) {
        const std::size_t colon = line.find(':');  // ELAN's indexOf(':', colIndex) finds the same colon again
        if (colon < line.size() - 2) {
            const std::string remains = trim(line.substr(colon + 1));
            const std::size_t space = remains.find(' ');
            float prog = convert_to_float(space == std::string::npos ? remains : remains.substr(0, space));
            if (space != std::string::npos && space < remains.size() - 1) s.messages.push_back(trim(remains.substr(space)));
            if (prog > last) last = prog;
            else prog = last;
            s.progress.push_back(prog);
        }
    } else if (line.size() == 1 && line[0] == '\x04') {
        s.result = "eot";
    } else if (line == "-1") {
        s.result = "eot";
    } else if (line == "0") {
        s.result = "done";  // "terminated successfully, but did not send the corresponding RESULT code"
    }
}

Session run_recognizer(const fs::path& folder, const Cmdi& c, const std::string& params) {
    const std::vector<std::string> cmd = split_ws(c.run_linux);
    REQUIRE(!cmd.empty());
    int to_child[2], from_child[2];
    REQUIRE(::pipe(to_child) == 0);
    REQUIRE(::pipe(from_child) == 0);
    const std::string path = bin_dir() + ":" + env_or("PATH", "/usr/bin:/bin");
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(to_child[0], 0);
        ::dup2(from_child[1], 1);
        ::dup2(from_child[1], 2);  // redirectErrorStream(true)
        ::close(to_child[1]);
        ::close(from_child[0]);
        if (::chdir(folder.c_str()) != 0) ::_exit(126);  // pBuilder.directory(baseDir)
        ::setenv("PATH", path.c_str(), 1);
        ::unsetenv("SLFACE");
        std::vector<std::string> args = cmd;
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execvp(argv[0], argv.data());
        ::_exit(127);
    }
    REQUIRE(pid > 0);
    ::close(to_child[0]);
    ::close(from_child[1]);
    ::signal(SIGPIPE, SIG_IGN);
    REQUIRE(::write(to_child[1], params.data(), params.size()) == ssize_t(params.size()));
    ::close(to_child[1]);  // writer.close()
    Session s;
    s.start_ms = std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch())
                     .count() * 1000LL;
    std::string pending;
    char buf[4096];
    float last = -1.0f;
    for (ssize_t n; s.result.empty() && (n = ::read(from_child[0], buf, sizeof buf)) > 0;) {
        pending.append(buf, std::size_t(n));
        for (std::size_t nl; s.result.empty() && (nl = pending.find('\n')) != std::string::npos;) {
            std::string line = pending.substr(0, nl);
            if (!line.empty() && line.back() == '\r') line.pop_back();
            pending.erase(0, nl + 1);
            read_line(s, line, last);
        }
    }
    if (s.result.empty()) s.result = "eof";  // "Recognizer stopped; unexpected end of transmission."
    ::close(from_child[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    s.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return s;
}

// ---- the outputs, as the recognizer panel loads them ----------------------------------------
struct Annotation {
    long long start = 0, end = 0;
    std::string value;
    bool operator==(const Annotation& o) const { return start == o.start && end == o.end && value == o.value; }
};
using Tiers = std::map<std::string, std::vector<Annotation>>;  // segmentationMap, by name

long long modified_ms(const fs::path& p) {
    struct stat st {};
    REQUIRE(::stat(p.c_str(), &st) == 0);
    return (long long)st.st_mtim.tv_sec * 1000LL + st.st_mtim.tv_nsec / 1000000;
}

// XmlTierIO.parseTime: with a "." seconds in a float, truncated; else whole milliseconds.
long long parse_time(const char* token) {
    const std::string t = token;
    try {
        if (t.find('.') != std::string::npos) return (long long)(1000.0f * std::stof(t));
        std::size_t used = 0;
        const long long v = std::stoll(t, &used);
        return used == t.size() ? v : -1;
    } catch (...) {
        return -1;
    }
}

// XmlTierIO as a SAX handler over the document, characters accumulated until each </v>.
struct TierReader {
    std::vector<std::pair<std::string, std::vector<Annotation>>> segmentations;
    bool new_xsd = false;
    long long bt = 0, et = 0;
    std::string content;
    std::vector<std::string> vals;

    void start(const pugi::xml_node& e) {
        const std::string name = e.name();
        if (name == "TIERS") new_xsd = true;
        if (name == "TIER") {
            const std::vector<std::string> cols = split_ws(e.attribute("columns").value());
            REQUIRE_FALSE(cols.empty());  // "No tiernames found, cannot create tiers."
            if (!new_xsd) segmentations.clear();
            for (std::string c : cols) segmentations.push_back({c[0] == '#' ? c.substr(1) : c, {}});
            vals.clear();
        } else if (name == "span") {
            bt = parse_time(e.attribute("start").value());
            et = parse_time(e.attribute("end").value());
            vals.clear();
        }
    }
    void end(const pugi::xml_node& e) {
        const std::string name = e.name();
        if (name == "v") {
            vals.push_back(trim(content));
            content.clear();
        } else if (name == "span" && bt > -1 && et > -1) {
            for (std::size_t i = 0; i < vals.size(); ++i) {
                const std::size_t index = new_xsd ? segmentations.size() - vals.size() + i : i;
                if (index < segmentations.size()) segmentations[index].second.push_back({bt, et, vals[i]});
            }
        }
    }
    void walk(const pugi::xml_node& n) {
        for (pugi::xml_node child : n.children()) {
            if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata) content += child.value();
            else if (child.type() == pugi::node_element) {
                start(child);
                walk(child);
                end(child);
            }
        }
    }
};

void load_tiers(const fs::path& file, Tiers& tiers) {
    pugi::xml_document xml;
    REQUIRE(xml.load_file(file.c_str(), pugi::parse_default | pugi::parse_ws_pcdata));
    TierReader r;
    r.walk(xml);
    REQUIRE_FALSE(r.segmentations.empty());  // "No tiers found in the TIER file"
    for (auto& [name, segs] : r.segmentations) tiers[name] = segs;
}

struct TsTrack {
    std::string name;
    std::vector<std::pair<long long, float>> samples;  // NaN rows left out, as ELAN leaves them out
};

// ELAN's TimeFormatter.toMilliSeconds for what a CSV time column can hold here.
long long ts_time(const std::string& t) {
    if (t.find(':') == std::string::npos && t.find('.') == std::string::npos) return std::stoll(t);
    return (long long)std::llround(std::stod(t) * 1000.0);
}

// Java's String.split(";"): trailing empty strings dropped.
std::vector<std::string> split_semicolon(const std::string& line) {
    std::vector<std::string> out;
    std::size_t from = 0;
    for (std::size_t at; (at = line.find(';', from)) != std::string::npos; from = at + 1) out.push_back(line.substr(from, at - from));
    out.push_back(line.substr(from));
    while (!out.empty() && out.back().empty()) out.pop_back();
    return out;
}

std::vector<TsTrack> load_time_series(const fs::path& file) {  // CsvTimeSeriesIO.getAllTracks
    std::ifstream in(file);
    std::vector<TsTrack> tracks;
    bool header = true;
    for (std::string line; std::getline(in, line);) {
        if (line.empty()) continue;
        const std::vector<std::string> row = split_semicolon(line);
        if (header) {
            for (std::size_t i = 1; i < row.size(); ++i) tracks.push_back({row[i], {}});
            header = false;
            continue;
        }
        for (std::size_t i = 1; i < row.size() && i <= tracks.size(); ++i) {
            float v = std::nanf("");
            try {
                std::size_t used = 0;
                v = std::stof(row[i], &used);
            } catch (...) {
            }
            if (!std::isnan(v)) tracks[i - 1].samples.push_back({ts_time(row[0]), v});
        }
    }
    return tracks;
}

// ---- the reference: what annotate wrote ------------------------------------------------------
Tiers eaf_tiers(const fs::path& eaf) {
    Tiers out;
    for (const auto& t : slface::read_eaf(eaf.string()).tiers) {
        auto& list = out[t.id];
        for (const auto& a : t.annotations) list.push_back({std::llround(a.start_ms), std::llround(a.end_ms), a.value});
    }
    return out;
}

// annotate's OUT_timeseries.csv: "# time_s,name,..." then "s.mmm,v,..." ("NaN" where none).
std::vector<TsTrack> annotate_time_series(const fs::path& csv) {
    std::ifstream in(csv);
    std::vector<TsTrack> tracks;
    for (std::string line; std::getline(in, line);) {
        std::vector<std::string> cells;
        std::stringstream ss(line[0] == '#' ? line.substr(2) : line);
        for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
        if (line[0] == '#') {
            for (std::size_t i = 1; i < cells.size(); ++i) tracks.push_back({cells[i], {}});
            continue;
        }
        for (std::size_t i = 1; i < cells.size(); ++i)
            if (cells[i] != "NaN" && !cells[i].empty())
                tracks[i - 1].samples.push_back({std::llround(std::stod(cells[0]) * 1000.0), std::stof(cells[i])});
    }
    return tracks;
}

fs::path extension_folder() { return fs::path(SLFACE_TEST_SOURCE_DIR) / ".." / "tools" / "elan-recognizer"; }

struct Outputs {
    std::map<std::string, fs::path> files;  // parameter -> path
};

// The output files, created empty as ELAN creates them before it starts the recognizer.
std::map<std::string, std::string> with_outputs(const Cmdi& c, const fs::path& dir, Outputs& out) {
    std::map<std::string, std::string> values;
    for (const auto& p : c.params) {
        if (!p.output) continue;
        const fs::path f = dir / (p.id + (p.content_type == "csvtimeseries" ? ".csv" : ".xml"));
        std::ofstream(f).flush();
        out.files[p.id] = f;
        values[p.id] = f.string();
    }
    return values;
}

// What ELAN loads after RESULT: DONE: every tier output and the time series newer than the start.
Tiers loaded_tiers(const Cmdi& c, const Outputs& out, long long start_ms, std::vector<TsTrack>& series) {
    Tiers tiers;
    for (const auto& p : c.params) {
        if (!p.output) continue;
        const fs::path f = out.files.at(p.id);
        REQUIRE(modified_ms(f) >= start_ms);
        if (p.content_type == "tier" || p.content_type == "multitier") load_tiers(f, tiers);
        else if (p.content_type == "csvtimeseries") series = load_time_series(f);
    }
    return tiers;
}

std::string annotate_default(const std::string& help, const std::string& option) {
    const std::regex line("\\n  --" + option + " [^\\n]*\\(default ([0-9.]+)\\)");
    std::smatch m;
    return std::regex_search(help, m, line) ? m[1].str() : "";
}

void compare_with_annotate(const fs::path& dir, const std::string& video, const std::string& options, const Tiers& got,
                           const std::vector<TsTrack>& series) {
    const Run ref = run_program("slface", "annotate '" + video + "' -o '" + (dir / "ref.eaf").string() + "' " + options, dir);
    REQUIRE(ref.status == 0);
    const Tiers want = eaf_tiers(dir / "ref.eaf");
    REQUIRE(want.size() == 10);
    for (const auto& [name, annotations] : want) {
        INFO("tier " << name);
        REQUIRE(got.count(name) == 1);
        CHECK(got.at(name) == annotations);
    }
    CHECK(got.size() == want.size());
    const std::vector<TsTrack> ref_series = annotate_time_series(dir / "ref_timeseries.csv");
    REQUIRE(series.size() == ref_series.size());
    for (std::size_t i = 0; i < series.size(); ++i) {
        INFO("time series " << ref_series[i].name);
        CHECK(series[i].name == ref_series[i].name);
        REQUIRE(series[i].samples.size() == ref_series[i].samples.size());
        for (std::size_t k = 0; k < series[i].samples.size(); ++k) {
            CHECK(series[i].samples[k].first == ref_series[i].samples[k].first);
            CHECK(std::fabs(series[i].samples[k].second - ref_series[i].samples[k].second) <= 0.0006f);
        }
    }
}

}  // namespace

TEST_CASE("the extension folder is what ELAN detects and parses, with annotate's defaults", "[elan_recognizer]") {
    const fs::path folder = extension_folder();
    const fs::path cmdi = find_cmdi(folder);
    REQUIRE_FALSE(cmdi.empty());
    const Cmdi c = parse_cmdi(cmdi);
    CHECK(c.linux_supported);
    CHECK(fs::exists(folder / split_ws(c.run_linux).front()));
    CHECK((fs::status(folder / split_ws(c.run_linux).front()).permissions() & fs::perms::owner_exec) != fs::perms::none);
    CHECK(fs::exists(folder / c.help_file));
    const Run help = run_program("slface", "annotate --help", scratch_dir("elan_recognizer_help"));
    const slface::AnalyzerOptions defaults;
    int inputs = 0, outputs = 0, numbers = 0;
    for (const CmdiParam& p : c.params) {
        INFO("parameter " << p.id);
        if (p.kind == CmdiParam::file) {
            (p.output ? outputs : inputs) += 1;
            if (!p.output) CHECK(p.content_type == "video");
            continue;
        }
        if (p.kind == CmdiParam::number) {
            ++numbers;
            const std::string def = annotate_default(help.out, p.id);
            REQUIRE_FALSE(def.empty());
            CHECK(std::stod(p.def) == std::stod(def));
        } else {
            REQUIRE_FALSE(p.convoc.empty());
            CHECK(std::find(p.convoc.begin(), p.convoc.end(), p.def) != p.convoc.end());
            if (p.id == "pose") CHECK(p.def == defaults.pose_method);
            if (p.id == "landmarks") CHECK(p.def == defaults.landmark_method);
            if (p.id == "smoothing") CHECK(p.def == (defaults.smoothing.enabled ? "on" : "off"));
        }
    }
    CHECK(inputs == 1);
    CHECK(outputs == 6);
    CHECK(numbers >= 14);
}

// What the user chose in ELAN's panel for cap13_edit2.mp4: every output (files created empty,
// as ELAN creates them), the video as the source, and `changed` parameters.
struct Setup {
    fs::path dir;
    std::string video = media("cap13_edit2.mp4");
    Cmdi c = parse_cmdi(find_cmdi(extension_folder()));
    Outputs out;
    std::map<std::string, std::string> values;
    explicit Setup(const std::string& name, const std::map<std::string, std::string>& changed = {})
        : dir(scratch_dir(name)) {
        values = with_outputs(c, dir, out);
        values["source"] = video;
        for (const auto& [k, v] : changed) values[k] = v;
    }
};

TEST_CASE("ELAN's session: the recognizer's tiers are annotate's for cap13_edit2.mp4", "[elan_recognizer]") {
    const Setup u("elan_recognizer_session");
    const Cmdi& c = u.c;
    const Session s = run_recognizer(extension_folder(), c, param_xml(c, u.values));
    INFO("report:\n" << [&] { std::string r; for (auto& l : s.lines) r += l + "\n"; return r; }());
    REQUIRE(s.result == "done");
    CHECK(s.exit_status == 0);
    REQUIRE(s.progress.size() >= 3);
    CHECK(s.progress.front() >= 0.0f);
    CHECK(s.progress.back() <= 1.0f);
    CHECK(s.messages.size() == s.progress.size());
    std::vector<TsTrack> series;
    const Tiers tiers = loaded_tiers(c, u.out, s.start_ms, series);
    compare_with_annotate(u.dir, u.video, "", tiers, series);
}

TEST_CASE("ELAN's parameters change the analysis as annotate's options do", "[elan_recognizer]") {
    const Setup u("elan_recognizer_options", {{"pose", "svr"}, {"smoothing", "off"}, {"yaw-threshold", "6"},
                                              {"min-swings", "3"}, {"max-blink", "300"}});
    const Session s = run_recognizer(extension_folder(), u.c, param_xml(u.c, u.values));
    REQUIRE(s.result == "done");
    std::vector<TsTrack> series;
    const Tiers tiers = loaded_tiers(u.c, u.out, s.start_ms, series);
    compare_with_annotate(u.dir, u.video, "--pose svr --no-smoothing --yaw-threshold 6 --min-swings 3 --max-blink 300",
                          tiers, series);
}

TEST_CASE("a failing recognizer says RESULT: FAILED. and touches none of the user's files", "[elan_recognizer]") {
    auto fails = [](const Setup& u) {
        const Session s = run_recognizer(extension_folder(), u.c, param_xml(u.c, u.values));
        CHECK(s.result == "failed");
        return s;
    };
    SECTION("a video that is not there") {
        Setup u("elan_recognizer_failures");
        u.values["source"] = (u.dir / "no such video.mp4").string();
        const Session s = fails(u);
        CHECK(s.exit_status == 1);
        bool named = false;
        for (const auto& l : s.lines) named |= l.find("no such video.mp4") != std::string::npos;
        CHECK(named);
        for (const auto& [param, f] : u.out.files) CHECK(fs::file_size(f) == 0);
    }
    SECTION("an output path that holds the linguist's own file") {
        const Setup u("elan_recognizer_failures");
        fs::copy_file(linguist_eaf(), u.out.files.at("states"), fs::copy_options::overwrite_existing);
        const std::string before = slurp(u.out.files.at("states"));
        fails(u);
        CHECK(slurp(u.out.files.at("states")) == before);
        for (const auto& [param, f] : u.out.files)
            if (param != "states") CHECK(fs::file_size(f) == 0);
    }
    SECTION("no output asked for") {
        Setup u("elan_recognizer_failures");
        u.values = {{"source", u.video}};
        fails(u);
    }
    SECTION("a parameter out of range") {
        fails(Setup("elan_recognizer_failures", {{"smoothing", "sometimes"}}));
    }
}

TEST_CASE("AVATecH tier XML: what ELAN's reader needs, and refusals", "[elan_recognizer]") {
    using slface::EafTier;
    const EafTier one{"Blink", "", {{0.4, 40.6, "blink"}, {80.2, 80.4, "gone"}, {100.0, 140.0, "a<b & \"c\""}}};
    const std::string single = slface::avatech_tiers_xml({one});
    CHECK(single.find("<TIER xmlns:xsi") != std::string::npos);
    CHECK(single.find("columns=\"Blink\"") != std::string::npos);
    CHECK(single.find("<span start=\"0\" end=\"41\"><v>blink</v></span>") != std::string::npos);
    CHECK(single.find("gone") == std::string::npos);  // 80.2..80.4 rounds to nothing, as in the .eaf
    CHECK(single.find("<v>a&lt;b &amp; &quot;c&quot;</v>") != std::string::npos);
    const fs::path dir = scratch_dir("elan_recognizer_avatech");
    slface::write_avatech_tiers({one, EafTier{"Eyes", "", {{0, 40, "open"}}}}, (dir / "two.xml").string());
    Tiers tiers;
    load_tiers(dir / "two.xml", tiers);
    CHECK(tiers.at("Blink") == std::vector<Annotation>{{0, 41, "blink"}, {100, 140, "a<b & \"c\""}});
    CHECK(tiers.at("Eyes") == std::vector<Annotation>{{0, 40, "open"}});
    CHECK_THROWS_AS(slface::write_avatech_tiers({one}, (dir / "two.xml").string()), slface::Error);  // exists
    // Why whole milliseconds: ELAN reads "s.mmm" through a float and truncates.
    CHECK(parse_time("0.251") == 250);
    CHECK(parse_time("251") == 251);
    long early = 0;  // docs/ELAN_RECOGNIZER.md: how many "s.mmm" times of the first hour ELAN reads 1 ms early
    for (long ms = 0; ms < 3600L * 1000; ++ms) {
        char text[32];
        std::snprintf(text, sizeof text, "%ld.%03ld", ms / 1000, ms % 1000);
        early += (long)(1000.0f * std::strtof(text, nullptr)) != ms;
    }
    CHECK(early == 23595);
    CHECK_THROWS_AS(slface::avatech_tiers_xml({EafTier{"Head Yaw", "", {}}}), slface::Error);
    CHECK_THROWS_AS(slface::avatech_tiers_xml({EafTier{"X", "", {{50, 90, "a"}, {60, 100, "b"}}}}), slface::Error);
    slface::TimeSeries ts;
    ts.times_ms = {0.0, 40.0};
    ts.columns = {{"yaw", {1.5, std::nullopt}}};
    CHECK(slface::avatech_time_series_csv(ts) == "#timestamp;yaw\n0;1.5\n40;NaN\n");
    ts.columns[0].name = "a;b";
    CHECK_THROWS_AS(slface::avatech_time_series_csv(ts), slface::Error);
}
